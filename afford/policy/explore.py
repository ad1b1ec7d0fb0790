"""Exploration rules of online task learning (paper 3.1: the agent must try actions to estimate
M(S, A, F, R); the paper does not say how). One rule per task, the same for every representation:
the agent (:mod:`afford.policy.agent`) asks its explorer for the action of each decision.

Three explorers, chosen by ``learning.explorer`` of a task config (``forage`` ships
``posterior``, ``forage-red`` / ``forage-circle`` keep ``rmax``; measured in
``docs/exploration.md`` with ``bench/explorers.py``):

``rmax``
    Optimism in the face of uncertainty, R-max with one visit (Brafman & Tennenholtz 2002): the
    agent's optimistic Q (:func:`afford.policy.value_iteration.value_iteration` with untried pairs worth
    ``R_max / (1 - gamma)``) plus, at decision time, a count bonus ``bonus * R_max / sqrt(n(s, a))``
    on tried pairs, or the UCB1-style ``bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1))``
    on every pair (``bonus_kind: ucb``). The bonus is not propagated: a 0.06 gap between two
    actions tried 12 and 107 times is not overturned by ``0.3 / sqrt(12)``.
``posterior``
    Posterior sampling for reinforcement learning (PSRL; Strens 2000, Osband, Russo & Van Roy
    2013): draw one MDP from the posterior of the learned model and act greedily in it; a new
    draw after every experience (``resample: step``, the default: measured on the expert space,
    a draw kept for a whole episode repeats one bad action for up to 20 steps) or once per
    episode (``resample: episode``, PSRL proper), and after every split. Transitions of a pair
    (s, a): Dirichlet over the outcomes "continue in q" for every state q and "the episode ended", with a symmetric prior of
    total mass ``prior_count`` (each outcome ``prior_count / (|S| + 1)``); the prior mass of the
    outcomes never observed from (s, a) is lumped, by the aggregation property of the Dirichlet,
    into one outcome that is a uniformly drawn state or the end (an approximation within that
    lump only). Rewards: Beta (rewards rescaled to [0, 1] by the task's reward range, fractional
    successes) with a prior of strength 2 centred on the pooled reward rate of every experience
    so far (``reward_prior: pooled``, the default: empirical Bayes, so that a sparse task's
    rarely tried pairs are worth its sparse rate; docs/exploration.md, *The reward prior*), or
    Beta(1, 1) (``beta``), or Gaussian (prior mean the middle of the range, one pseudo
    observation, standard deviation half the range, known variance). An untried pair is a draw
    from the prior, so it is worth about the mean reward, not ``R_max / (1 - gamma)``: the agent
    does not spend whole episodes on untried pairs, and two actions whose estimates are close are
    each chosen about as often as the posterior says each is the better one. With
    ``untried: optimistic`` untried pairs keep rmax's ``R_max / (1 - gamma)`` instead (every pair
    is tried once first; near-ties between tried pairs are still resolved by sampling).
``mbie``
    Model-based interval estimation with exploration bonus (MBIE-EB; Strehl & Littman 2008):
    value iteration on ``R(s, a) + beta * (R_hi - R_lo) / sqrt(n(s, a)) + gamma * sum F V`` with
    untried pairs worth ``(R_max + beta * (R_hi - R_lo)) / (1 - gamma)``, so the interval bonus is
    propagated to the states that lead to uncertain pairs.

Every explorer takes a uniformly random action with probability ``epsilon`` first. Otherwise it
chooses among the skills :meth:`afford.policy.agent.Agent.act` does not ask it to skip (with
``learning.once_per_target``, those already taken in this episode from the state on the same
target object; all of them once every skill is). Ties go to the
earliest action (:func:`afford.policy.value_iteration.greedy`). The draws use the agent's own
``numpy.random.Generator``, so a run is a function of its seed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import Protocol

import numpy as np

from afford.policy.config import LearningConfig
from afford.policy.mdp import ExperienceSource, TableCache, solve, solve_mean
from afford.policy.value_iteration import greedy


class AgentView(ExperienceSource, Protocol):
    """What an explorer reads from the agent (:class:`afford.policy.agent.Agent`)."""

    skills: tuple[str, ...]
    rng: np.random.Generator
    Q_opt: dict[str, np.ndarray]
    split_version: int
    r_max: float
    r_lo: float
    r_hi: float
    gamma: float

    @property
    def episode_ended(self) -> bool: ...


class Explorer:
    """Chooses the exploration action of a state (base: epsilon-random, then :meth:`choose`)."""

    #: whether :meth:`choose` reads ``agent.Q_opt`` (the agent plans it only then)
    reads_optimistic_q = False

    def __init__(self, lc: LearningConfig) -> None:
        self.lc = lc

    def act(self, agent: AgentView, state: str, skip: AbstractSet[str] = frozenset()) -> str:
        """The action in ``state``; ``skip``: skills not to take unless every skill is in it
        (``learning.once_per_target``)."""
        if agent.rng.random() < self.lc.epsilon:  # drawn even at epsilon 0: one stream per seed
            return agent.skills[int(agent.rng.integers(len(agent.skills)))]
        if len(skip) >= len(agent.skills):
            skip = frozenset()
        return self.choose(agent, state, skip)

    def choose(self, agent: AgentView, state: str, skip: AbstractSet[str]) -> str:
        raise NotImplementedError


def _first(skills: Sequence[str], skip: AbstractSet[str]) -> str:
    """The earliest skill not in ``skip`` (``skip`` never holds every skill)."""
    return next(a for a in skills if a not in skip)


def _best(row: np.ndarray, state: str, skills: Sequence[str], skip: AbstractSet[str]) -> str:
    """argmax of ``row`` over the skills not in ``skip`` (eq. 8's tie rule)."""
    if skip:
        row = np.where([a in skip for a in skills], -np.inf, row)
    return greedy({state: row}, state, skills)


class RMaxExplorer(Explorer):
    """Optimistic Q of untried pairs plus a decision-time count (or UCB1-style) bonus."""

    reads_optimistic_q = True

    def choose(self, agent: AgentView, state: str, skip: AbstractSet[str]) -> str:
        lc = self.lc
        q = agent.Q_opt.get(state)
        if q is None:
            return _first(agent.skills, skip)
        n = np.array([agent.model.count(state, a) for a in agent.skills], dtype=float)
        r_range = agent.r_hi - agent.r_lo
        if lc.bonus_kind == "ucb":
            # UCB1-style: grows with the visits of s, so a pair whose first outcomes were bad is
            # retried ever more rarely but never abandoned (a -1 cannot silence a rare +1)
            bonus = lc.bonus * r_range * np.sqrt(np.log(n.sum() + 1.0) / (n + 1.0))
        else:
            bonus = np.where(n > 0, lc.bonus * agent.r_max / np.sqrt(np.maximum(n, 1.0)), 0.0)
        return _best(q + bonus, state, agent.skills, skip)


class PosteriorExplorer(Explorer):
    """PSRL: greedy in one MDP drawn from the posterior (see the module docstring)."""

    #: tolerance of value iteration on a drawn MDP (models above DENSE_STATES states): V within
    #: this of the drawn MDP's fixed point, as the agent's own planning (Agent.PLAN_TOL)
    DRAW_TOL = 1e-3

    def __init__(self, lc: LearningConfig) -> None:
        super().__init__(lc)
        self._q: dict[str, np.ndarray] = {}
        self._v: np.ndarray = np.zeros(0)
        self._key: tuple[int, int] | None = None  # (split version, model size) of the draw
        self._tables = TableCache()
        self._pooled_rate = 0.5  # reward_prior pooled: the prior's mean, set by each draw

    def _stale(self, agent: AgentView, state: str) -> bool:
        if self._key is None or self._key[0] != agent.split_version:
            return True
        if self.lc.posterior.resample == "step":
            return self._key[1] != len(agent.model)
        # once per episode, and when a state turns up that the draw does not know
        return (agent.episode_ended and self._key[1] != len(agent.model)) or state not in self._q

    def choose(self, agent: AgentView, state: str, skip: AbstractSet[str]) -> str:
        if self._stale(agent, state):
            self._draw(agent)
        q = self._q.get(state)
        if q is None:  # a state the model has never seen: every action is a prior draw
            if self.lc.posterior.untried == "optimistic":
                return _first(agent.skills, skip)  # every action untried, equally optimistic
            q = self._prior_row(agent)
            self._q[state] = q
        return _best(q, state, agent.skills, skip)

    def _rewards(self, agent: AgentView, n: np.ndarray, r_sum: np.ndarray) -> np.ndarray:
        lo, hi = agent.r_lo, agent.r_hi
        span = max(hi - lo, 1e-12)
        prior = self.lc.posterior.reward_prior
        if prior == "beta":
            s = np.clip((r_sum - n * lo) / span, 0.0, n)
            return lo + span * agent.rng.beta(1.0 + s, 1.0 + n - s)
        if prior == "pooled":
            # Beta of strength 2 centred on the pooled (Laplace-smoothed) rate of every
            # experience so far: a sparse task's untried pair is worth its sparse rate, not 1/2
            m = self._pooled_rate
            s = np.clip((r_sum - n * lo) / span, 0.0, n)
            return lo + span * agent.rng.beta(2.0 * m + s, 2.0 * (1.0 - m) + n - s)
        mean = (r_sum + 0.5 * (lo + hi)) / (n + 1.0)
        return agent.rng.normal(mean, 0.5 * span / np.sqrt(n + 1.0))

    def _prior_row(self, agent: AgentView) -> np.ndarray:
        n_a = len(agent.skills)
        r = self._rewards(agent, np.zeros(n_a), np.zeros(n_a))
        k = len(self._v) + 1
        pick = agent.rng.integers(k, size=n_a)
        future = np.array([self._v[i] if i < len(self._v) else 0.0 for i in pick])
        return r + agent.gamma * future

    def _draw(self, agent: AgentView) -> None:
        t = self._tables.get(agent)
        if self.lc.posterior.reward_prior == "pooled":
            span = max(agent.r_hi - agent.r_lo, 1e-12)
            n_all = float(t.n.sum())
            s_all = float(np.clip((t.r_sum.sum() - n_all * agent.r_lo) / span, 0.0, n_all))
            self._pooled_rate = (s_all + 1.0) / (n_all + 2.0)  # Laplace-smoothed
        n_s, n_a = len(t.states), t.n_a
        self._key = (agent.split_version, len(agent.model))
        if n_s == 0:
            self._q, self._v = {}, np.zeros(0)
            return
        rng = agent.rng
        pairs = n_s * n_a
        alpha = self.lc.posterior.prior_count / (n_s + 1)  # per outcome: |S| states + the end
        # Dirichlet draw as normalised Gamma draws: observed continuing destinations, the
        # observed end, and the lumped never-observed outcomes of each pair
        ended = t.term > 0
        n_outcomes = np.bincount(t.rows, minlength=pairs) + ended
        lump = alpha * (n_s + 1 - n_outcomes)
        # one call for the three (the same numbers as three calls in this order)
        e = len(t.cnt)
        g = rng.gamma(np.concatenate([t.cnt + alpha, t.term + alpha, np.maximum(lump, 1e-300)]))
        g_obs = g[:e]
        g_end = np.where(ended, g[e:e + pairs], 0.0)
        g_lump = np.where(lump > 0, g[e + pairs:], 0.0)
        total = np.bincount(t.rows, weights=g_obs, minlength=pairs) + g_end + g_lump
        total = np.maximum(total, 1e-300)
        lump_to = rng.integers(n_s + 1, size=pairs)  # a state index, or n_s: the end
        to_state = lump_to < n_s
        rows = np.concatenate([t.rows, np.flatnonzero(to_state)])
        cols = np.concatenate([t.cols, lump_to[to_state]])
        probs = np.concatenate([g_obs / total[t.rows], (g_lump / total)[to_state]])
        reward = self._rewards(agent, t.n, t.r_sum)
        v0 = self._v if len(self._v) == n_s else None  # the last draw's V seeds the solve
        # a drawn MDP is solved to DRAW_TOL (exactly, by policy iteration, when small): its Q
        # only picks an action, and the draw's own noise is far larger than 1e-3
        # untried: optimistic keeps untried pairs at rmax's R_max / (1 - gamma)
        fixed = t.n == 0 if self.lc.posterior.untried == "optimistic" else None
        q = solve(reward, rows, cols, probs, n_s, n_a, agent.gamma, fixed=fixed,
                  fixed_q=agent.r_max / (1.0 - agent.gamma), v0=v0, tol=self.DRAW_TOL)
        q.flags.writeable = False
        self._q = {s: q[i] for i, s in enumerate(t.states)}
        self._v = q.max(axis=1)


class MBIEExplorer(Explorer):
    """MBIE-EB: value iteration with the interval bonus inside the backup."""

    def __init__(self, lc: LearningConfig) -> None:
        super().__init__(lc)
        self._q: dict[str, np.ndarray] = {}
        self._v: np.ndarray | None = None
        self._key: tuple[int, int] | None = None
        self._tables = TableCache()

    def choose(self, agent: AgentView, state: str, skip: AbstractSet[str]) -> str:
        key = (agent.split_version, len(agent.model))
        if key != self._key:
            self._plan(agent, key)
        if state not in self._q:
            return _first(agent.skills, skip)
        return _best(self._q[state], state, agent.skills, skip)

    def _plan(self, agent: AgentView, key: tuple[int, int]) -> None:
        t = self._tables.get(agent)
        n_s = len(t.states)
        beta = self.lc.mbie.beta * (agent.r_hi - agent.r_lo)
        v_max = (agent.r_max + beta) / (1.0 - agent.gamma)
        v0 = None
        if self._v is not None and key[0] == (self._key or (-1, 0))[0] and len(self._v) == n_s:
            v0 = self._v  # warm start (same states, one more experience)
        q = solve_mean(t, agent.gamma, beta / np.sqrt(np.maximum(t.n, 1.0)), untried_q=v_max,
                       v0=v0)
        q.flags.writeable = False
        self._key = key
        self._q = {s: q[i] for i, s in enumerate(t.states)}
        self._v = q.max(axis=1)


EXPLORERS: Mapping[str, type[Explorer]] = {"rmax": RMaxExplorer, "posterior": PosteriorExplorer,
                                           "mbie": MBIEExplorer}


def make_explorer(lc: LearningConfig) -> Explorer:
    """The explorer a task's ``learning`` section names."""
    return EXPLORERS[lc.explorer](lc)


__all__: Sequence[str] = ["EXPLORERS", "AgentView", "Explorer", "MBIEExplorer",
                          "PosteriorExplorer", "RMaxExplorer", "make_explorer"]
