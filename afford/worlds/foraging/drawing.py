"""How ``afford replay`` draws the foraging world (its :class:`afford.worlds.drawing.Drawing`).

The arena is a rectangle of walls; the robot a circle with a heading line and the camera's view
cone (the config's fov; its range, drawn no longer than the arena diagonal, since the walls
block the view beyond it anyway). Objects are drawn with the world's own geometry
(:meth:`WorldObject.outline` and :attr:`WorldObject.radius`, the shapes pymunk simulates) in
their colour. Snapshots are :class:`afford.worlds.foraging.types.Snapshot`: odometry pose and
the held object.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from afford.types import JSONDict
from afford.worlds.drawing import Color, Extent, RobotPose, Strip, circle
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.objects import WorldObject

#: Object colours by colour name (the config's ``objects.colors``).
COLORS: dict[str, Color] = {
    "red": (220, 50, 47), "green": (60, 170, 60), "blue": (38, 110, 220),
    "yellow": (230, 200, 20), "purple": (150, 80, 200), "orange": (240, 140, 20),
}
#: Trajectory colours by skill.
ACTION_COLORS: dict[str, Color] = {
    "find": (90, 160, 255), "goto": (80, 200, 120), "pick": (255, 150, 40),
    "drop": (200, 110, 230),
}
DEFAULT_COLOR: Color = (160, 160, 160)
WALL_COLOR: Color = (200, 200, 200)
ROBOT_COLOR: Color = (240, 240, 240)
CAMERA_COLOR: Color = (255, 255, 120, 90)


def _object(obj: JSONDict) -> WorldObject:
    return WorldObject(id=int(obj.get("id", -1)), color=str(obj.get("color", "")),
                       shape=str(obj["shape"]), size=float(obj["size"]),
                       x=float(obj.get("x", 0.0)), y=float(obj.get("y", 0.0)),
                       angle=float(obj.get("angle", 0.0)))


class ForagingDrawing:
    """The foraging world's drawing (stateless; one instance serves every config)."""

    #: Object properties in millimetres besides the pose's x and y: the logs' Foxglove channels
    #: give them in metres, like the geometry (afford/logs/foxglove.py).
    length_properties = ("size",)

    def extent(self, config: ForagingConfig, layout: JSONDict) -> Extent:
        arena = layout.get("arena") or {}
        return (0.0, 0.0, float(arena.get("width", config.arena.width)),
                float(arena.get("height", config.arena.height)))

    def scenery(self, config: ForagingConfig, layout: JSONDict) -> list[Strip]:
        _, _, w, h = self.extent(config, layout)
        walls = np.array([(0, 0), (w, 0), (w, h), (0, h), (0, 0)], dtype=float)
        return [Strip(walls, WALL_COLOR, 12.0)]

    def robot(self, config: ForagingConfig) -> list[Strip]:
        r = self.robot_radius(config)
        heading = np.array([(0.0, 0.0), (r * 1.3, 0.0)])
        return [Strip(circle(r, 32), ROBOT_COLOR, 10.0), Strip(heading, ROBOT_COLOR, 10.0)]

    def sensors(self, config: ForagingConfig) -> list[Strip]:
        fov = float(config.camera.fov)
        rng = min(float(config.camera.range), math.hypot(config.arena.width, config.arena.height))
        arc = np.linspace(-fov / 2.0, fov / 2.0, 17)
        cone = np.vstack([[0.0, 0.0], np.stack([rng * np.cos(arc), rng * np.sin(arc)], 1),
                          [0.0, 0.0]])
        return [Strip(cone, CAMERA_COLOR, 4.0)]

    def robot_radius(self, config: ForagingConfig) -> float:
        return float(config.robot.radius)

    def outline(self, obj: JSONDict) -> np.ndarray:
        pts = _object(obj).outline()
        return np.array([*pts, pts[0]], dtype=float)  # closed, as closed() does (no vstack)

    def radius(self, obj: JSONDict) -> float:
        return _object(obj).radius

    def color(self, obj: JSONDict) -> Color:
        return COLORS.get(str(obj.get("color")), DEFAULT_COLOR)

    def action_color(self, action: str) -> Color:
        return ACTION_COLORS.get(action, (255, 255, 255))

    def pose(self, snapshot: Any) -> RobotPose | None:
        p = getattr(snapshot, "pose", None)
        return None if p is None else (float(p.x), float(p.y), float(p.theta))

    def held(self, snapshot: Any) -> JSONDict | None:
        h = getattr(snapshot, "held", None)
        if h is None:
            return None
        return {"id": h.id, "color": h.color, "shape": h.shape, "size": h.size}


DRAWING = ForagingDrawing()

__all__ = ["ACTION_COLORS", "COLORS", "DRAWING", "ForagingDrawing"]
