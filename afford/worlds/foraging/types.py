"""Plain-data records of the foraging world's sensors: pose, camera reports, snapshot.

Units: millimetres, radians, seconds (docs/foraging.md). ``Snapshot.to_dict`` /
``Snapshot.from_dict`` are the JSON form logged to MCAP.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from afford.types import JSONDict

#: The skills of the foraging world, in the fixed order of internal-state strings and of the
#: Gymnasium env's Discrete(4) indices.
SKILLS: tuple[str, ...] = ("find", "goto", "pick", "drop")
COLORS: tuple[str, ...] = ("red", "green", "blue", "yellow", "purple", "orange")
SHAPES: tuple[str, ...] = ("circle", "square", "triangle")


@dataclass(frozen=True)
class Pose:
    """Robot odometry: position (mm) and heading (rad, counter-clockwise from +x, in (-pi, pi])."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class SeenObject:
    """One object reported by the camera."""

    id: int  # world object id (stable within an episode; not part of the feature language)
    color: str
    shape: str
    size: float  # mm, diameter / side length
    distance: float  # mm, from the gripper point to the object's nearest surface
    bearing: float  # rad, relative to the robot heading, in (-pi, pi]


@dataclass(frozen=True)
class HeldObject:
    id: int
    color: str
    shape: str
    size: float


@dataclass(frozen=True)
class Snapshot:
    """The complete sensory reading at one instant (docs/foraging.md).

    ``visible`` is sorted by distance, so ``visible[0]`` is "the closest visible object" x of
    the feature language.
    """

    t: float  # simulated time, s
    pose: Pose
    sonar: tuple[float, ...]  # mm, ring of ranges, first beam straight ahead, counter-clockwise
    holding: bool
    held: HeldObject | None
    visible: tuple[SeenObject, ...] = field(default_factory=tuple)

    @property
    def closest(self) -> SeenObject | None:
        return self.visible[0] if self.visible else None

    def to_dict(self) -> JSONDict:
        h = self.held
        return {
            "t": self.t,
            "pose": {"x": self.pose.x, "y": self.pose.y, "theta": self.pose.theta},
            "sonar": list(self.sonar),
            "holding": self.holding,
            "held": None if h is None else {"id": h.id, "color": h.color, "shape": h.shape,
                                            "size": h.size},
            "visible": [{"id": o.id, "color": o.color, "shape": o.shape, "size": o.size,
                         "distance": o.distance, "bearing": o.bearing} for o in self.visible],
        }

    @staticmethod
    def from_dict(d: JSONDict) -> Snapshot:
        held = d.get("held")
        return Snapshot(
            t=float(d["t"]),
            pose=Pose(**d["pose"]),
            sonar=tuple(float(s) for s in d["sonar"]),
            holding=bool(d["holding"]),
            held=HeldObject(**held) if held else None,
            visible=tuple(SeenObject(**o) for o in d["visible"]),
        )
