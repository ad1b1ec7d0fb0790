"""The few Chipmunk2D calls the foraging world makes every control tick, without pymunk's wrappers.

pymunk's ``Body.velocity``, ``Space.segment_query_first`` and ``Shape.point_query`` are thin
Python wrappers around one Chipmunk2D C function each (pymunk 7: ``cpBodySetVelocity``,
``cpSpaceSegmentQueryFirst``, ``cpShapePointQuery``), plus bookkeeping the foraging world never
needs on its hot path (result objects built from the C structs, asserts). At ~1 us of Python per
call against ~0.5 us of C, the wrappers were a large part of a control tick (bench/simulate.py).
These helpers call the same C functions with the same arguments through pymunk's own cffi
binding (``pymunk._chipmunk``), so every reading is the same bits. The physics step itself is
pymunk's public ``Space.step`` (:func:`step`): calling ``cpSpaceStep`` directly saved nothing
measurable (bench/chipmunk_step.py).

pymunk is pinned below 8 in pyproject.toml (its cffi binding is not public API);
tests/test_world.py compares every helper with the pymunk call it replaces.
"""

from __future__ import annotations

from typing import Any

import pymunk
from pymunk._chipmunk import ffi, lib

_SEGMENT_FIRST = lib.cpSpaceSegmentQueryFirst
_POINT_QUERY = lib.cpShapePointQuery
set_velocity = lib.cpBodySetVelocity
"""``cpBodySetVelocity(body_ptr, (vx, vy))``: what ``Body.velocity = (vx, vy)`` calls."""
set_angular_velocity = lib.cpBodySetAngularVelocity
"""``cpBodySetAngularVelocity(body_ptr, w)``: what ``Body.angular_velocity = w`` calls."""
get_position = lib.cpBodyGetPosition
"""``cpBodyGetPosition(body_ptr)``: a struct with ``.x``, ``.y`` (``Body.position``)."""
get_angle = lib.cpBodyGetAngle
"""``cpBodyGetAngle(body_ptr)`` (``Body.angle``)."""


def body_ptr(body: pymunk.Body) -> Any:
    """The C body behind a pymunk body (valid while ``body`` lives)."""
    return body._body


def step(space: pymunk.Space, dt: float, n: int) -> None:
    """``n`` physics steps of ``dt`` through pymunk's public ``Space.step``.

    A shortcut that called ``cpSpaceStep`` directly (skipping ``Space.step``'s locking and its
    queues of additions and removals) saved nothing measurable on the whole command
    (bench/chipmunk_step.py), so the physics step is pymunk's own."""
    for _ in range(n):
        space.step(dt)


class Queries:
    """Segment and point queries of one space with reused result structs (not thread-safe:
    one per world)."""

    def __init__(self, space: pymunk.Space) -> None:
        self._space = space._space
        self._seg = ffi.new("cpSegmentQueryInfo *")
        self._pt = ffi.new("cpPointQueryInfo *")

    def segment_alpha(self, start: tuple[float, float], end: tuple[float, float],
                      shape_filter: pymunk.ShapeFilter) -> float | None:
        """``segment_query_first(start, end, 0, filter).alpha``, or None when nothing is hit."""
        if _SEGMENT_FIRST(self._space, start, end, 0.0, shape_filter, self._seg):
            return float(self._seg.alpha)
        return None

    def blocked(self, start: tuple[float, float], end: tuple[float, float],
                shape_filter: pymunk.ShapeFilter) -> bool:
        """``segment_query_first(start, end, 0, filter) is not None``."""
        return bool(_SEGMENT_FIRST(self._space, start, end, 0.0, shape_filter, self._seg))

    def distance(self, shape: pymunk.Shape, p: tuple[float, float]) -> float:
        """``shape.point_query(p).distance``."""
        return float(_POINT_QUERY(shape._shape, p, self._pt))
