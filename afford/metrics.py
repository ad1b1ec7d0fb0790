"""Learning-speed metrics of a learning curve (paper section 4, Figure 4): defined once, used by
the experiment summary (:mod:`afford.summary`), the benches and docs/results.md.

A learning curve is the evaluation return of the greedy policy at evaluation points (experiences
0, 10, 20, ...). Against a reference return (the expert's mean final return for ``forage``) and
a share (0.95):

*first crossing*
    the first evaluation point whose return is >= share x reference ("reaches 95% of expert";
    a single lucky evaluation counts);
*stays above*
    the first evaluation point from which the return is >= share x reference at *every* later
    evaluation point of the run ("keeps 95% of expert"); None when the last point is below.

*keeps its best* (issue 21's no-collapse measure, on a curve of success shares)
    once the curve first reaches ``KEEP_SHARE`` (90%) of its own best, it never falls below
    that again to the end of the run (:func:`keeps_best`).

Both are None when the curve never gets there. They differ: a seed that crosses at 50 and dips
again at 80 has first crossing 50 and stays-above from its last crossing. A comparison of a
figure with the paper's "about 75 experiences" must say which one it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: The share of the reference return that counts as "reached" (95% of expert).
REACH_SHARE = 0.95
_ATOL = 1e-12  # a return equal to the target up to rounding counts as reaching it


def _ok(returns: Sequence[float] | np.ndarray, target: float) -> np.ndarray:
    return np.asarray(returns, dtype=float) >= target - _ATOL


def first_crossing(experiences: Sequence[int] | np.ndarray, returns: Sequence[float] | np.ndarray,
                   target: float) -> int | None:
    """Experiences at the first evaluation point with return >= ``target`` (None: never)."""
    ok = _ok(returns, target)
    if len(ok) != len(experiences):
        raise ValueError(f"first_crossing: expected as many returns as evaluation points, got "
                         f"{len(ok)} and {len(experiences)}")
    hits = np.flatnonzero(ok)
    return int(experiences[int(hits[0])]) if hits.size else None


def stays_above(experiences: Sequence[int] | np.ndarray, returns: Sequence[float] | np.ndarray,
                target: float) -> int | None:
    """Experiences at the first evaluation point from which every later return is >= ``target``
    (None: the last evaluation point is below it)."""
    ok = _ok(returns, target)
    if len(ok) != len(experiences):
        raise ValueError(f"stays_above: expected as many returns as evaluation points, got "
                         f"{len(ok)} and {len(experiences)}")
    if not ok.size or not ok[-1]:
        return None
    below = np.flatnonzero(~ok)
    i = int(below[-1]) + 1 if below.size else 0
    return int(experiences[i])


@dataclass(frozen=True)
class Reach:
    """Both metrics of one curve against one target."""

    target: float
    first_crossing: int | None
    stays_above: int | None


def reach(experiences: Sequence[int] | np.ndarray, returns: Sequence[float] | np.ndarray,
          reference: float, share: float = REACH_SHARE) -> Reach:
    """First crossing and stays-above of ``share x reference`` for one learning curve."""
    target = share * reference
    return Reach(target, first_crossing(experiences, returns, target),
                 stays_above(experiences, returns, target))


#: The share of its own best a curve must keep once it reached it (issue 21: no collapse).
KEEP_SHARE = 0.9


def keeps_best(values: Sequence[float] | np.ndarray, share: float = KEEP_SHARE
               ) -> tuple[bool, float]:
    """Whether the curve, from its first point at >= ``share`` x its best, stays >= that to the
    end, and its minimum from that point on (a curve that never rises above 0 keeps it)."""
    v = np.asarray(values, dtype=float)
    if not v.size:
        raise ValueError("keeps_best: expected at least one evaluation point, got none")
    bound = share * float(v.max()) - _ATOL
    low = float(v[int(np.flatnonzero(v >= bound)[0]):].min())
    return low >= bound, low


def median_reached(values: Sequence[int | None]) -> tuple[float | None, int]:
    """Median over the seeds that got there (None if none did) and how many did.

    A seed that never got there is left out of the median, so always report the count too."""
    got = [v for v in values if v is not None]
    return (float(np.median(got)) if got else None), len(got)


def median_all(values: Sequence[int | None], never: float) -> float:
    """Median over every seed, a seed that never got there counted as ``never`` (e.g. the run
    length + 1: "not within the run"); a median that is ``never`` means most seeds did not."""
    return float(np.median([never if v is None else v for v in values]))


__all__ = ["KEEP_SHARE", "REACH_SHARE", "Reach", "first_crossing", "keeps_best", "median_all",
           "median_reached", "reach", "stays_above"]
