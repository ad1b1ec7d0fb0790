"""Gymnasium environments over afford worlds: one step = one whole skill (a discrete event).

:class:`SkillEnv` wraps any world kind that declares a Gymnasium observation encoder
(``WorldKind.observation``) and runs its episodes through the episode engine
(:class:`afford.episode.Episode`), so rewards, termination and truncation are the task's, exactly
as in ``simulate`` and ``train-policy``.

``afford/Foraging-v0`` (:class:`ForagingEnv`) is the paper's foraging task:

Actions
    ``Discrete(4)``: 0 find, 1 goto, 2 pick, 3 drop (the world's skills, in order).
Observations
    ``Box(float32)`` encoding the snapshot (``afford/worlds/foraging/observation.py``); the full
    snapshot is in ``info["snapshot"]``.
Rewards
    The task's reward rules (default forage: 1 when an object is picked up).
Episode end
    ``terminated`` when an object matching the task's ``terminate_when`` is held (or the world
    ends the episode); ``truncated`` after ``max_actions`` skills.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from afford.episode import Episode
from afford.tasks import FORAGE, TaskConfig, check_task
from afford.worlds import kind_of

ENV_ID = "afford/Foraging-v0"


class SkillEnv(gym.Env[np.ndarray, int]):
    """A world and a task as a Gymnasium env whose actions are the world's skills."""

    metadata = {"render_modes": []}

    def __init__(self, world: Any, task: TaskConfig | None = None) -> None:
        kind = kind_of(world)
        if kind.observation is None:
            raise ValueError(f"world {kind.name!r} declares no Gymnasium observation encoder")
        self.cfg = world
        self.kind = kind
        self.task = task or FORAGE
        check_task(self.task, kind)
        self.world = kind.make(world)
        obs = kind.observation
        self._encode = obs.encode
        high = np.full(obs.size(world), obs.high(world), dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Discrete(len(kind.skills))
        self._episode: Episode | None = None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._episode = Episode(self.world, self.task, self.np_random)
        snap = self._episode.snapshot
        return self._encode(snap, self.cfg), {"snapshot": snap}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._episode is None:
            raise RuntimeError("step() called before reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected an int in [0, {self.action_space.n}), "
                             f"got {action!r}")
        step = self._episode.step(self.kind.skills[int(action)])
        e = step.experience
        info = {"snapshot": e.dest, "outcome": e.outcome, "action": e.action}
        if e.terminated or e.truncated:
            self._episode = None
        return self._encode(e.dest, self.cfg), float(e.reward), e.terminated, e.truncated, info


class ForagingEnv(SkillEnv):
    """``afford/Foraging-v0``: the foraging world (default config) and the forage task."""

    def __init__(self, world: Any = None, task: TaskConfig | None = None) -> None:
        if world is None:
            from afford.worlds.foraging import WorldConfig

            world = WorldConfig()
        super().__init__(world, task)


def register_envs() -> None:
    """Register ``afford/Foraging-v0`` (also done lazily on ``import afford``)."""
    from afford.registration import register_envs as register

    register()
