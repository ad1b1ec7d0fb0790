"""The learning agent of ``train-policy`` (paper section 3): act, update, plan, relabel.

Per experience: the agent labels source and destination snapshots with its representation, adds
the experience to the model (eq. 10-12), re-plans (eq. 9) only what the experience changed
(prioritized sweeping to a stated tolerance, :class:`afford.policy.value_iteration.PrioritizedSweeping`,
docs/splitting.md) and acts greedily next time (eq. 8). After a split
(:mod:`afford.policy.splitter`), every past experience is relabelled, the model rebuilt and Q
solved afresh.

Exploration (the same rule for every representation of a task): the task's
``learning.explorer`` names one of :mod:`afford.policy.explore` (``rmax``: R-max optimism for
untried pairs plus a decision-time count or UCB1-style bonus, with ``epsilon``-random actions;
``posterior``: posterior sampling over the learned model; ``mbie``: MBIE-EB). :meth:`Agent.act`
asks it. Evaluation uses the plain estimate (untried pairs 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from afford.policy.explore import make_explorer
from afford.policy.mdp import TableCache, solve_mean
from afford.policy.model import Model
from afford.policy.states import AcquiredRepresentation, Representation
from afford.policy.value_iteration import PrioritizedSweeping, greedy, optimistic_q
from afford.tasks import TaskConfig
from afford.types import Experience


class Agent:
    """Experiences, representation, model and Q of one online learning run (act / update /
    plan / relabel). Splitting is the :class:`~afford.policy.splitter.Splitter`'s."""

    def __init__(self, rep: Representation, task: TaskConfig, rng: np.random.Generator,
                 skills: Sequence[str]) -> None:
        self.rep = rep
        self.task = task
        self.rng = rng
        self.skills = tuple(skills)
        self.acquired = isinstance(rep, AcquiredRepresentation)
        self.exps: list[Experience] = []
        self.src_labels: list[str] = []
        self.dest_labels: list[str] = []
        # feature rows of sources / destinations (acquired only), grown by doubling
        self._Xs_buf = np.zeros((0, 0))
        self._Xd_buf = np.zeros((0, 0))
        self._nx = 0
        self.model = Model(self.skills)
        r_max = max([abs(r.reward) for r in task.rewards] + [1e-9])
        self.r_max = r_max
        rewards = [r.reward for r in task.rewards] + [0.0]  # no rule matched: reward 0
        self.r_lo, self.r_hi = min(rewards), max(rewards)
        self.r_range = self.r_hi - self.r_lo
        self.gamma = task.gamma
        self.explorer = make_explorer(task.learning)
        self.q_opt_value = optimistic_q(r_max, task.gamma)
        self.Q_opt: dict[str, np.ndarray] = {}
        self.Q: dict[str, np.ndarray] = {}
        self.split_version = 0  # bumped by every split / refit (the evaluator's cache key)
        #: per split version v >= 1, the states split or refit by it (``split_parents[v - 1]``):
        #: only labels of those states and their descendants (``L:0``, ``L:1:0``, ...) changed
        self.split_parents: list[tuple[str, ...]] = []
        #: (source label, action) -> indices of its experiences E_{a,s} (for the splitter)
        self.pair_index: dict[tuple[str, str], list[int]] = {}
        self._planners: tuple[PrioritizedSweeping, PrioritizedSweeping] | None = None
        # the greedy policy's lower-confidence Q and the (split version, size) it was solved for
        self._greedy_tables = TableCache()
        self._greedy_key: tuple[int, int] | None = None
        self._greedy_q: dict[str, np.ndarray] = {}
        # the per-state backup terms of greedy_q (greedy.decide) and the model they are of
        self._backups_key: tuple[int, int, int] | None = None
        self._plans = 0  # calls of plan(): Q may have changed
        self._backups: dict[str, tuple[tuple[int, float, float, int], ...]] = {}
        # (state, target) -> the skills taken on it in this episode (learning.once_per_target)
        self._tried_here: dict[tuple[str, Any], frozenset[str]] = {}
        self._episode_start = -1  # experiences before this episode's first decision
        self._changed: list[str] = []  # sources / destinations added since the last plan()
        self._new_dests: list[str] = []

    # -- labels --------------------------------------------------------------------------------
    def label(self, snap: Any) -> tuple[str, np.ndarray | None]:
        """The internal state of a snapshot (and, acquired only, its feature row)."""
        if self.acquired:
            x = self.rep.features([snap])[0]  # type: ignore[attr-defined]
            return self.rep.label_of_row(x), x  # type: ignore[attr-defined]
        return self.rep.label(snap), None

    # -- acting --------------------------------------------------------------------------------
    def act(self, state: str, target: Any = None) -> str:
        """The exploration action in ``state`` (the task's explorer, :mod:`afford.policy.explore`).

        ``target``: the object the source snapshot's features describe (its optional ``target``
        attribute; the split test's unit, docs/splitting.md). With ``learning.once_per_target``
        a skill already taken in this episode from ``state`` on the same target is not taken
        again while another skill is left: on one object in one episode a second try adds no
        unit of evidence to any split of the pair, and in a deterministic world it mostly
        repeats the first (forage-circle: pick a wrong object, drop it, pick it again)."""
        if (self.episode_ended or not self.exps) and self._episode_start != len(self.exps):
            self._tried_here = {}  # a new episode begins with this decision
            self._episode_start = len(self.exps)
        if target is None or not self.task.learning.once_per_target:
            return self.explorer.act(self, state)
        key = (state, target)
        skip = self._tried_here.get(key, frozenset())
        action = self.explorer.act(self, state, skip)
        self._tried_here[key] = skip | {action}
        return action

    @property
    def episode_ended(self) -> bool:
        """Whether the last experience ended its episode (the next decision starts a new one)."""
        return bool(self.exps) and (self.exps[-1].terminated or self.exps[-1].truncated)

    def greedy_action(self, state: str) -> str:
        """The greedy policy's action (eq. 8) on :meth:`greedy_q`."""
        return greedy(self.greedy_q(), state, self.skills)

    def greedy_q(self) -> dict[str, np.ndarray]:
        """The Q the greedy policy acts on: the plain Q (eq. 9) with ``greedy.pessimism`` 0,
        else a lower-confidence Q, value iteration on the mean reward minus ``pessimism *
        (R_hi - R_lo) / sqrt(n(s, a))`` (untried pairs 0, as in the plain Q), solved once per
        model (split version, experiences).

        Why it exists (docs/exploration.md, *The greedy policy*): over a vocabulary that
        aliases states, a pair tried once can carry the value of the states it aliases. On
        DoorKey the plain greedy policy looped pick -> drop -> pick from 325 to 625 experiences
        because drop, tried once in the holding state, led back to the high-valued "pickable
        object in front". Not the default: over five seeds it ended lower on two."""
        beta = self.task.learning.greedy.pessimism
        if beta == 0:
            return self.Q
        key = (self.split_version, len(self.model))
        if self._greedy_key != key:
            t = self._greedy_tables.get(self)
            q = solve_mean(t, self.gamma, -(beta * self.r_range / np.sqrt(np.maximum(t.n, 1.0))),
                           tol=self.PLAN_TOL)
            q.flags.writeable = False
            self._greedy_key, self._greedy_q = key, {s: q[i] for i, s in enumerate(t.states)}
        return self._greedy_q

    def greedy_backups(self, state: str) -> tuple[tuple[int, float, float, int], ...]:
        """Per skill (in ``skills`` order), the terms of eq. 9 for (``state``, b) on
        :meth:`greedy_q` that :func:`afford.policy.greedy.decide` solves again with an episode's
        memory: (n_b = |E_{b,state}|, R_b = their reward sum, M_b = sum_{d != state} c_b(d)
        max_a Q(d, a) over the non-terminated destinations d in Q, s_b = c_b(state)); all 0
        for an untried skill. Computed once per state, model and plan (split version,
        experiences, :meth:`plan` calls): an evaluation asks for the same states over and over."""
        key = (self.split_version, len(self.model), self._plans)
        if self._backups_key != key:
            self._backups_key, self._backups = key, {}
        terms = self._backups.get(state)
        if terms is None:
            q, model, rows = self.greedy_q(), self.model, []
            for b in self.skills:
                if not model.tried(state, b):
                    rows.append((0, 0.0, 0.0, 0))
                    continue
                n, r_sum, cont = model.backup_terms(state, b)
                leave = sum(c * float(np.max(q[d])) for d, c in cont.items()
                            if d != state and d in q)
                rows.append((n, r_sum, leave, cont.get(state, 0)))
            terms = self._backups[state] = tuple(rows)
        return terms

    # -- learning ------------------------------------------------------------------------------
    def add(self, exp: Experience, xs: np.ndarray | None, xd: np.ndarray | None) -> None:
        self.exps.append(exp)
        assert exp.src_state is not None and exp.dest_state is not None
        self.src_labels.append(exp.src_state)
        self.dest_labels.append(exp.dest_state)
        if xs is not None and xd is not None:
            if self._nx == self._Xs_buf.shape[0]:
                cap = max(64, 2 * self._nx)
                for name in ("_Xs_buf", "_Xd_buf"):
                    old = getattr(self, name)
                    new = np.zeros((cap, xs.shape[0]))
                    if self._nx:
                        new[: self._nx] = old[: self._nx]
                    setattr(self, name, new)
            self._Xs_buf[self._nx] = xs
            self._Xd_buf[self._nx] = xd
            self._nx += 1
        self.pair_index.setdefault((exp.src_state, exp.action), []).append(len(self.exps) - 1)
        self.model.add(exp.src_state, exp.action, exp.reward, exp.dest_state, exp.terminated)
        self._changed.append(exp.src_state)
        self._new_dests.append(exp.dest_state)

    #: planning tolerance: V (optimistic and plain) within this of the fixed point of eq. 9;
    #: far below every threshold that reads Q (split epsilon 0.05, action gaps of ~0.05)
    PLAN_TOL = 1e-3

    def plan(self) -> None:
        """Bring Q (and Q_opt, for an explorer that reads it) up to date with the experiences
        added since the last call: only the states whose backups changed are re-planned
        (prioritized sweeping, to PLAN_TOL)."""
        if self._planners is None:
            g = self.task.gamma
            # the optimistic Q is kept only for an explorer that reads it (rmax)
            unknown = ((self.q_opt_value,) if self.explorer.reads_optimistic_q else ()) + (0.0,)
            self._planners = tuple(PrioritizedSweeping(self.model, g, unknown_q=u,
                                                       tol=self.PLAN_TOL) for u in unknown)
        elif self._changed:
            for planner in self._planners:
                planner.update(self._changed, self._new_dests)
        self._changed, self._new_dests = [], []
        self._plans += 1
        self.Q = self._planners[-1].Q
        if self.explorer.reads_optimistic_q:
            self.Q_opt = self._planners[0].Q

    @property
    def X_src(self) -> np.ndarray:
        """Feature rows of every experience's source snapshot (acquired only)."""
        return self._Xs_buf[: self._nx]

    @property
    def X_dest(self) -> np.ndarray:
        """Feature rows of every experience's destination snapshot (acquired only)."""
        return self._Xd_buf[: self._nx]

    def resplit(self, states: tuple[str, ...]) -> None:
        """A split or refit of ``states`` was made: a new split version (the evaluator's and the
        explorers' cache key; ``split_parents`` names what it changed), then :meth:`relabel`."""
        self.split_version += 1
        self.split_parents.append(states)
        self.relabel()

    def relabel(self) -> None:
        """After a split: recompute every experience's labels and rebuild the model."""
        self.src_labels = self.rep.labels_of_features(self.X_src)  # type: ignore[attr-defined]
        self.dest_labels = self.rep.labels_of_features(self.X_dest)  # type: ignore[attr-defined]
        self.model.clear()
        self.pair_index = {}
        for i, (e, s, d) in enumerate(zip(self.exps, self.src_labels, self.dest_labels,
                                          strict=True)):
            self.model.add(s, e.action, e.reward, d, e.terminated)
            self.pair_index.setdefault((s, e.action), []).append(i)
        self._planners, self._changed, self._new_dests = None, [], []
        self.plan()  # solved afresh: a split changes the model everywhere

    def states_visited(self) -> int:
        return len(set(self.src_labels) | set(self.dest_labels))
