"""Evaluation of the current greedy policy on fixed episodes that are never learned from.

Measured as in the paper's Figure 4: the mean discounted return sum_t gamma^t r_t of the greedy
policy (eq. 8) over ``evaluation.episodes`` episodes whose layouts come from fixed seeds, with a
95% confidence interval (normal approximation, 1.96 standard errors).

The simulator is deterministic, so an evaluation episode's return depends only on the greedy
actions in the internal states it passes through. Each episode remembers those (state, action)
choices; it is re-simulated only when one of them changed or the representation was split.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from afford.config import WorldConfig
from afford.simulate import episode_rng
from afford.tasks import TaskConfig, is_terminal, reward_for
from afford.world import World, run_action

if TYPE_CHECKING:
    from afford.policy.learner import Learner


@dataclass
class _Episode:
    version: int
    choices: list[tuple[str, str]]
    discounted_return: float


class Evaluator:
    def __init__(self, world: WorldConfig, task: TaskConfig) -> None:
        self.world = World(world)
        self.task = task
        self.cache: dict[int, _Episode] = {}
        self.episodes_simulated = 0

    def _run(self, learner: Learner, i: int) -> _Episode:
        task = self.task
        snap = self.world.reset(episode_rng(task.evaluation.seed, i),
                                start_holding=task.start_holding)
        choices: list[tuple[str, str]] = []
        ret = 0.0
        for t in range(task.max_actions):
            state, _ = learner.label(snap)
            action = learner.greedy_action(state)
            choices.append((state, action))
            res = run_action(self.world, action)
            snap = self.world.snapshot()
            ret += task.gamma**t * reward_for(task, res, self.world.objects, self.world.held)
            if is_terminal(task, self.world.held):
                break
        self.episodes_simulated += 1
        return _Episode(learner.split_version, choices, ret)

    def evaluate(self, learner: Learner) -> tuple[float, float, float]:
        """Mean discounted return of the greedy policy and its 95% confidence interval."""
        returns = []
        for i in range(self.task.evaluation.episodes):
            ep = self.cache.get(i)
            if (ep is None or ep.version != learner.split_version
                    or any(learner.greedy_action(s) != a for s, a in ep.choices)):
                ep = self._run(learner, i)
                self.cache[i] = ep
            returns.append(ep.discounted_return)
        r = np.asarray(returns)
        mean = float(r.mean())
        half = 1.96 * float(r.std(ddof=1)) / math.sqrt(r.size) if r.size > 1 else 0.0
        return mean, mean - half, mean + half
