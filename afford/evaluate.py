"""Evaluation of the current greedy policy on fixed episodes that are never learned from.

Measured as in the paper's Figure 4: the mean discounted return sum_t gamma^t r_t of the greedy
policy (eq. 8) over ``evaluation.episodes`` episodes whose layouts come from fixed seeds, with a
95% Student t confidence interval of the mean (:func:`afford.stats.mean_ci`, as every interval
afford reports). The episodes are the engine's (:func:`afford.episode.run_episode`), in a world of their own.

The simulator is deterministic, so an evaluation episode's return depends only on the greedy
actions in the internal states it passes through (each given what the episode saw there,
``greedy.memory``, :mod:`afford.policy.greedy`). Each episode remembers those choices; it is
re-simulated only when one of them changed, or when a split since changed the
labels it passed through: a split (or refit) of state L relabels only snapshots labelled L or one
of L's descendants (``L:0``, ``L:1:0``, ...), so an episode that never passed through one keeps
every label (the agent's ``split_parents`` names the states of each split version).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from afford.episode import SinkBase, Step, run_episode
from afford.policy.agent import Agent
from afford.policy.greedy import GreedyPolicy, decide
from afford.seeds import episode_rng
from afford.stats import mean_ci
from afford.tasks import TaskConfig
from afford.types import Context, GreedyChoice


class _Rewards(SinkBase):
    """Tells the greedy policy each step's reward (its memory needs them)."""

    def __init__(self, policy: GreedyPolicy) -> None:
        self.policy = policy

    def step(self, step: Step) -> None:
        self.policy.observe(step.experience.reward)


@dataclass
class _Episode:
    version: int
    choices: list[GreedyChoice]
    discounted_return: float


class Evaluator:
    def __init__(self, world: Any, task: TaskConfig) -> None:
        """``world``: a running world of the learner's kind, used only for evaluation."""
        self.world = world
        self.task = task
        self.cache: dict[int, _Episode] = {}
        self.episodes_simulated = 0

    def _run(self, agent: Agent, i: int) -> _Episode:
        cfg = self.task.learning.greedy
        policy = GreedyPolicy(agent, cfg.memory, near=cfg.near, unchanged=cfg.unchanged)
        end = run_episode(self.world, self.task, policy,
                          episode_rng(self.task.evaluation.seed, i), index=i,
                          sinks=(_Rewards(policy),))
        self.episodes_simulated += 1
        return _Episode(agent.split_version, policy.choices, end.discounted)

    def evaluate(self, agent: Agent) -> tuple[float, float, float]:
        """Mean discounted return of the greedy policy and its 95% confidence interval."""
        returns = []
        # (state, what the episode did there) -> greedy action, once per evaluation
        greedy: dict[tuple[str, Context], str] = {}
        for i in range(self.task.evaluation.episodes):
            ep = self.cache.get(i)
            if ep is None or not self._still_valid(ep, agent, greedy):
                ep = self._run(agent, i)
                self.cache[i] = ep
            returns.append(ep.discounted_return)
        return mean_ci(returns)

    def _still_valid(self, ep: _Episode, agent: Agent,
                     greedy: dict[tuple[str, Context], str]) -> bool:
        """Whether re-simulating the episode would repeat it: its labels and actions hold."""
        if ep.version != agent.split_version:
            split = {p for ps in agent.split_parents[ep.version:agent.split_version] for p in ps}
            prefixes = tuple(p + ":" for p in split)
            if any(s in split or s.startswith(prefixes) for s, _, _ in ep.choices):
                return False
            ep.version = agent.split_version  # its labels hold under the current splits
        cfg = self.task.learning.greedy
        for s, x, a in ep.choices:
            g = greedy.get((s, x))
            if g is None:
                g = greedy[s, x] = decide(agent, cfg.memory, s, x, cfg.near)
            if g != a:
                return False
        return True
