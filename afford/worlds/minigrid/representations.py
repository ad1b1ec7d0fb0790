"""The Minigrid world's comparison representations (hand-designed state spaces).

- ``symbolic:N`` — a discretized symbolic state: the held object's type and colour, the closest
  visible object's type, colour and door state, its distance binned to N cells, whether it is
  directly ahead, and whether the cell ahead is clear. E.g. ``h=key,yellow|x=door,yellow,
  locked,d1,front|blocked`` for N = 1. It holds every fact the Minigrid rules depend on, so it
  is the expert-style baseline (no learning of what the skills do; no splits).
- ``view`` — Minigrid's raw symbolic observation: the whole egocentric ``image`` (every cell's
  type, colour and state; the carried object shows in the agent's own cell) and the compass
  ``direction``: the tabular state of a learner over Minigrid's symbolic observation, here at
  the level of skills.

The learned (``acquired``) representation is world-independent: :mod:`afford.policy.states`.
"""

from __future__ import annotations

from typing import Any

from afford.worlds.minigrid.types import Snapshot
from afford.worlds.representation import Representation

#: Largest distance bin (cells); views are at most 7 x 7 by default.
MAX_BIN = 1000


class SymbolicRepresentation(Representation):
    """Held object and closest visible object, distance binned to ``n`` cells (module docstring)."""

    def __init__(self, n: int) -> None:
        if not 1 <= n <= MAX_BIN:
            raise ValueError(f"expected 1 <= N <= {MAX_BIN} cells, got {n}")
        self.n = n
        self.name = f"symbolic:{n}"

    def label(self, s: Snapshot) -> str:
        h = "-" if s.held is None else f"{s.held.type},{s.held.color}"
        x = s.closest
        if x is None:
            seen = "-"
        else:
            state = f",{x.state}" if x.state is not None else ""
            front = ",front" if x.in_front else ""
            seen = f"{x.type},{x.color}{state},d{x.distance // self.n}{front}"
        clear = "clear" if s.ahead in ("empty", "floor") else "blocked"
        return f"h={h}|x={seen}|{clear}"


class ViewRepresentation(Representation):
    """The raw egocentric observation and compass direction (module docstring)."""

    name = "view"

    def label(self, s: Snapshot) -> str:
        return f"{s.dir}:{s.image}"


def symbolic(arg: str | None, cfg: Any) -> Representation:
    """``symbolic:N``: distance binned to N cells."""
    try:
        n = int(arg) if arg is not None else 0
    except ValueError:
        n = 0
    return SymbolicRepresentation(n)


def view(arg: str | None, cfg: Any) -> Representation:
    """``view``: the raw symbolic observation."""
    if arg is not None:
        raise ValueError(f"view takes no argument, got {arg!r}")
    return ViewRepresentation()


symbolic.syntax = "symbolic:N"  # type: ignore[attr-defined]
view.syntax = "view"  # type: ignore[attr-defined]
REPRESENTATIONS = {"symbolic": symbolic, "view": view}
