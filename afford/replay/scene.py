"""The objects lying in the world during one episode, as the log tells (pure: no rerun).

An episode starts from its logged layout (``/afford/episode`` start message, ``layout``:
``objects`` as layout records ``{id, <properties>, x, y, angle}``, and ``held``). After that the
log itself says what every skill did: each ``/afford/trajectory`` message carries ``events``, a
list of ``{"kind": ..., "object": <layout record>}``:

- ``picked``: the object was grasped, so it leaves the arena;
- ``dropped``: the object was put down, at the pose in its record (where the world really put
  it), so it is back in the arena;
- any other kind whose object lies in the arena (a world that pushes objects, say) moves that
  object to the pose in the record; other events change nothing drawn.

Older logs have no ``events``. For them the change is inferred from the experience's snapshots
(through the world's :meth:`~afford.worlds.drawing.Drawing.held`): a source holding nothing and
a destination holding an object means that object was picked; a source holding an object and a
destination holding nothing means it was dropped, and since those logs do not say where, it is
drawn at the robot's gripper point (robot radius ahead of the destination pose, along the
heading), turned to the robot's heading. Such a drop position is approximate (the world puts
objects a little further out, on the first free spot); objects picked again later are still
removed by id, so the approximation never outlives the next pick.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from afford.types import Experience, JSONDict
from afford.worlds.drawing import Drawing

PICKED = "picked"
DROPPED = "dropped"


def _oid(obj: Mapping[str, Any]) -> int | None:
    try:
        return int(obj["id"])
    except (KeyError, TypeError, ValueError):
        return None


class Scene:
    """The objects lying in the arena during one episode, by id (layout records)."""

    def __init__(self, layout: JSONDict, drawing: Drawing, config: Any) -> None:
        self.drawing = drawing
        self.config = config
        self.objects: dict[int, JSONDict] = {}
        for o in layout.get("objects") or []:
            oid = _oid(o)
            if oid is not None:
                self.objects[oid] = dict(o)

    def apply_events(self, events: Iterable[Mapping[str, Any]]) -> bool:
        """Apply the logged events of one skill; True when the drawn objects changed."""
        changed = False
        for ev in events:
            obj = ev.get("object")
            if not isinstance(obj, Mapping):
                continue
            oid = _oid(obj)
            if oid is None:
                continue
            kind = ev.get("kind")
            if kind == PICKED:
                changed = self.objects.pop(oid, None) is not None or changed
            elif kind == DROPPED or oid in self.objects:
                self.objects[oid] = dict(obj)
                changed = True
        return changed

    def infer(self, e: Experience) -> bool:
        """Old logs (no events): infer a pick or drop from the snapshots (module docstring)."""
        src, dest = self.drawing.held(e.src), self.drawing.held(e.dest)
        if src is None and dest is not None:
            oid = _oid(dest)
            return oid is not None and self.objects.pop(oid, None) is not None
        if src is not None and dest is None:
            oid = _oid(src)
            pose = self.drawing.pose(e.dest)
            if oid is None or pose is None:
                return False
            x, y, theta = pose
            r = self.drawing.robot_radius(self.config)
            self.objects[oid] = {**src, "x": x + r * math.cos(theta),
                                 "y": y + r * math.sin(theta), "angle": theta}
            return True
        return False

    def step(self, e: Experience, trajectory: Mapping[str, Any] | None) -> bool:
        """Update for experience ``e``: its logged events if any, else :meth:`infer`."""
        events = trajectory.get("events") if trajectory is not None else None
        if isinstance(events, list):
            return self.apply_events(events)
        return self.infer(e)

    def records(self) -> list[JSONDict]:
        """The objects lying in the arena now, in layout order then drop order (records are
        replaced, never changed in place, so rows may share them)."""
        return list(self.objects.values())
