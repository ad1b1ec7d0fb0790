"""Shared type aliases and the plain-data records that cross module boundaries.

Everything here is JSON-serialisable through ``to_dict`` / ``from_dict`` so that
snapshots and experiences can be logged to MCAP and read back by any tool.
Units: millimetres, radians, seconds (see DESIGN.md, "Units and frames").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

#: The agent's action space, in the fixed order used everywhere (internal-state strings,
#: Discrete(4) indices, tables).
ACTIONS: tuple[str, ...] = ("find", "goto", "pick", "drop")
ActionName = Literal["find", "goto", "pick", "drop"]

#: Outcome of an action as reported by the action itself.
Outcome = Literal["success", "failure"]
#: Output of a learned outcome condition (paper 2.2: triple-valued).
ConditionValue = Literal["success", "failure", "undetermined"]
#: Characters of the internal-state string for each condition value (DESIGN.md, "Internal state").
CONDITION_CHARS: dict[str, str] = {"success": "1", "failure": "0", "undetermined": "u"}

COLORS: tuple[str, ...] = ("red", "green", "blue", "yellow", "purple", "orange")
SHAPES: tuple[str, ...] = ("circle", "square", "triangle")

JSONDict = dict[str, Any]
FloatArray = np.ndarray  # 1-D or 2-D float64 arrays
Rng = np.random.Generator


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
    """The complete sensory reading at one instant (DESIGN.md, "The world").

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


@dataclass(frozen=True)
class Experience:
    """One execution of one action (paper 3.1): source/destination snapshots, outcome, reward.

    ``src_state`` / ``dest_state`` are internal-state labels, filled in by train-policy runs.
    """

    episode: int
    step: int
    action: str
    outcome: str  # "success" | "failure"
    degree: float  # in [0, 1]
    reward: float
    src: Snapshot
    dest: Snapshot
    t_start: float
    t_end: float
    terminated: bool
    truncated: bool
    src_state: str | None = None
    dest_state: str | None = None

    def to_dict(self) -> JSONDict:
        return {
            "episode": self.episode, "step": self.step, "action": self.action,
            "outcome": self.outcome, "degree": self.degree, "reward": self.reward,
            "src": self.src.to_dict(), "dest": self.dest.to_dict(), "t_start": self.t_start,
            "t_end": self.t_end, "terminated": self.terminated, "truncated": self.truncated,
            "src_state": self.src_state, "dest_state": self.dest_state,
        }

    @staticmethod
    def from_dict(d: JSONDict) -> Experience:
        return Experience(
            episode=int(d["episode"]),
            step=int(d["step"]),
            action=str(d["action"]),
            outcome=str(d["outcome"]),
            degree=float(d["degree"]),
            reward=float(d["reward"]),
            src=Snapshot.from_dict(d["src"]),
            dest=Snapshot.from_dict(d["dest"]),
            t_start=float(d["t_start"]),
            t_end=float(d["t_end"]),
            terminated=bool(d["terminated"]),
            truncated=bool(d["truncated"]),
            src_state=d.get("src_state"),
            dest_state=d.get("dest_state"),
        )
