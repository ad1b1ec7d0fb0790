"""A plain Gymnasium env as an afford world: skills are Python functions over its primitive steps.

:func:`gym_world` turns an env and a few functions into a :class:`~afford.worlds.base.WorldKind`
(docs/worlds.md walks through FrozenLake-v1):

- ``make_env(config)`` builds the env (``gymnasium.make(...)``);
- ``observe(env, obs)`` says what the agent senses as a flat record ``{name: value}`` (values
  bool, int, float, str or None): the snapshot, logged as it is;
- each skill is a function ``skill(ctl) -> bool`` that calls ``ctl.step(action)`` (one
  primitive step; it returns the env's observation) until the skill is done, reads
  ``ctl.record`` (the current record), ``ctl.env`` and ``ctl.done`` (the env ended the episode),
  and returns whether it succeeded, judged from what it observed;
- ``features`` name the record's fields the rules may test (:class:`Feature` of kinds
  ``bool``, ``num`` — None is NaN — and ``cat`` with the field's categories).

The env's own reward, ``terminated`` and ``truncated`` become ``SkillResult.world_reward`` /
``world_terminated`` / ``world_truncated`` (so a task uses them with ``event: world``); a skill
is cut off after ``max_steps`` primitive steps (a failure). ``reset`` draws the env's seed from
the episode's generator, so the same afford seed gives the same episodes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import create_model

from afford.conditions.features import Feature, FeatureLanguage, Relation
from afford.config import StrictModel
from afford.errors import AffordError
from afford.types import JSONDict
from afford.worlds.base import SkillResult, TaskRef, WorldKind

Scalar = bool | int | float | str | None
#: A skill: runs primitive steps through the control and says whether it succeeded.
Skill = Callable[["Control"], bool]
_NAN = float("nan")


@dataclass(frozen=True)
class GymSnapshot:
    """What the agent senses at one instant: simulated time (primitive steps) and the record."""

    t: float
    fields: tuple[tuple[str, Scalar], ...]

    def __getitem__(self, name: str) -> Scalar:
        return dict(self.fields)[name]

    def to_dict(self) -> JSONDict:
        return {"t": self.t, **dict(self.fields)}

    @staticmethod
    def from_dict(d: JSONDict) -> GymSnapshot:
        return GymSnapshot(float(d["t"]), tuple((k, v) for k, v in d.items() if k != "t"))


class SkillCutOff(Exception):
    """Raised inside a skill when it runs out of primitive steps."""


class Control:
    """What a skill function drives the env through (see the module docstring)."""

    def __init__(self, world: GymWorld, max_steps: int) -> None:
        self._world = world
        self._left = max_steps
        self.env = world.env
        self.reward = 0.0
        self.terminated = False
        self.truncated = False
        self.steps = 0

    @property
    def record(self) -> dict[str, Scalar]:
        return dict(self._world.fields)

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated

    def step(self, action: Any) -> Any:
        """One primitive step (nothing once the env ended the episode); the env's observation."""
        if self.done:
            return self._world.obs
        if self._left <= 0:
            raise SkillCutOff
        self._left -= 1
        obs, reward, terminated, truncated, _ = self.env.step(action)
        self._world.advance(obs)
        self.reward += float(reward)
        self.terminated = self.terminated or bool(terminated)
        self.truncated = self.truncated or bool(truncated)
        self.steps += 1
        return obs


class GymWorld:
    """A running Gymnasium env behind afford's world interface (:class:`afford.worlds.base.World`)."""

    def __init__(self, cfg: Any, spec: _Spec) -> None:
        self.cfg = cfg
        self.spec = spec
        self.env = spec.make_env(cfg)
        self.t = 0.0
        self.physics_steps = 0
        self.obs: Any = None
        self.fields: tuple[tuple[str, Scalar], ...] = ()

    def advance(self, obs: Any) -> None:
        self.obs = obs
        self.t += 1.0
        self.physics_steps += 1
        self.fields = self._observe(obs)

    def _observe(self, obs: Any) -> tuple[tuple[str, Scalar], ...]:
        rec = self.spec.observe(self.env, obs)
        return tuple((str(k), v) for k, v in rec.items())

    def reset(self, rng: Any, start_holding: bool | float = False) -> GymSnapshot:
        if start_holding is not False and start_holding != 0:
            raise AffordError(f"start_holding: the {self.spec.name} world starts as its "
                              f"Gymnasium env resets; expected false or 0, got "
                              f"{start_holding!r} (use a task such as tasks/explore)")
        self.obs, _ = self.env.reset(seed=int(rng.integers(2**31 - 1)))
        self.t, self.physics_steps = 0.0, 0
        self.fields = self._observe(self.obs)
        return self.snapshot()

    def snapshot(self) -> GymSnapshot:
        return GymSnapshot(self.t, self.fields)

    def run_skill(self, skill: str) -> SkillResult:
        fn = self.spec.skills.get(skill)
        if fn is None:
            raise ValueError(f"skill: expected one of {list(self.spec.skills)}, got {skill!r}")
        ctl = Control(self, self.spec.max_steps)
        t0 = self.t
        try:
            ok = bool(fn(ctl))
        except SkillCutOff:
            ok = False
        return SkillResult(skill, "success" if ok else "failure", 1.0 if ok else 0.0, t0, self.t,
                           world_reward=ctl.reward, world_terminated=ctl.terminated,
                           world_truncated=ctl.truncated and not ctl.terminated,
                           steps=ctl.steps)

    def held_object(self) -> JSONDict | None:
        return None

    def layout(self) -> JSONDict:
        return {"objects": [], "start": dict(self.fields)}


@dataclass(frozen=True)
class _Spec:
    name: str
    make_env: Callable[[Any], Any]
    observe: Callable[[Any, Any], Mapping[str, Scalar]]
    skills: Mapping[str, Skill]
    max_steps: int


def _row(features: Sequence[Feature]) -> Callable[[GymSnapshot], list[float]]:
    def row(s: GymSnapshot) -> list[float]:
        rec = dict(s.fields)
        out: list[float] = []
        for f in features:
            v = rec.get(f.name)
            if v is None:
                out.append(0.0 if f.kind == "bool" else _NAN)
            elif f.kind == "cat":
                cats = f.categories or ()
                out.append(float(cats.index(v)) if v in cats else _NAN)
            else:
                out.append(float(v))
        return out

    return row


_SCHEMA_TYPES = {"bool": ["boolean", "null"], "num": ["number", "null"],
                 "cat": ["string", "integer", "null"]}


def gym_world(name: str, make_env: Callable[[Any], Any],
              skills: Mapping[str, Skill], features: Sequence[Feature],
              observe: Callable[[Any, Any], Mapping[str, Scalar]], *,
              relations: Sequence[Relation] = (), config: type[StrictModel] | None = None,
              max_steps: int = 100, description: str = "",
              exploration_task: TaskRef = None, task: TaskRef = None) -> WorldKind:
    """The :class:`WorldKind` of a Gymnasium env with Python skills (module docstring).

    ``config`` is the world's config model (it must have ``kind: Literal[name]``); by default
    one with ``kind`` and ``name`` only. ``exploration_task`` / ``task`` are its own tasks (a
    task file beside the module, say); None: the world-neutral ``tasks/explore`` / none.
    """
    if config is None:
        config = create_model(f"{name.title().replace('-', '')}Config", __base__=StrictModel,
                              kind=(Literal[name], name), name=(str, name))  # type: ignore[call-overload]
    spec = _Spec(name, make_env, observe, dict(skills), max_steps)
    schema = {"type": "object", "required": ["t"],
              "properties": {"t": {"type": "number"},
                             **{f.name: {"type": _SCHEMA_TYPES[f.kind]} for f in features}}}
    return WorldKind(
        name=name, config=config, make=lambda cfg: GymWorld(cfg, spec), skills=tuple(skills),
        language=FeatureLanguage(name, tuple(features), _row(features), relations=relations),
        snapshot_from_dict=GymSnapshot.from_dict, snapshot_schema=schema,
        world_reward=True, description=description, exploration_task=exploration_task,
        task=task)


__all__ = ["Control", "GymSnapshot", "GymWorld", "Skill", "gym_world"]
