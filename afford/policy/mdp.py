"""The learned task model M(S, A, F, R) (paper 3.1, eq. 10-12) as flat arrays, and eq. 9 solved
on them: what the model-based explorers (:mod:`afford.policy.explore`) draw from and plan on.

:func:`tables` flattens a :class:`~afford.policy.model.Model`; :class:`TableCache` keeps the same
arrays up to date from an agent's experiences; :func:`solve` computes Q of eq. 9 on sparse
transitions (policy iteration for small models, value iteration for large ones).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from afford.policy.model import Model
from afford.types import Experience


class ExperienceSource(Protocol):
    """What :class:`TableCache` reads from the agent (:class:`afford.policy.agent.Agent`)."""

    model: Model
    exps: list[Experience]   # the model's experiences, in the order they were added
    src_labels: list[str]    # their source labels
    dest_labels: list[str]   # their destination labels


@dataclass
class Tables:
    """The model's counts as flat arrays over pairs ``k = state index * n_actions + action``."""

    states: list[str]
    index: dict[str, int]
    n_a: int
    n: np.ndarray            # |E_{a,p}| per pair (0: untried)
    r_sum: np.ndarray        # sum of rewards per pair
    term: np.ndarray         # terminated experiences per pair
    rows: np.ndarray         # pair of each (pair, continuing destination) entry
    cols: np.ndarray         # destination state index of the entry
    cnt: np.ndarray          # experiences of the entry


def tables(model: Model, merge: Mapping[str, str] | None = None) -> Tables:
    """Flatten the model's counts (O(entries)). ``merge`` maps states to the state they are
    counted as (a split's children to its parent): the tables of the model with them merged,
    as if every experience had been labelled so."""
    merge = merge or {}
    states = sorted({merge.get(s, s) for s in model.states()}) if merge else model.states()
    index = {s: i for i, s in enumerate(states)}
    n_a = len(model.actions)
    a_idx = {a: j for j, a in enumerate(model.actions)}
    size = len(states) * n_a
    n, r_sum, term = np.zeros(size), np.zeros(size), np.zeros(size)
    entry: dict[tuple[int, int], int] = {}  # (pair, destination) -> its place in rows / cols
    rows: list[int] = []
    cols: list[int] = []
    cnt: list[int] = []
    for p, a in model.pairs():
        k = index[merge.get(p, p)] * n_a + a_idx[a]
        n[k] += model.count(p, a)
        r_sum[k] += model.reward_sum(p, a)
        cont = model.continue_counts(p, a)
        term[k] += model.count(p, a) - sum(cont.values())
        for q, c in cont.items():
            j = index[merge.get(q, q)]
            at = entry.get((k, j))
            if at is None:
                entry[(k, j)] = len(rows)
                rows.append(k)
                cols.append(j)
                cnt.append(c)
            else:
                cnt[at] += c
    return Tables(states, index, n_a, n, r_sum, term, np.asarray(rows, dtype=np.intp),
                  np.asarray(cols, dtype=np.intp), np.asarray(cnt, dtype=float))


#: the largest state count solved exactly by policy iteration with a dense linear solve; larger
#: models (the discretized baselines: 100-1000 states) use value iteration on sparse transitions
#: (measured: at 128 states a dense solve costs 0.2-0.7 ms, and value iteration is as fast;
#: sparse policy iteration with scipy's spsolve was no faster)
DENSE_STATES = 64


class TableCache:
    """:func:`tables` of an agent's model, kept by adding only the experiences added since the
    last call (O(new experiences) in Python, O(entries) in numpy) instead of flattening the
    whole model.

    The arrays are exactly those :func:`tables` returns (the same entries in the same order, the
    same float sums), so draws from them are the same numbers. Internally states carry ids in
    the order they first appear and pairs ``id * n_actions + action``; a draw maps them to the
    sorted state order of :meth:`Model.states`, and orders the entries as the model does (pairs
    in first-try order, each pair's destinations in first-seen order). After
    :meth:`Model.clear` (a split) the cache starts again from the agent's experiences.
    """

    def __init__(self) -> None:
        self._key = (-1, 0)  # (model epoch, experiences taken in)
        self._t: Tables | None = None

    def _reset(self, n_a: int, actions: Sequence[str]) -> None:
        self._n_a = n_a
        self._a_idx = {a: j for j, a in enumerate(actions)}
        self._ids: dict[str, int] = {}            # state -> id (first appearance)
        self._pairs: dict[int, int] = {}          # id-space pair -> its row in the lists below
        self._p_key: list[int] = []               # id-space pair of each tried pair
        self._p_n: list[int] = []
        self._p_r: list[float] = []
        self._p_term: list[int] = []
        self._entries: dict[tuple[int, int], int] = {}  # (pair row, dest id) -> entry
        self._e_pair: list[int] = []               # pair row of each entry (pair rows are
        self._e_dest: list[int] = []               # first-try ranks), destination id
        self._e_cnt: list[int] = []
        self._new_states = self._new_entries = True
        self._t = None

    def _id(self, state: str) -> int:
        i = self._ids.get(state)
        if i is None:
            i = self._ids[state] = len(self._ids)
            self._new_states = True
        return i

    def get(self, agent: ExperienceSource) -> Tables:
        model = agent.model
        if len(agent.src_labels) != len(model):  # a model not filled from the agent's list
            self._key, self._t = (-1, 0), None
            return tables(model)
        if self._key[0] != model.epoch or self._key[1] > len(model):
            self._reset(len(model.actions), model.actions)
            self._key = (model.epoch, 0)
        start, end = self._key[1], len(model)
        a_idx, n_a = self._a_idx, self._n_a
        for i in range(start, end):
            e = agent.exps[i]
            src, dest = self._id(agent.src_labels[i]), self._id(agent.dest_labels[i])
            key = src * n_a + a_idx[e.action]
            row = self._pairs.get(key)
            if row is None:
                row = self._pairs[key] = len(self._p_key)
                self._p_key.append(key)
                self._p_n.append(0)
                self._p_r.append(0.0)
                self._p_term.append(0)
            self._p_n[row] += 1
            self._p_r[row] += float(e.reward)
            if e.terminated:
                self._p_term[row] += 1
            else:
                entry = self._entries.get((row, dest))
                if entry is None:
                    entry = self._entries[(row, dest)] = len(self._e_cnt)
                    self._e_pair.append(row)
                    self._e_dest.append(dest)
                    self._e_cnt.append(0)
                    self._new_entries = True
                self._e_cnt[entry] += 1
        if self._t is not None and end == self._key[1]:
            return self._t
        self._key = (model.epoch, end)
        self._t = self._tables()
        return self._t

    def _tables(self) -> Tables:
        n_a = self._n_a
        if self._new_states:
            names = list(self._ids)
            order = sorted(range(len(names)), key=names.__getitem__)
            self._states = [names[i] for i in order]
            rank = np.empty(len(names), dtype=np.intp)
            rank[order] = np.arange(len(names))
            self._rank = rank
        if self._new_states or self._new_entries:
            e_pair = np.asarray(self._e_pair, dtype=np.intp)
            # entries grouped by pair (first-try order), then by first appearance
            self._e_order = np.lexsort((np.arange(e_pair.size), e_pair))
            self._new_entries = False
        rank = self._rank
        p_key = np.asarray(self._p_key, dtype=np.intp)
        k = rank[p_key // n_a] * n_a + p_key % n_a  # pair index in the sorted state order
        size = len(self._states) * n_a
        n, r_sum, term = np.zeros(size), np.zeros(size), np.zeros(size)
        n[k] = self._p_n
        r_sum[k] = self._p_r
        term[k] = self._p_term
        o = self._e_order
        rows = k[np.asarray(self._e_pair, dtype=np.intp)[o]]
        cols = rank[np.asarray(self._e_dest, dtype=np.intp)[o]]
        cnt = np.asarray(self._e_cnt, dtype=float)[o]
        if self._new_states:
            self._index = {s: i for i, s in enumerate(self._states)}
            self._new_states = False
        return Tables(self._states, self._index, n_a, n, r_sum, term, rows, cols, cnt)


def solve(reward: np.ndarray, rows: np.ndarray, cols: np.ndarray, probs: np.ndarray,
          n_s: int, n_a: int, gamma: float, fixed: np.ndarray | None = None,
          fixed_q: float = 0.0, v0: np.ndarray | None = None, tol: float = 1e-6,
          max_iter: int = 10_000) -> np.ndarray:
    """Q = reward + gamma * sum_q P(q) max_b Q(q, b) (eq. 9), Q as (n_s, n_a).

    ``rows`` / ``cols`` / ``probs``: the sparse continuing transitions (pair, destination,
    probability; each pair's probabilities sum to at most 1, the rest ends the episode; a pair
    may list one destination more than once). Pairs flagged in ``fixed`` keep the constant
    ``fixed_q``. Up to :data:`DENSE_STATES` states: policy iteration (Howard), exact up to
    rounding: each step solves ``(I - gamma P_pi) V = R_pi`` (nonsingular: gamma < 1 and every
    row of P sums to at most 1) and switches a state's action only where another is better by
    more than 1e-12, so it ends in a few steps (``v0`` seeds the first policy). Larger models:
    value iteration until the sup-norm change of V is <= ``tol * (1 - gamma) / gamma`` (V within
    ``tol`` of the fixed point).
    """
    if n_s <= DENSE_STATES:
        return _policy_iteration(reward, rows, cols, probs, n_s, n_a, gamma, fixed, fixed_q, v0,
                                 max_iter)
    return _value_iteration(reward, rows, cols, probs, n_s, n_a, gamma, fixed, fixed_q, v0, tol,
                            max_iter)


def solve_mean(t: Tables, gamma: float, bonus: np.ndarray | None = None, untried_q: float = 0.0,
               v0: np.ndarray | None = None, tol: float = 1e-6) -> np.ndarray:
    """:func:`solve` on the tables' mean model (eq. 10-12: mean reward, transition
    frequencies), ``bonus`` added to each pair's mean reward; untried pairs keep ``untried_q``."""
    n = np.maximum(t.n, 1.0)
    reward = t.r_sum / n if bonus is None else t.r_sum / n + bonus
    return solve(reward, t.rows, t.cols, t.cnt / n[t.rows], len(t.states), t.n_a, gamma,
                 fixed=t.n == 0, fixed_q=untried_q, v0=v0, tol=tol)


def _policy_iteration(reward: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                      probs: np.ndarray, n_s: int, n_a: int, gamma: float,
                      fixed: np.ndarray | None, fixed_q: float, v0: np.ndarray | None,
                      max_iter: int) -> np.ndarray:
    if n_s == 0:
        return np.zeros((0, n_a))
    pairs = n_s * n_a
    p = np.bincount(rows * n_s + cols, weights=probs, minlength=pairs * n_s).reshape(pairs, n_s)
    r = np.asarray(reward, dtype=float)
    if fixed is not None:
        p[fixed] = 0.0
        r = np.where(fixed, fixed_q, r)
    p3 = p.reshape(n_s, n_a, n_s)
    r2 = r.reshape(n_s, n_a)
    idx = np.arange(n_s)
    pi = (r2 if v0 is None else r2 + gamma * (p3 @ v0)).argmax(axis=1)
    eye = np.eye(n_s)
    q = r2
    for _ in range(max_iter):
        v = np.linalg.solve(eye - gamma * p3[idx, pi], r2[idx, pi])
        q = r2 + gamma * (p3 @ v)
        best = q.argmax(axis=1)
        better = q[idx, best] > q[idx, pi] + 1e-12
        if not better.any():
            break
        pi = np.where(better, best, pi)
    return q


def _row_max(q: np.ndarray, n_a: int) -> np.ndarray:
    """Max over each state's ``n_a`` actions of a flat Q, as ``n_a - 1`` elementwise maxima of
    strided views: the values of ``q.reshape(-1, n_a).max(axis=1)`` at an eighth of its cost."""
    m = q[0::n_a].copy()
    for j in range(1, n_a):
        np.maximum(m, q[j::n_a], out=m)
    return m


def _value_iteration(reward: np.ndarray, rows: np.ndarray, cols: np.ndarray, probs: np.ndarray,
                     n_s: int, n_a: int, gamma: float, fixed: np.ndarray | None,
                     fixed_q: float, v0: np.ndarray | None, tol: float,
                     max_iter: int) -> np.ndarray:
    stop = tol * (1.0 - gamma) / gamma if gamma > 0 else np.inf
    v = reward.reshape(n_s, n_a).max(axis=1) if v0 is None else v0.copy()
    w = probs

    size = n_s * n_a

    def sweep(v: np.ndarray) -> np.ndarray:
        q = reward + gamma * np.bincount(rows, weights=w * v[cols], minlength=size)
        return q if fixed is None else np.where(fixed, fixed_q, q)

    q = sweep(v)
    for _ in range(max_iter):
        v_new = _row_max(q, n_a)
        delta = float(abs(v_new - v).max()) if n_s else 0.0
        v = v_new
        q = sweep(v)
        if delta <= stop:
            break
    return q.reshape(n_s, n_a)


__all__: Sequence[str] = ["DENSE_STATES", "ExperienceSource", "TableCache", "Tables", "solve",
                          "solve_mean", "tables"]
