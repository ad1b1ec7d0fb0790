"""Candidate bipartitions of E_{a,s} for task-specific state splitting (paper, section 3.2).

For a source state s and action a the caller computes one target per experience of E_{a,s}:
value targets max_b Q(dest(e), b) (eq. 13, :func:`value_targets`) or reinforcement targets
r(e) (eq. 14, :func:`reinforcement_targets`). A bipartition {B1, B2} is admissible when any two
targets from different blocks differ by more than epsilon. On the real line that holds exactly
for cuts placed in a gap larger than epsilon between consecutive sorted targets, so each such
gap yields one candidate, B1 = {targets <= cut}. Among the candidates the one with the smallest
sum of the two blocks' population variances (ddof = 0) is preferred; ties go to the lowest cut.
The coverage test on a classifier over the source snapshots is the caller's part.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

SplitKind = Literal["value", "reinforcement"]
SPLIT_KINDS: tuple[str, ...] = ("value", "reinforcement")


@dataclass(frozen=True)
class Bipartition:
    """One candidate split of E_{a,s}.

    ``mask`` is True for block B1 (targets <= cut), in the order of the targets given;
    ``cut`` is the midpoint of the gap between the blocks; ``sum_var`` is
    var(B1) + var(B2) (population variances); ``kind`` is "value" (eq. 13) or
    "reinforcement" (eq. 14).
    """

    mask: np.ndarray
    cut: float
    sum_var: float
    kind: str

    @property
    def sizes(self) -> tuple[int, int]:
        n1 = int(np.count_nonzero(self.mask))
        return n1, int(self.mask.size) - n1


def _as_targets(values: np.ndarray | Sequence[float], eps: float) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.ndim != 1:
        raise ValueError(f"expected a 1-D array of targets, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("expected finite targets, got NaN or infinity")
    if not (eps >= 0.0) or not np.isfinite(eps):
        raise ValueError(f"eps: expected a finite number >= 0, got {eps!r}")
    return v


def candidate_cuts(values: np.ndarray | Sequence[float], eps: float) -> list[float]:
    """Cut points (gap midpoints) of every gap > eps between consecutive sorted targets."""
    v = _as_targets(values, eps)
    u = np.unique(v)  # sorted, distinct
    if u.size < 2:
        return []
    gaps = np.diff(u)
    idx = np.flatnonzero(gaps > eps)
    return [float((u[i] + u[i + 1]) / 2.0) for i in idx]


def candidate_bipartitions(values: np.ndarray | Sequence[float], eps: float) -> list[np.ndarray]:
    """Masks of B1 for every admissible bipartition (eq. 13 / 14), lowest cut first.

    Every pair (x in B1, y in B2) satisfies |x - y| > eps; both blocks are non-empty.
    """
    v = _as_targets(values, eps)
    u = np.unique(v)
    if u.size < 2:
        return []
    # mask on the lower value of each gap, not on the midpoint (which may round onto a value)
    return [v <= u[i] for i in np.flatnonzero(np.diff(u) > eps)]


def sum_of_variances(values: np.ndarray | Sequence[float], mask: np.ndarray) -> float:
    """var(values[mask]) + var(values[~mask]), population variances; an empty block adds 0."""
    v = np.asarray(values, dtype=float)
    m = np.asarray(mask, dtype=bool)
    if m.shape != v.shape:
        raise ValueError(f"mask: expected shape {v.shape}, got {m.shape}")
    total = 0.0
    for block in (v[m], v[~m]):
        if block.size:
            total += float(np.var(block))
    return total


def best_bipartition(
    values: np.ndarray | Sequence[float], eps: float, kind: str = "value"
) -> Bipartition | None:
    """The admissible bipartition with the smallest sum of variances, or None if there is none."""
    if kind not in SPLIT_KINDS:
        raise ValueError(f"kind: expected one of {list(SPLIT_KINDS)}, got {kind!r}")
    v = _as_targets(values, eps)
    best: Bipartition | None = None
    for cut, mask in zip(candidate_cuts(v, eps), candidate_bipartitions(v, eps), strict=True):
        sv = sum_of_variances(v, mask)
        if best is None or sv < best.sum_var:
            best = Bipartition(mask=mask, cut=cut, sum_var=sv, kind=kind)
    return best


def value_targets(
    dest_labels: Sequence[str],
    Q: Mapping[str, np.ndarray],  # noqa: N803 (paper notation)
    terminated: Sequence[bool],
    default: float | None = None,
) -> np.ndarray:
    """max_b Q(dest(e), b) per experience (eq. 13); 0 for experiences that ended the episode.

    A destination missing from ``Q`` takes ``default``, or raises ValueError if it is None.
    """
    if len(dest_labels) != len(terminated):
        raise ValueError(
            f"value_targets: expected one terminated flag per destination, got "
            f"{len(terminated)} flags for {len(dest_labels)} destinations"
        )
    out = np.zeros(len(dest_labels))
    v: dict[str, float] = {}  # max_b Q(q, b), computed once per distinct destination
    for i, (q, term) in enumerate(zip(dest_labels, terminated, strict=True)):
        if term:
            continue  # no future value after the episode ends
        if q not in v:
            row = Q.get(q)
            if row is None:
                if default is None:
                    raise ValueError(
                        f"value_targets: destination state {q!r} is not in the Q table")
                v[q] = default
            else:
                v[q] = float(np.max(row))
        out[i] = v[q]
    return out


def reinforcement_targets(rewards: Sequence[float]) -> np.ndarray:
    """r(e) per experience (eq. 14)."""
    return np.asarray(rewards, dtype=float)
