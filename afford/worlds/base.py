"""The world interface: what a world declares and does so that afford can learn in it.

A *world* is anything with closed-loop skills whose outcomes it reports itself (paper 2.1). The
pipeline (``simulate -> learn-conditions -> train-policy -> replay -> experiment``) touches a
world only through the two things defined here (docs/worlds.md walks through adding one):

- :class:`World`, the running instance (one per process and config): seeded ``reset``, one
  ``run_skill`` per skill execution returning a :class:`SkillResult`, ``snapshot``, the held
  object's properties (for task filters) and the episode-start ``layout`` (for logs and replay);
- :class:`WorldKind`, the static declaration the registry (:mod:`afford.worlds`) hands out: the
  config model, the skills in internal-state order, the feature language, the snapshot codec and
  JSON schema of logs, and optional parts — an expert policy, hand-designed representations
  (expert, discretized) for comparisons, a Gymnasium observation encoder and drawing data for
  replay.

Nothing under ``afford/conditions``, ``afford/policy`` or ``afford/episode.py`` knows any
particular world.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from afford.types import JSONDict

if TYPE_CHECKING:
    from pydantic import BaseModel

    from afford.conditions.features import FeatureLanguage
    from afford.worlds.drawing import Drawing
    from afford.worlds.representation import Representation


@runtime_checkable
class Snapshot(Protocol):
    """The complete sensory reading of a world at one instant; any JSON-able record, immutable
    (the log writer encodes a snapshot once and reuses the text for the same object)."""

    @property
    def t(self) -> float:
        """Simulated time, s."""

    def to_dict(self) -> JSONDict:
        """The JSON form logged to MCAP (decoded again by ``WorldKind.snapshot_from_dict``)."""


def target_of(snapshot: Any) -> Any:
    """The object a snapshot's features describe: its optional ``target`` attribute (a
    hashable id), or None when it has none. The split test counts one unit per episode and
    target, and the explorer takes a skill once per state and target in an episode
    (docs/worlds.md, *Snapshots*)."""
    return getattr(snapshot, "target", None)


@dataclass(frozen=True)
class Event:
    """Something a skill did to an object, for task rewards and replay.

    ``kind`` is world-defined (foraging: ``picked``, ``dropped``); ``object`` is the object's
    layout record (``id`` plus the properties task filters may test, and its pose after the
    event, e.g. where a dropped object was put down).
    """

    kind: str
    object: JSONDict

    def to_dict(self) -> JSONDict:
        return {"kind": self.kind, "object": dict(self.object)}


@dataclass
class SkillResult:
    """What one execution of one skill reports (paper 3.1: an experience's outcome part).

    ``trace`` holds the agent's pose during the skill at the control rate as rows
    ``(t, x, y, heading)`` in the world's units. ``world_reward`` / ``world_terminated`` carry a
    world's own reward and end of episode when it has them (a task may use them); afford's
    own worlds report 0 / False and leave rewards to the task. ``world_truncated`` is the
    world's own time limit (Gymnasium's ``truncated``, e.g. Minigrid's ``max_steps``): the
    episode ends there, but its last state is not absorbing — the engine reports it as a
    truncation, not a termination, so a learner bootstraps from it. ``steps`` counts the
    primitive environment steps the execution took (None: the engine takes the difference of
    ``World.physics_steps``); train-policy's learning curve sums it.
    """

    skill: str
    outcome: str  # "success" | "failure"
    degree: float  # in [0, 1]
    t_start: float
    t_end: float
    events: tuple[Event, ...] = ()
    trace: list[tuple[float, float, float, float]] = field(default_factory=list)
    world_reward: float = 0.0
    world_terminated: bool = False
    world_truncated: bool = False
    steps: int | None = None


class World(Protocol):
    """A running world instance (see the module docstring)."""

    #: simulated time, s
    t: float
    #: physics (or primitive) steps since the last reset
    physics_steps: int

    def reset(self, rng: np.random.Generator, start_holding: bool | float = False) -> Snapshot:
        """A fresh episode drawn from ``rng``; returns the first snapshot.

        ``start_holding``: True/False forces whether the agent starts holding an extra object; a
        float is that probability (drawn from ``rng``). Worlds without the notion accept False.
        """

    def run_skill(self, skill: str) -> SkillResult:
        """Run one skill until it terminates and report its outcome from what was observed."""

    def snapshot(self) -> Snapshot:
        """The current snapshot."""

    def held_object(self) -> JSONDict | None:
        """The held object's layout record (``id`` and properties), or None."""

    def layout(self) -> JSONDict:
        """The episode's scene as plain data (logged at episode start, drawn by replay)."""


#: Where a world's task is: a shipped config name (``"tasks/minigrid-explore"``), a task file (a
#: path, e.g. package data beside the world's module: ``Path(__file__).with_name("x.yaml")``),
#: or a function of the world config giving one of those (or None).
TaskRef = str | os.PathLike[str] | Callable[[Any], "str | os.PathLike[str] | None"] | None

#: Builds a comparison representation of a world from the representation's argument
#: (``discretized:10`` -> ``"10"``, ``expert`` -> None) and the world config.
RepresentationFactory = Callable[[str | None, Any], "Representation"]


class ExpertPolicy(Protocol):
    """A scripted expert: the world's sanity check (``afford simulate --policy expert``)."""

    def __call__(self, snapshot: Any, config: Any) -> str: ...


@dataclass(frozen=True)
class Observation:
    """A Gymnasium observation encoder: the Box space's size/bounds and the encoding."""

    size: Callable[[Any], int]
    high: Callable[[Any], float]
    encode: Callable[[Any, Any], np.ndarray]  # (snapshot, world config) -> float32 vector


@dataclass(frozen=True)
class WorldKind:
    """The static declaration of a world kind (see the module docstring)."""

    name: str
    config: type[BaseModel]
    make: Callable[[Any], World]
    skills: tuple[str, ...]
    language: FeatureLanguage
    snapshot_from_dict: Callable[[JSONDict], Any]
    snapshot_schema: JSONDict
    #: properties of objects that task filters may test: name -> allowed values (None: a number)
    object_properties: Mapping[str, tuple[str, ...] | None] = field(default_factory=dict)
    #: event kinds its skills report (``picked``, ``dropped``, ...)
    events: tuple[str, ...] = ()
    #: whether its skills report a reward of its own (``SkillResult.world_reward``, Minigrid's):
    #: only then may a task's reward rule use the event ``world``
    world_reward: bool = False
    expert: ExpertPolicy | None = None
    representations: Mapping[str, RepresentationFactory] = field(default_factory=dict)
    observation: Observation | None = None
    drawing: Drawing | None = None  # for replay
    description: str = ""
    #: the exploration task ``afford simulate`` (and an experiment's exploration) runs when no
    #: task is given (a :data:`TaskRef`); None: the world-neutral ``tasks/explore``
    exploration_task: TaskRef = None
    #: the task ``train-policy``, ``plan`` and :class:`afford.envs.SkillEnv` run when no task is
    #: given (a :data:`TaskRef`); None: the world ships none, and they need one
    task: TaskRef = None
