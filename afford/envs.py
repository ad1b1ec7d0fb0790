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

``world`` and ``task`` are config models, or a file or shipped name as the CLI takes them
(``gymnasium.make("afford/Foraging-v0", world="world/sparse", task="tasks/forage-red")``).
An env pickles and deep-copies (vector envs with the ``spawn`` start method need it): it is
rebuilt from its configs and, mid-episode, replays the episode's actions from the random state
of its reset (the world is deterministic), so the copy continues exactly as the original.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from afford.episode import Episode
from afford.tasks import FORAGE, TaskConfig, check_task, load_task
from afford.worlds import kind_of, load_world_config

ENV_ID = "afford/Foraging-v0"


class SkillEnv(gym.Env[np.ndarray, int]):
    """A world and a task as a Gymnasium env whose actions are the world's skills."""

    metadata = {"render_modes": []}

    def __init__(self, world: Any, task: TaskConfig | str | os.PathLike[str] | None = None
                 ) -> None:
        if isinstance(world, str | os.PathLike):
            world = load_world_config(_config_file(world))
        kind = kind_of(world)
        if isinstance(task, str | os.PathLike):
            task = load_task(_config_file(task), kind)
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
        self._reset_state: dict[str, Any] | None = None  # np_random's state at the last reset
        self._actions: list[int] = []  # the actions of the running episode

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_state = self.np_random.bit_generator.state
        self._actions = []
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
        self._actions.append(int(action))
        e = step.experience
        info = {"snapshot": e.dest, "outcome": e.outcome, "action": e.action}
        if e.terminated or e.truncated:
            self._episode = None
        return self._encode(e.dest, self.cfg), float(e.reward), e.terminated, e.truncated, info


    # ------------------------------------------------------------------ pickle and copy
    def __getstate__(self) -> dict[str, Any]:
        """The configs, the random state and the running episode's actions (the world itself,
        pymunk and cffi objects, is rebuilt: see the module docstring)."""
        rng = self._np_random
        return {"world": self.cfg, "task": self.task, "spec": self.spec,
                "np_random": None if rng is None else rng.bit_generator.state,
                "np_random_seed": self._np_random_seed, "reset_state": self._reset_state,
                "actions": list(self._actions) if self._episode is not None else None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        SkillEnv.__init__(self, state["world"], state["task"])
        self.spec = state["spec"]
        self._np_random_seed = state["np_random_seed"]
        self._reset_state = state["reset_state"]
        if state["np_random"] is not None:
            self._np_random = _generator(state["np_random"])
        if state["actions"] is not None and self._reset_state is not None:
            rng = self._np_random = _generator(self._reset_state)
            self._episode = Episode(self.world, self.task, rng)
            for a in state["actions"]:
                self._episode.step(self.kind.skills[a])
            self._actions = list(state["actions"])
            rng.bit_generator.state = state["np_random"]  # where the replay left it, exactly


def _generator(state: dict[str, Any]) -> np.random.Generator:
    """A numpy Generator with the bit generator and state ``state``."""
    bits = getattr(np.random, str(state["bit_generator"]))()
    bits.state = state
    return np.random.Generator(bits)


def _config_file(name: str | os.PathLike[str]) -> Path:
    """A config given as a file or a shipped name (as the CLI's options take them)."""
    from afford.resources import config_path, is_shipped

    path = Path(name)
    if not path.exists() and is_shipped(str(name)):
        return config_path(str(name))
    return path


class ForagingEnv(SkillEnv):
    """``afford/Foraging-v0``: the foraging world (default config) and the forage task."""

    def __init__(self, world: Any = None,
                 task: TaskConfig | str | os.PathLike[str] | None = None) -> None:
        if world is None:
            from afford.worlds.foraging import ForagingConfig

            world = ForagingConfig()
        super().__init__(world, task)


def register_envs() -> None:
    """Register ``afford/Foraging-v0`` (also done lazily on ``import afford``)."""
    from afford.registration import register_envs as register

    register()
