"""Shortest plans of primitive actions (left, right, forward) over the cells seen so far.

Breadth-first search over (column, row, direction): every primitive action costs one step, so
the first plan found is a shortest one; actions are tried in the fixed order forward, left,
right, so the plan is deterministic.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from afford.worlds.minigrid.types import DIR_VEC

LEFT, RIGHT, FORWARD = 0, 1, 2  # Minigrid's action indices

State = tuple[int, int, int]  # (col, row, dir)


def plan(start: State, passable: np.ndarray, is_goal: Callable[[State], bool],
         enter: tuple[int, int] | None = None) -> list[int] | None:
    """A shortest action list from ``start`` to a state with ``is_goal``; None if none exists.

    ``passable`` (W, H) are the cells a path may cross; ``enter`` is one more cell the path may
    end on (a goal square or an open door that is the target itself)."""
    if is_goal(start):
        return []
    w, h = passable.shape
    prev: dict[State, tuple[State, int]] = {start: (start, -1)}
    queue: deque[State] = deque([start])
    while queue:
        s = queue.popleft()
        c, r, d = s
        dx, dy = DIR_VEC[d]
        nc, nr = c + dx, r + dy
        steps: list[tuple[State, int]] = []
        if 0 <= nc < w and 0 <= nr < h and (passable[nc, nr] or (nc, nr) == enter):
            steps.append(((nc, nr, d), FORWARD))
        steps.append(((c, r, (d - 1) % 4), LEFT))
        steps.append(((c, r, (d + 1) % 4), RIGHT))
        for nxt, a in steps:
            if nxt in prev:
                continue
            prev[nxt] = (s, a)
            if is_goal(nxt):
                out = [a]
                while prev[s][1] >= 0:
                    s, a0 = prev[s]
                    out.append(a0)
                out.reverse()
                return out
            if (nxt[0], nxt[1]) == enter:
                continue  # entering the target ends a path; never pass through it
            queue.append(nxt)
    return None
