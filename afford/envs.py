"""Gymnasium environment ``afford/Foraging-v0`` over the pymunk world.

Description
    The paper's foraging task: the robot must pick up an object. Each step runs one whole
    closed-loop action (a discrete event), not one physics step.
Actions
    ``Discrete(4)``: 0 find, 1 goto, 2 pick, 3 drop (``afford.types.ACTIONS``).
Observations
    ``Box(float32)`` encoding the snapshot: pose (x, y, cos theta, sin theta), sonar ranges,
    holding flag, held size, held colour one-hot, held shape one-hot, closest-object visible
    flag, size, distance, bearing, colour one-hot, shape one-hot, and the number of visible
    objects. Absent values are 0. The full snapshot is in ``info["snapshot"]``.
Rewards
    The task's reward rules (default forage: 1 when an object is picked up).
Episode end
    ``terminated`` when an object matching the task's ``terminate_when`` is held;
    ``truncated`` after ``max_actions`` actions.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from afford.config import WorldConfig
from afford.tasks import FORAGE, TaskConfig, is_terminal, reward_for
from afford.types import ACTIONS, COLORS, SHAPES, Snapshot
from afford.world import World, run_action

ENV_ID = "afford/Foraging-v0"


def encode(snap: Snapshot, cfg: WorldConfig) -> np.ndarray:
    nc, ns = len(COLORS), len(SHAPES)
    v: list[float] = [snap.pose.x / cfg.arena.width, snap.pose.y / cfg.arena.height,
                      math.cos(snap.pose.theta), math.sin(snap.pose.theta)]
    v += [s / cfg.sonar.range for s in snap.sonar]
    held = [0.0] * (2 + nc + ns)
    if snap.held is not None:
        held[0] = 1.0
        held[1] = snap.held.size / 1000.0
        held[2 + COLORS.index(snap.held.color)] = 1.0
        held[2 + nc + SHAPES.index(snap.held.shape)] = 1.0
    v += held
    x = [0.0] * (4 + nc + ns)
    c = snap.closest
    if c is not None:
        x[0] = 1.0
        x[1] = c.size / 1000.0
        x[2] = c.distance / 1000.0
        x[3] = c.bearing / math.pi
        x[4 + COLORS.index(c.color)] = 1.0
        x[4 + nc + SHAPES.index(c.shape)] = 1.0
    v += x
    v.append(float(len(snap.visible)))
    return np.asarray(v, dtype=np.float32)


class ForagingEnv(gym.Env[np.ndarray, int]):
    metadata = {"render_modes": []}

    def __init__(self, world: WorldConfig | None = None, task: TaskConfig | None = None) -> None:
        self.cfg = world or WorldConfig()
        self.task = task or FORAGE
        self.world = World(self.cfg)
        n = len(encode(self._dummy(), self.cfg))
        diag = math.hypot(self.cfg.arena.width, self.cfg.arena.height)
        high = np.full(n, max(10.0, diag / 1000.0, float(self.cfg.objects.count + 1)), dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self._steps = 0
        self._snap: Snapshot | None = None

    def _dummy(self) -> Snapshot:
        from afford.types import Pose

        return Snapshot(t=0.0, pose=Pose(0.0, 0.0, 0.0), sonar=(0.0,) * self.cfg.sonar.count,
                        holding=False, held=None, visible=())

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        start_holding = self.task.start_holding
        self._snap = self.world.reset(self.np_random, start_holding=start_holding)
        self._steps = 0
        return encode(self._snap, self.cfg), {"snapshot": self._snap}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._snap is None:
            raise RuntimeError("step() called before reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected an int in [0, {len(ACTIONS)}), got {action!r}")
        res = run_action(self.world, ACTIONS[int(action)])
        self._snap = self.world.snapshot()
        reward = reward_for(self.task, res, self.world.objects, self.world.held)
        self._steps += 1
        terminated = is_terminal(self.task, self.world.held)
        truncated = not terminated and self._steps >= self.task.max_actions
        info = {"snapshot": self._snap, "outcome": res.outcome, "action": res.action}
        return encode(self._snap, self.cfg), float(reward), terminated, truncated, info


def register_envs() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="afford.envs:ForagingEnv")
