"""Tasks as config: reward rules and termination (DESIGN.md, "Tasks").

A task file (``configs/tasks/*.yaml``) declares

* ``rewards``: an ordered list of rules, first match wins. Each rule names an ``event`` —
  ``picked`` (a pick grasped an object), ``dropped`` (a drop put an object down) or
  ``action`` (any action ended; use ``action_name`` to restrict) — optional filters on the
  object involved (``color``, ``shape``, ``size_min``, ``size_max``) and the ``reward``.
* ``terminate_when``: the episode ends when the robot holds an object matching the filter.
* ``gamma``, ``max_actions``, ``start_holding`` and the ``evaluation`` protocol.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from afford.config import StrictModel
from afford.types import ACTIONS, COLORS, SHAPES, HeldObject
from afford.world.actions import ActionResult
from afford.world.objects import WorldObject


class ObjectFilter(StrictModel):
    """Filter on an object's properties; an empty filter matches every object."""

    color: str | None = None
    shape: str | None = None
    size_min: float | None = Field(None, ge=0)
    size_max: float | None = Field(None, ge=0)

    def model_post_init(self, __context: object) -> None:
        if self.color is not None and self.color not in COLORS:
            raise ValueError(f"color: expected one of {list(COLORS)}, got {self.color!r}")
        if self.shape is not None and self.shape not in SHAPES:
            raise ValueError(f"shape: expected one of {list(SHAPES)}, got {self.shape!r}")

    def matches(self, color: str, shape: str, size: float) -> bool:
        return ((self.color is None or color == self.color)
                and (self.shape is None or shape == self.shape)
                and (self.size_min is None or size >= self.size_min)
                and (self.size_max is None or size <= self.size_max))


class RewardRule(ObjectFilter):
    event: Literal["picked", "dropped", "action"]
    action_name: Literal["find", "goto", "pick", "drop"] | None = None
    reward: float


class EvaluationConfig(StrictModel):
    every: int = Field(10, ge=1, description="evaluate the greedy policy every this many experiences")
    episodes: int = Field(20, ge=1, description="evaluation episodes per evaluation")
    seed: int = Field(1_000_000, ge=0, description="base seed of the fixed evaluation layouts")


class TaskConfig(StrictModel):
    name: str = "forage"
    rewards: list[RewardRule] = Field(default_factory=lambda: [RewardRule(event="picked", reward=1.0)])
    terminate_when: ObjectFilter | None = Field(default_factory=ObjectFilter)
    gamma: float = Field(0.9, ge=0, lt=1)
    max_actions: int = Field(20, ge=1)
    start_holding: bool = False
    evaluation: EvaluationConfig = Field(default_factory=EvaluationConfig)


FORAGE = TaskConfig()


def _props(obj: WorldObject | HeldObject) -> tuple[str, str, float]:
    return obj.color, obj.shape, obj.size


def reward_for(task: TaskConfig, result: ActionResult, objects: dict[int, WorldObject],
               held: WorldObject | None) -> float:
    """Reward of one executed action under ``task`` (first matching rule, else 0)."""
    for rule in task.rewards:
        if rule.event == "picked":
            if result.picked is None or held is None:
                continue
            if rule.matches(*_props(held)):
                return rule.reward
        elif rule.event == "dropped":
            if result.dropped is None or result.dropped not in objects:
                continue
            if rule.matches(*_props(objects[result.dropped])):
                return rule.reward
        else:  # any action
            if rule.action_name is not None and rule.action_name != result.action:
                continue
            return rule.reward
    return 0.0


def is_terminal(task: TaskConfig, held: WorldObject | HeldObject | None) -> bool:
    """Whether the episode ends in this state (an object matching ``terminate_when`` is held)."""
    f = task.terminate_when
    return f is not None and held is not None and f.matches(*_props(held))


assert set(ACTIONS) == {"find", "goto", "pick", "drop"}
