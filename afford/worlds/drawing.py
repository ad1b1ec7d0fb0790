"""How a world is drawn: the :class:`Drawing` protocol that ``afford replay`` draws worlds with.

Replay knows no particular world. It reads a run's log (episode-start layouts, the agent's
trajectory during every skill, the objects the skills picked or dropped) and asks the world's
``Drawing`` (``WorldKind.drawing``, None for a world that cannot be drawn) how each part looks:

- the static scene of an episode-start layout (:meth:`Drawing.scenery`, e.g. arena walls) and
  the region worth viewing (:meth:`Drawing.extent`, for the blueprint's visual bounds);
- the robot in its own frame (x forward): its body (:meth:`Drawing.robot`), its sensors
  (:meth:`Drawing.sensors`, e.g. a camera cone) and its radius (:meth:`Drawing.robot_radius`:
  a held object is drawn just in front of it);
- an object, from its layout record (``id`` plus the world's properties and pose ``x``, ``y``,
  ``angle``, as in the episode-start ``layout["objects"]`` and in logged events): its outline
  polygon in the world frame, its bounding radius and its colour;
- the colour of each skill's trajectory (:meth:`Drawing.action_color`);
- what a logged snapshot says about the robot (:meth:`Drawing.pose`) and the object it holds
  (:meth:`Drawing.held`), used for poses between trajectory samples and for old logs.

Units are the world's (foraging: millimetres and radians; Minigrid: cells); the world frame is
y-up. An optional attribute ``metres_per_unit`` (default 0.001) scales them to metres for the
logs' Foxglove channels (:mod:`afford.logs.foxglove`), which give object metadata in metres too:
the pose's ``x`` and ``y`` and the properties an optional attribute ``length_properties`` names
(foraging: ``("size",)``).
Colours are RGB or RGBA tuples of 0..255 ints. Every method is pure and cheap: replay calls
:meth:`Drawing.outline` for every object each time the set of objects changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from afford.types import JSONDict

#: An RGB or RGBA colour, 0..255 per channel.
Color = tuple[int, int, int] | tuple[int, int, int, int]
#: (x_min, y_min, x_max, y_max) of the region worth viewing, world frame.
Extent = tuple[float, float, float, float]
#: (x, y, heading) of the robot, world frame.
RobotPose = tuple[float, float, float]


@dataclass(frozen=True)
class Strip:
    """A polyline to draw: ``points`` (k, 2) float, a colour and a line radius (world units)."""

    points: np.ndarray
    color: Color
    radius: float


@runtime_checkable
class Drawing(Protocol):
    """What a world implements to be drawn by ``afford replay`` (see the module docstring).

    ``config`` is always the world's validated config model (``WorldKind.config``);
    ``layout`` an episode-start layout (``World.layout()``); ``obj`` an object's layout record;
    ``snapshot`` a logged snapshot as decoded by ``WorldKind.snapshot_from_dict``.
    """

    def extent(self, config: Any, layout: JSONDict) -> Extent:
        """The region worth viewing (the arena), for the world view's visual bounds."""
        ...

    def scenery(self, config: Any, layout: JSONDict) -> list[Strip]:
        """Static geometry in the world frame (walls, fixed obstacles), drawn once."""
        ...

    def robot(self, config: Any) -> list[Strip]:
        """The robot's body in its own frame (x forward), e.g. a circle and a heading line."""
        ...

    def sensors(self, config: Any) -> list[Strip]:
        """The robot's sensors in its own frame, e.g. the camera's view cone."""
        ...

    def robot_radius(self, config: Any) -> float:
        """Radius of the robot's footprint; its gripper point is this far ahead of its centre."""
        ...

    def outline(self, obj: JSONDict) -> np.ndarray:
        """Closed outline polygon (k + 1, 2) of an object in the world frame (first point last)."""
        ...

    def radius(self, obj: JSONDict) -> float:
        """Radius of the object's bounding circle."""
        ...

    def color(self, obj: JSONDict) -> Color:
        """Colour the object is drawn in."""
        ...

    def action_color(self, action: str) -> Color:
        """Colour of the robot's path while it runs skill ``action``."""
        ...

    def pose(self, snapshot: Any) -> RobotPose | None:
        """The robot's pose in a snapshot (None: the snapshot does not say)."""
        ...

    def held(self, snapshot: Any) -> JSONDict | None:
        """The held object's record in a snapshot (``id`` plus properties), None: nothing held."""
        ...


def closed(points: np.ndarray) -> np.ndarray:
    """``points`` (k, 2) with its first point appended (a closed polyline)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.vstack([pts, pts[:1]]) if len(pts) else pts


def circle(radius: float, n: int = 32, x: float = 0.0, y: float = 0.0) -> np.ndarray:
    """Closed polyline (n + 1, 2) of a circle."""
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    return np.stack([x + radius * np.cos(a), y + radius * np.sin(a)], axis=1)


__all__ = ["Color", "Drawing", "Extent", "RobotPose", "Strip", "circle", "closed"]
