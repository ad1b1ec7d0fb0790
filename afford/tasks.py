"""Tasks as config: rewards, termination and every other episode rule (docs/architecture.md).

A task file (``configs/tasks/*.yaml``) is the only place episode rules live — exploration for
``afford simulate`` is a task too (``configs/tasks/explore.yaml``). It declares

* ``rewards``: an ordered list of rules, first match wins, no match = 0. Each rule names an
  ``event``: one of the world's object events (foraging: ``picked`` — a pick grasped an object,
  ``dropped`` — a drop put one down), ``action`` (any skill ended; ``action_name`` restricts
  it) or ``world`` (the world's own reward times ``reward``; only for a world that has one,
  ``WorldKind.world_reward``: Minigrid). Further keys
  filter the object involved by the world's object properties: ``color: red`` (equality) or
  ``size_min`` / ``size_max`` (bounds on a numeric property).
* ``terminate_when``: the episode ends when the agent holds an object matching this filter
  (``{}`` any object, null never); it also ends when the world itself says so.
* ``max_actions`` (truncation), ``start_holding`` (true / false, or the probability that an
  episode starts with an extra object held), ``gamma``, the ``evaluation`` protocol and the
  ``learning`` settings of ``afford train-policy`` (:mod:`afford.policy.config`).

Property filters are checked against the world (:func:`check_task`) before a run starts.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ConfigDict, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from afford.config import StrictModel, key_error, load_config, load_yaml, validate
from afford.constants import MAX_SEED
from afford.errors import ConfigError
from afford.policy.config import LearningConfig
from afford.types import JSONDict
from afford.worlds.base import SkillResult

GENERIC_EVENTS: tuple[str, ...] = ("action", "world")
#: A task name: one safe path component (an experiment makes jobs/train/<name>/ of it).
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,99}")
#: Largest reward magnitude of a rule, and of a numeric filter bound.
MAX_REWARD = 1e6
MAX_FILTER = 1e15
#: Most actions one evaluation may run (episodes * max_actions; shipped: 30 * 20 = 600).
MAX_EVALUATION_ACTIONS = 100_000


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


class ObjectFilter(StrictModel):
    """Filter on an object's properties; an empty filter matches every object.

    Keys are the world's object property names (equality) or ``<property>_min`` /
    ``<property>_max`` for a numeric property (inclusive bounds).
    """

    model_config = ConfigDict(extra="allow", validate_assignment=True)

    @model_validator(mode="after")
    def _finite_filters(self) -> ObjectFilter:
        extra = self.model_extra or {}
        for key, want in extra.items():
            if isinstance(want, float) and not math.isfinite(want):
                raise key_error(key, f"expected a finite number, got {want!r}")
            if isinstance(want, int | float) and not isinstance(want, bool) \
                    and abs(want) > MAX_FILTER:
                raise key_error(key, f"expected a number in [-{MAX_FILTER:g}, {MAX_FILTER:g}], "
                                     f"got {want!r}")
        for key, low in extra.items():  # an empty interval matches nothing (never terminates)
            high = extra.get(key[:-4] + "_max") if key.endswith("_min") else None
            if _is_number(low) and _is_number(high) and low > high:
                raise key_error(key[:-4] + "_max", f"expected >= {key} ({low:g}), got {high:g}")
        return self

    def tests(self) -> dict[str, Any]:
        return dict(self.model_extra or {})

    def matches(self, obj: Mapping[str, Any]) -> bool:
        for key, want in self.tests().items():
            if key.endswith("_min") and key not in obj:
                v = obj.get(key[:-4])
                if v is None or v < want:
                    return False
            elif key.endswith("_max") and key not in obj:
                v = obj.get(key[:-4])
                if v is None or v > want:
                    return False
            elif obj.get(key) != want:
                return False
        return True

    def check(self, properties: Mapping[str, tuple[str, ...] | None], where: str) -> None:
        """One-line ConfigError unless every key is a property of the world with a valid value."""
        for key, want in self.tests().items():
            prop, bound = key, False
            if key not in properties and key.endswith(("_min", "_max")):
                prop, bound = key[:-4], True
            if prop not in properties:
                raise ConfigError(f"{where}.{key}': unknown object property; expected one of "
                                  f"{_filter_keys(properties)}")
            allowed = properties[prop]
            if bound or allowed is None:
                if allowed is not None:
                    raise ConfigError(f"{where}.{key}': '{prop}' is categorical; expected "
                                      f"'{prop}: <one of {', '.join(allowed)}>'")
                if isinstance(want, bool) or not isinstance(want, int | float) \
                        or not math.isfinite(want) or (bound and want < 0 and prop == "size"):
                    raise ConfigError(f"{where}.{key}': expected a finite number, got {want!r}")
                if not bound:
                    raise ConfigError(f"{where}.{key}': '{prop}' is numeric; expected "
                                      f"'{prop}_min' / '{prop}_max'")
            elif want not in allowed:
                raise ConfigError(f"{where}.{key}': expected one of {list(allowed)}, got {want!r}")


def _filter_keys(properties: Mapping[str, tuple[str, ...] | None]) -> list[str]:
    keys: list[str] = []
    for p, allowed in properties.items():
        keys += [p] if allowed is not None else [f"{p}_min", f"{p}_max"]
    return keys


class RewardRule(ObjectFilter):
    event: str = Field(description="an object event of the world, 'action' or 'world'")
    action_name: str | None = Field(None, description="with event 'action': only this skill")
    reward: float = Field(ge=-MAX_REWARD, le=MAX_REWARD, allow_inf_nan=False,
                          description="reward of the rule; [-1e6, 1e6]: finite, and R_max / (1 - "
                                      "gamma) stays far from overflow")


class EvaluationConfig(StrictModel):
    every: int = Field(10, ge=1, le=100_000,
                       description="evaluate the greedy policy every this many experiences; "
                                   "[1, 100000]")
    episodes: int = Field(20, ge=1, le=1000,
                          description="evaluation episodes per evaluation; [1, 1000] (shipped: 30)")
    seed: int = Field(1_000_000, ge=0, le=MAX_SEED,
                      description="base seed of the fixed evaluation layouts; [0, 2^63 - 1]")


class TaskConfig(StrictModel):
    """A task file: the episode rules and rewards of a task, and how it is learned."""

    name: str = Field("forage", description="label written into run folders; an experiment's "
                                            "job folder name, so one path component")
    rewards: list[RewardRule] = Field(default_factory=lambda: [RewardRule(event="picked", reward=1.0)])
    terminate_when: ObjectFilter | None = Field(default_factory=ObjectFilter)
    gamma: float = Field(0.9, ge=0, le=0.999, allow_inf_nan=False,
                         description="discount rate; [0, 0.999]: value iteration (at most "
                                     "10 000 sweeps) converges and R_max / (1 - gamma) stays finite")
    max_actions: int = Field(20, ge=1, le=1000,
                             description="actions per episode before truncation; [1, 1000] "
                                         "(shipped: 20, exploration 30)")
    start_holding: bool | float = Field(False, description="true / false, or a probability")
    evaluation: EvaluationConfig = Field(default_factory=EvaluationConfig)
    learning: LearningConfig = Field(default_factory=LearningConfig)

    @field_validator("name")
    @classmethod
    def _folder_name(cls, v: str) -> str:
        if not _NAME.fullmatch(v):  # '../../X', '/abs', 'a/b', '' and '.' are not folder names
            raise PydanticCustomError(
                "task_name", "expected a name of at most 100 letters, digits and . _ + - "
                             "starting with a letter, digit or _ (it names a folder)")
        return v

    @field_validator("start_holding", mode="before")
    @classmethod
    def _probability(cls, v: Any) -> bool | float:
        if isinstance(v, bool):
            return v
        if isinstance(v, str):  # a quoted "false" or "0.5" is a string, not what it reads as
            raise PydanticCustomError("probability", "expected true, false or a probability "
                                                     "in [0, 1], unquoted (a quoted string)")
        p: float | None = None
        if isinstance(v, int | float):
            p = float(v)
        if p is None or not 0.0 <= p <= 1.0:  # NaN fails the comparison too
            raise PydanticCustomError("probability",
                                      "expected true, false or a probability in [0, 1]")
        return p

    @model_validator(mode="after")
    def _evaluation_budget(self) -> TaskConfig:
        runs = self.evaluation.episodes * self.max_actions
        if runs > MAX_EVALUATION_ACTIONS:
            raise key_error("evaluation.episodes",
                            f"evaluation.episodes * max_actions must be <= "
                            f"{MAX_EVALUATION_ACTIONS} (actions of one evaluation), got "
                            f"{self.evaluation.episodes} * {self.max_actions}")
        return self


#: Kept for readers of older code: a task file is a TaskConfig.
TrainConfig = TaskConfig
FORAGE = TaskConfig()
#: The world-neutral exploration task (rewards on ``action`` only), for a world naming none.
NEUTRAL_EXPLORE = "tasks/explore"


def world_task(world_cfg: Any, which: str = "task") -> Path | None:
    """The file of a world's own task: ``which="task"`` the task train-policy runs when none is
    given (None: the world ships none), ``"explore"`` its exploration task (the world-neutral
    ``tasks/explore`` when it names none). See ``WorldKind.task`` / ``exploration_task``."""
    import os

    from afford.resources import config_path
    from afford.worlds import kind_of

    kind = kind_of(world_cfg)
    ref = kind.exploration_task if which == "explore" else kind.task
    if callable(ref):
        ref = ref(world_cfg)
    if ref is None:
        return config_path(NEUTRAL_EXPLORE) if which == "explore" else None
    if isinstance(ref, str):
        return config_path(ref)
    return Path(os.fspath(ref))


#: Keys whose unset value is the forage task's (a world's task should say them): key -> what
#: it then is. Still accepted, with a one-line :class:`FutureWarning` each.
FORAGE_DEFAULTS: dict[str, str] = {
    "name": "name: forage",
    "rewards": "rewards: [{event: picked, reward: 1.0}]",
    "terminate_when": "terminate_when: {} (any held object ends the episode)",
}


def load_task(path: Path | str, world_kind: Any = None) -> TaskConfig:
    """Load a task YAML; with ``world_kind``, also check its events, skills and filters against
    that world. A key of :data:`FORAGE_DEFAULTS` left unset still takes forage's value, with a
    one-line warning (a task file of the earlier schema keeps working)."""
    import warnings

    data = load_yaml(path)
    task = validate(TaskConfig, data, str(path))
    if isinstance(data, dict):
        for key, value in FORAGE_DEFAULTS.items():
            if key not in data:
                warnings.warn(f"{path}: key '{key}' is unset and takes the forage task's "
                              f"'{value}'; write it out (an unset '{key}' is deprecated)",
                              FutureWarning, stacklevel=2)
    if world_kind is not None:
        check_task(task, world_kind, str(path))
    return task


def with_learner(task: TaskConfig, learner: Path | str) -> TaskConfig:
    """``task`` learned with the settings of a learner file (``configs/learner.yaml``'s keys,
    :class:`~afford.policy.config.LearningConfig`) instead of its own; the task keeps its budget
    (``learning.experiences``)."""
    lc = load_config(LearningConfig, learner)
    lc = lc.model_copy(update={"experiences": task.learning.experiences})
    return task.model_copy(update={"learning": lc})


def check_task(task: TaskConfig, world_kind: Any, source: str = "task") -> None:
    """One-line ConfigError unless the task's events, skills and filters fit the world."""
    props = world_kind.object_properties
    own = getattr(world_kind, "world_reward", False)
    events = (*world_kind.events, *(e for e in GENERIC_EVENTS if own or e != "world"))
    for i, rule in enumerate(task.rewards):
        where = f"{source}: key 'rewards.{i}"
        if rule.event == "world" and not own:
            raise ConfigError(f"{where}.event': the {world_kind.name} world has no reward of its "
                              f"own, so event 'world' never fires; expected one of "
                              f"{list(events)}")
        if rule.event not in events:
            raise ConfigError(f"{where}.event': expected one of {list(events)}, got {rule.event!r}")
        if rule.action_name is not None and rule.action_name not in world_kind.skills:
            raise ConfigError(f"{where}.action_name': expected one of {list(world_kind.skills)}, "
                              f"got {rule.action_name!r}")
        rule.check(props, f"{where}")
    if task.terminate_when is not None:
        task.terminate_when.check(props, f"{source}: key 'terminate_when")


def reward_for(task: TaskConfig, result: SkillResult) -> float:
    """Reward of one executed skill under ``task`` (first matching rule, else 0)."""
    for rule in task.rewards:
        if rule.event == "action":
            if rule.action_name is not None and rule.action_name != result.skill:
                continue
            return rule.reward
        if rule.event == "world":
            if result.world_reward == 0.0:
                continue
            return rule.reward * result.world_reward
        for ev in result.events:
            if ev.kind == rule.event and rule.matches(ev.object):
                return rule.reward
    return 0.0


def is_terminal(task: TaskConfig, held: JSONDict | None) -> bool:
    """Whether the episode ends in this state (an object matching ``terminate_when`` is held)."""
    f = task.terminate_when
    return f is not None and held is not None and f.matches(held)
