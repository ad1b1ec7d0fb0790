"""The foraging world's comparison representations (paper section 4).

- ``expert`` — the hand-designed five-state space of Figure 2(a), from ground truth;
- ``discretized:N`` — held object's size, colour, shape and the closest visible object's size,
  colour, shape and distance, sizes and distances binned to N mm.

The learned (``acquired``) representation is world-independent: :mod:`afford.policy.states`.
"""

from __future__ import annotations

import math

from afford.worlds.foraging.config import MAX_DISTANCE, ForagingConfig
from afford.worlds.foraging.types import Snapshot
from afford.worlds.representation import Representation

#: Labels of the expert representation, in the order of Figure 2(a).
EXPERT_STATES: tuple[str, ...] = (
    "nothing_visible",
    "large_visible",
    "small_far",
    "small_reach",
    "holding",
)


class ExpertRepresentation(Representation):
    """The hand-designed five states of the foraging task, from ground truth.

    Uses the world's grip limits as the paper's Table 1 does for pick: an object is small when
    ``size <= gripper.max_size`` and within reach when ``distance <= gripper.reach``. Only the
    closest visible object (``snapshot.visible[0]``) is considered.
    """

    name = "expert"

    def __init__(self, world: ForagingConfig) -> None:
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


def expert(arg: str | None, world: ForagingConfig) -> Representation:
    """``expert``: the five states of Figure 2(a)."""
    if arg is not None:
        raise ValueError(f"expert takes no argument, got {arg!r}")
    return ExpertRepresentation(world)


#: Range of ``discretized:N``'s bin size, mm: from a hundredth of a millimetre to the largest
#: arena side (``MAX_DISTANCE``), beyond which every size and distance falls in bin 0.
MIN_BIN_MM = 0.01
MAX_BIN_MM = MAX_DISTANCE


def discretized(arg: str | None, world: ForagingConfig) -> Representation:
    """``discretized:N``: sizes and distances binned to N mm."""
    try:
        n = float(arg) if arg is not None else float("nan")
    except ValueError:
        n = float("nan")
    if not (n > 0 and math.isfinite(n)):
        raise ValueError(f"expected N > 0 (mm), got {arg!r}")
    if not MIN_BIN_MM <= n <= MAX_BIN_MM:  # 1e308: one bin for everything; 1e-300: no two alike
        raise ValueError(f"expected N in [{MIN_BIN_MM:g}, {MAX_BIN_MM:g}] (mm), got {arg!r}")
    return DiscretizedRepresentation(n)


expert.syntax = "expert"  # type: ignore[attr-defined]
discretized.syntax = "discretized:N"  # type: ignore[attr-defined]
REPRESENTATIONS = {"expert": expert, "discretized": discretized}
