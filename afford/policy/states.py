"""State representations: functions from a sensory snapshot to an internal-state label.

Every representation compared in the paper (section 4) sits behind :class:`Representation`:

- ``expert`` — the hand-designed five-state space of Figure 2(a), from ground truth;
- ``discretized:N`` — held object's size, colour, shape and the closest visible object's size,
  colour, shape and distance, sizes and distances binned to N mm;
- ``acquired`` — learned outcome conditions plus task-specific splits. It is built elsewhere
  (it needs learned conditions and the split history): subclass :class:`Representation` and pass
  an instance to :func:`parse_representation` as ``acquired``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any

import numpy as np

from afford.config import WorldConfig
from afford.errors import AffordError
from afford.types import Snapshot

REPRESENTATION_KINDS: tuple[str, ...] = ("acquired", "expert", "discretized")

#: Labels of the expert representation, in the order of Figure 2(a).
EXPERT_STATES: tuple[str, ...] = (
    "nothing_visible",
    "large_visible",
    "small_far",
    "small_reach",
    "holding",
)


class Representation(ABC):
    """Maps snapshots to internal-state labels (strings)."""

    name: str

    @abstractmethod
    def label(self, snapshot: Snapshot) -> str:
        """The internal state of one snapshot."""

    def labels(self, snapshots: Iterable[Snapshot]) -> list[str]:
        """The internal states of many snapshots (override for a vectorised version)."""
        return [self.label(s) for s in snapshots]


class ExpertRepresentation(Representation):
    """The hand-designed five states of the foraging task, from ground truth.

    Uses the world's grip limits as the paper's Table 1 does for pick: an object is small when
    ``size <= gripper.max_size`` and within reach when ``distance <= gripper.reach``. Only the
    closest visible object (``snapshot.visible[0]``) is considered.
    """

    name = "expert"

    def __init__(self, world: WorldConfig) -> None:
        self.max_size = float(world.gripper.max_size)
        self.reach = float(world.gripper.reach)

    def label(self, snapshot: Snapshot) -> str:
        if snapshot.holding:
            return "holding"
        x = snapshot.closest
        if x is None:
            return "nothing_visible"
        if x.size > self.max_size:
            return "large_visible"
        if x.distance > self.reach:
            return "small_far"
        return "small_reach"


def _bin(value: float, width: float) -> int:
    return math.floor(value / width)


def _format_width(width: float) -> str:
    return str(int(width)) if float(width).is_integer() else repr(float(width))


class DiscretizedRepresentation(Representation):
    """Held object and closest visible object with sizes and distances binned to ``bin_mm``.

    Label format: ``h=<colour>,<shape>,s<size bin>|x=<colour>,<shape>,s<size bin>,d<distance
    bin>``, with ``-`` for an absent object, e.g. ``h=-|x=red,circle,s24,d51`` for ``bin_mm``
    = 10, a 240-249 mm red circle 510-519 mm away and an empty gripper. Bin k covers
    [k * bin_mm, (k + 1) * bin_mm).
    """

    def __init__(self, bin_mm: float) -> None:
        bin_mm = float(bin_mm)
        if not (bin_mm > 0) or not math.isfinite(bin_mm):
            raise ValueError(f"bin_mm: expected a finite number > 0, got {bin_mm!r}")
        self.bin_mm = bin_mm
        self.name = f"discretized:{_format_width(bin_mm)}"

    def label(self, snapshot: Snapshot) -> str:
        w = self.bin_mm
        h = snapshot.held
        held = "-" if h is None else f"{h.color},{h.shape},s{_bin(h.size, w)}"
        x = snapshot.closest
        seen = (
            "-" if x is None else f"{x.color},{x.shape},s{_bin(x.size, w)},d{_bin(x.distance, w)}"
        )
        return f"h={held}|x={seen}"


def _bad_spec(spec: str) -> AffordError:
    return AffordError(
        f"representation: expected 'acquired', 'expert' or 'discretized:N' with N > 0 (mm), "
        f"got {spec!r}"
    )


def parse_spec(spec: str) -> tuple[str, float | None]:
    """Validate a representation spec: ('acquired', None), ('expert', None) or ('discretized', N)."""
    if not isinstance(spec, str):
        raise _bad_spec(repr(spec))
    s = spec.strip()
    if s in ("acquired", "expert"):
        return s, None
    kind, sep, arg = s.partition(":")
    if kind == "discretized" and sep:
        try:
            n = float(arg)
        except ValueError:
            raise _bad_spec(spec) from None
        if n > 0 and math.isfinite(n):
            return "discretized", n
    raise _bad_spec(spec)


def parse_representation(
    spec: str, world: WorldConfig, acquired: Representation | None = None
) -> Representation:
    """Build the representation named by ``spec``.

    ``acquired`` is the hook for the learned representation: ``'acquired'`` returns it, and is
    an error when it is not given.
    """
    kind, n = parse_spec(spec)
    if kind == "expert":
        return ExpertRepresentation(world)
    if kind == "discretized":
        assert n is not None
        return DiscretizedRepresentation(n)
    if acquired is None:
        raise AffordError(
            "representation 'acquired': expected learned outcome conditions to build it from, "
            "got none"
        )
    return acquired


class AcquiredRepresentation(Representation):
    """Learned outcome conditions (eq. 6) refined by task-specific splits (paper 3.2).

    The base label is the internal-state string of the learned conditions, e.g. ``11110011``.
    Each split replaces one label L by ``L:0`` / ``L:1`` according to a rule classifier over
    the snapshot (``:1`` is the block with the higher value or reinforcement); splits are
    applied in the order they were made, so children can be split again (``L:1:0``).
    """

    name = "acquired"

    def __init__(self, conditions: Any) -> None:
        from afford.conditions.features import featurize

        self.conditions = conditions
        self._featurize = featurize
        self.splits: list[tuple[str, Any]] = []  # (state label, RuleList predicting 0/1)

    def add_split(self, state: str, rule_list: Any) -> tuple[str, str]:
        self.splits.append((state, rule_list))
        return f"{state}:0", f"{state}:1"

    def replace_split(self, i: int, rule_list: Any) -> None:
        self.splits[i] = (self.splits[i][0], rule_list)

    def labels_of_features(self, X: np.ndarray, upto: int | None = None) -> list[str]:
        """Labels from a feature matrix made by ``afford.conditions.features.featurize``.

        ``upto`` applies only the first ``upto`` splits (the labels before split ``upto``).
        """
        labels = np.asarray(self.conditions.state_of_features(X), dtype=object)
        for state, rl in self.splits[:upto]:
            rows = np.flatnonzero(labels == state)
            if rows.size == 0:
                continue
            pred = rl.predict(X[rows])
            for r, p in zip(rows, pred, strict=True):
                labels[r] = f"{state}:{int(p)}"
        return [str(s) for s in labels]

    def features(self, snapshots: Iterable[Snapshot]) -> np.ndarray:
        return self._featurize(list(snapshots))

    def label(self, snapshot: Snapshot) -> str:
        return self.labels_of_features(self._featurize([snapshot]))[0]

    def labels(self, snapshots: Iterable[Snapshot]) -> list[str]:
        return self.labels_of_features(self._featurize(list(snapshots)))
