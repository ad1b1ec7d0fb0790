"""What the agent makes of Minigrid's egocentric ``image`` observation: the objects in view
(:func:`visible_objects`), the cell ahead, and a map of every cell seen so far
(:class:`CellMap`, built by dead reckoning from the agent's odometry; ``goto`` plans on it).

The image is Minigrid's partially observable view: ``image[i][j] = (type, colour, state)`` of
view column i, row j, with the agent at column ``V // 2`` of the bottom row ``V - 1`` facing up
(V = ``agent_view_size``, 7 by default), unseen cells as type 0, and the agent's own cell
showing what it carries. Nothing here reads the simulator's grid.
"""

from __future__ import annotations

import numpy as np

from afford.worlds.minigrid.types import (
    COLORS,
    DIR_VEC,
    IDX_TO_OBJECT,
    OBJECT_TO_IDX,
    OBJECT_TYPES,
    STATES,
    Seen,
)

_OBJECT_CODES = np.array([OBJECT_TO_IDX[t] for t in OBJECT_TYPES])
_DOOR = OBJECT_TO_IDX["door"]
UNSEEN = -1
#: Map codes (type * 18 + colour * 3 + state) a path may cross: empty, floor, an open door.
_EMPTY, _FLOOR = OBJECT_TO_IDX["empty"], OBJECT_TO_IDX["floor"]


def image_codes(image: np.ndarray) -> np.ndarray:
    """(V, V) int array of cell codes ``type * 18 + colour * 3 + state``."""
    img = np.asarray(image, dtype=np.int64)
    return img[:, :, 0] * 18 + img[:, :, 1] * 3 + img[:, :, 2]


def image_hex(image: np.ndarray) -> str:
    """The raw view as hex, one byte per cell (the snapshot's ``image``)."""
    return image_codes(image).astype(np.uint8).tobytes().hex()


def _seen(image: np.ndarray, i: int, j: int, v: int) -> Seen:
    t, c, s = (int(n) for n in image[i, j])
    type_ = IDX_TO_OBJECT[t]
    return Seen(type_, COLORS[c], STATES[s] if t == _DOOR else None, v - 1 - j, i - v // 2)


def _order(s: Seen) -> tuple[int, int, int, int]:
    return (s.distance, abs(s.right), s.right, s.forward)


def visible_objects(image: np.ndarray) -> tuple[Seen, ...]:
    """The objects (:data:`OBJECT_TYPES`) in view, closest first; the agent's own cell (the
    carried object) is not in view."""
    v = image.shape[0]
    mask = np.isin(image[:, :, 0], _OBJECT_CODES)
    mask[v // 2, v - 1] = False
    out = [_seen(image, int(i), int(j), v) for i, j in zip(*np.nonzero(mask), strict=True)]
    out.sort(key=_order)
    return tuple(out)


def ahead(image: np.ndarray) -> str:
    """Type of the cell directly ahead of the agent (``empty``, ``wall``, ``door``, ...)."""
    v = image.shape[0]
    return IDX_TO_OBJECT[int(image[v // 2, v - 2, 0])]


def view_to_grid(col: int, row: int, direction: int, forward: int, right: int) -> tuple[int, int]:
    """A view cell (``forward`` ahead, ``right`` to the right) -> its grid cell."""
    dx, dy = DIR_VEC[direction]
    rx, ry = -dy, dx
    return col + forward * dx + right * rx, row + forward * dy + right * ry


class CellMap:
    """Every cell the agent has seen this episode, as its last observed code (``UNSEEN``: never
    seen), in grid coordinates from the agent's odometry."""

    def __init__(self, width: int, height: int, view: int) -> None:
        self.codes = np.full((width, height), UNSEEN, dtype=np.int64)
        #: cells the agent stood on (its own cell never shows in its view, but it is free floor)
        self.visited = np.zeros((width, height), dtype=bool)
        self.seen = 0  # cells known (seen or stood on)
        self.view = view
        v = view
        i, j = np.meshgrid(np.arange(v), np.arange(v), indexing="ij")
        self._fwd = (v - 1 - j).ravel()
        self._right = (i - v // 2).ravel()
        self._own = (v // 2) * v + (v - 1)  # the agent's own cell in the flattened view

    def update(self, image: np.ndarray, col: int, row: int, direction: int) -> None:
        codes = image_codes(image).ravel()
        seen = codes >= 18  # type 0 = unseen
        seen[self._own] = False
        dx, dy = DIR_VEC[direction]
        gc = col + self._fwd * dx - self._right * dy
        gr = row + self._fwd * dy + self._right * dx
        w, h = self.codes.shape
        ok = seen & (gc >= 0) & (gc < w) & (gr >= 0) & (gr < h)
        self.codes[gc[ok], gr[ok]] = codes[ok]
        if 0 <= col < w and 0 <= row < h:
            self.visited[col, row] = True
        self.seen = int(np.count_nonzero(self.known()))

    def known(self) -> np.ndarray:
        """(W, H) bool: cells seen or stood on."""
        return (self.codes >= 0) | self.visited

    def passable(self) -> np.ndarray:
        """(W, H) bool: cells a path may cross (seen empty floor or an open door, or a cell stood
        on and not seen since)."""
        t = self.codes // 18
        state = self.codes % 3
        free = (self.codes >= 0) & ((t == _EMPTY) | (t == _FLOOR) | ((t == _DOOR) & (state == 0)))
        return free | (self.visited & (self.codes < 0))

    def unseen_ahead(self, col: int, row: int, direction: int) -> bool:
        """Whether the cell ahead of (col, row, direction) is in the grid and never seen."""
        dx, dy = DIR_VEC[direction]
        c, r = col + dx, row + dy
        w, h = self.codes.shape
        return 0 <= c < w and 0 <= r < h and not (self.codes[c, r] >= 0 or self.visited[c, r])

    def unexplored(self, col: int, row: int) -> bool:
        """Whether a never-seen cell borders a cell reachable from (col, row) over free cells
        (explore's precondition, as the map knows it)."""
        known, free = self.known(), self.passable()
        w, h = free.shape
        todo, done = [(col, row)], {(col, row)}
        while todo:
            c, r = todo.pop()
            for dx, dy in DIR_VEC:
                nc, nr = c + dx, r + dy
                if not (0 <= nc < w and 0 <= nr < h) or (nc, nr) in done:
                    continue
                if not known[nc, nr]:
                    return True
                if free[nc, nr]:
                    done.add((nc, nr))
                    todo.append((nc, nr))
        return False
