"""Value iteration over the estimated task model and the greedy policy (paper, eq. 8-9).

Choices (documented here once, used by every representation):

- Untried (state, action) pairs get the constant ``unknown_q``. With
  ``unknown_q = optimistic_q(R_max, gamma) = R_max / (1 - gamma)`` the greedy policy is
  optimistic in the face of uncertainty (exploration); with ``unknown_q = 0`` it is the plain
  certainty-equivalent policy (evaluation).
- A state that was never used as a source (seen only as a destination) has every action untried,
  so its Q row is ``unknown_q`` for every action and V = ``unknown_q``. A state absent from the
  model altogether is treated the same way by :func:`greedy` (it returns the first action).
- Terminated experiences contribute reward but no future value: the future term uses
  :meth:`Model.continue_probs` (non-terminated count / |E_{a,p}|).
- The iteration stops when ``max |V_k+1 - V_k| <= tol * (1 - gamma) / gamma``, which bounds the
  error of V by ``tol``; after ``max_iter`` sweeps the last iterate is returned.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping, Sequence

import numpy as np

from afford.policy.model import Model

QTable = dict[str, np.ndarray]


def optimistic_q(r_max: float, gamma: float) -> float:
    """The optimistic value of an untried pair: an upper bound on any discounted return."""
    _check_gamma(gamma)
    return float(r_max) / (1.0 - gamma)


def _check_gamma(gamma: float) -> None:
    if not (0.0 <= gamma < 1.0) or math.isnan(gamma):
        raise ValueError(f"gamma: expected 0 <= gamma < 1, got {gamma!r}")


def value_iteration(
    model: Model,
    gamma: float,
    unknown_q: float = 0.0,
    tol: float = 1e-9,
    max_iter: int = 10_000,
    init: Mapping[str, np.ndarray] | None = None,
) -> QTable:
    """Q(s, a) = R(s, a) + gamma * sum_s' F_ss'(a) max_b Q(s', b) by value iteration (eq. 9).

    Returns one read-only array per state of ``model.states()``, one entry per action in
    ``model.actions`` order. ``init`` (e.g. the previous result) warm-starts the iteration; it
    changes the number of sweeps, not the fixed point.
    """
    _check_gamma(gamma)
    if not math.isfinite(unknown_q):
        raise ValueError(f"unknown_q: expected a finite number, got {unknown_q!r}")
    if tol <= 0:
        raise ValueError(f"tol: expected > 0, got {tol!r}")
    if max_iter < 1:
        raise ValueError(f"max_iter: expected >= 1, got {max_iter!r}")

    states = model.states()
    n_s, n_a = len(states), len(model.actions)
    if n_s == 0:
        return {}
    s_idx = {s: i for i, s in enumerate(states)}
    a_idx = {a: j for j, a in enumerate(model.actions)}

    r = np.zeros(n_s * n_a)  # R(p, a), eq. 12, flattened as p * n_a + a
    tried = np.zeros(n_s * n_a, dtype=bool)
    rows: list[int] = []
    cols: list[int] = []
    probs: list[float] = []
    for p, a in model.pairs():
        k = s_idx[p] * n_a + a_idx[a]
        n = model.count(p, a)
        r[k] = model.reward_sum(p, a) / n
        tried[k] = True
        for q, c in model.continue_counts(p, a).items():
            rows.append(k)
            cols.append(s_idx[q])
            probs.append(c / n)  # eq. 11, restricted to non-terminated experiences
    row_a = np.asarray(rows, dtype=np.intp)
    col_a = np.asarray(cols, dtype=np.intp)
    prob_a = np.asarray(probs, dtype=float)
    base = np.where(tried, r, unknown_q)

    def sweep(v: np.ndarray) -> np.ndarray:
        future = np.bincount(row_a, weights=prob_a * v[col_a], minlength=n_s * n_a)
        return np.where(tried, base + gamma * future, unknown_q)

    # Initial V: the warm start where given, else the one-step values.
    v = base.reshape(n_s, n_a).max(axis=1)
    if init:
        for s, q_row in init.items():
            i = s_idx.get(s)
            if i is not None and len(q_row) == n_a:
                v[i] = float(np.max(q_row))

    stop = tol * (1.0 - gamma) / gamma if gamma > 0 else math.inf
    q = sweep(v)
    for _ in range(max_iter):
        v_new = q.reshape(n_s, n_a).max(axis=1)  # max_b Q(s', b) = Q(s', pi(s')), eq. 8-9
        delta = float(np.max(np.abs(v_new - v)))
        v = v_new
        q = sweep(v)
        if delta <= stop:
            break
    table = q.reshape(n_s, n_a)
    table.flags.writeable = False
    return {s: table[i] for i, s in enumerate(states)}


def greedy(
    Q: Mapping[str, np.ndarray],  # noqa: N803 (paper notation)
    state: str,
    actions: Sequence[str],
    atol: float = 1e-12,
) -> str:
    """pi(s) = argmax_a Q(s, a) (eq. 8).

    Ties (within ``atol``, to absorb rounding noise) go to the earliest action in ``actions``;
    a state absent from ``Q`` has all actions equal and gets ``actions[0]``.
    """
    row = Q.get(state)
    if row is None:
        return actions[0]
    if len(row) != len(actions):
        raise ValueError(
            f"greedy: expected a Q row with {len(actions)} entries (one per action), "
            f"got {len(row)} for state {state!r}"
        )
    best = float(np.max(row))
    return actions[int(np.flatnonzero(np.asarray(row) >= best - atol)[0])]


def values(Q: Mapping[str, np.ndarray]) -> dict[str, float]:  # noqa: N803 (paper notation)
    """V(s) = max_a Q(s, a) for every state of ``Q``."""
    return {s: float(np.max(row)) for s, row in Q.items()}


def policy(
    Q: Mapping[str, np.ndarray],  # noqa: N803 (paper notation)
    actions: Sequence[str],
) -> dict[str, str]:
    """The greedy action of every state of ``Q`` (eq. 8)."""
    return {s: greedy(Q, s, actions) for s in Q}


class PrioritizedSweeping:
    """Q of eq. 9 kept up to date after each new experience by prioritized sweeping
    (Moore & Atkeson 1993), instead of value iteration over every state.

    After an experience of (p, a) only the backup of p changed; p is backed up, and a change of
    V(p) is passed on to its predecessors q as a *pending* bound ``gamma * F_qp(b) * |dV(p)|``
    on how far q's backup moved. A state is backed up again once its pending bound exceeds
    ``theta = tol * (1 - gamma)``, largest first. Every state not queued then has a Bellman
    residual of at most theta, so V is within ``tol`` of the fixed point of eq. 9 (the
    asynchronous value-iteration bound ``residual / (1 - gamma)``). :meth:`reset` solves from
    scratch by :func:`value_iteration` (after a split rebuilt the model).

    ``Q`` maps every state of the model to a row (one entry per action of ``model.actions``;
    untried pairs hold ``unknown_q``); a backup replaces the row of its state.
    """

    def __init__(self, model: Model, gamma: float, unknown_q: float = 0.0,
                 tol: float = 1e-4) -> None:
        _check_gamma(gamma)
        if not (tol > 0 and math.isfinite(tol)):
            raise ValueError(f"tol: expected a finite number > 0, got {tol!r}")
        self.model = model
        self.gamma = float(gamma)
        self.unknown_q = float(unknown_q)
        self.tol = float(tol)
        self.theta = self.tol * (1.0 - self.gamma)
        self._a_idx = {a: j for j, a in enumerate(model.actions)}
        self.backups = 0  # state backups done (for benchmarks)
        self.reset()

    def reset(self) -> None:
        """Solve the current model from scratch (value iteration to ``tol``)."""
        q = value_iteration(self.model, self.gamma, unknown_q=self.unknown_q, tol=self.tol)
        self.Q: QTable = {s: np.array(row) for s, row in q.items()}
        self._q: dict[str, list[float]] = {s: [float(v) for v in row] for s, row in q.items()}
        self.V: dict[str, float] = {s: max(row) for s, row in self._q.items()}

    def _row(self, s: str) -> list[float]:
        row = self._q.get(s)
        if row is None:
            row = self._q[s] = [self.unknown_q] * len(self.model.actions)
            self.Q[s] = np.array(row)
            self.V[s] = self.unknown_q
        return row

    def _backup(self, p: str) -> float:
        """Bellman backup of p with its self-loops solved exactly; returns |V_new - V_old|.

        With c_a = (sum r + gamma * sum_{q != p} n_q V(q)) / n and g_a = gamma * n_p / n (the
        share of E_{a,p} that stays in p), V(p) = max_a (c_a + g_a V(p)) has the unique
        solution V(p) = max_a c_a / (1 - g_a) (untried actions: unknown_q); then
        Q(p, a) = c_a + g_a V(p). So a state that mostly stays where it is (find in an empty
        spot) needs one backup, not a geometric series of them.
        """
        model, g, V, u, a_idx = self.model, self.gamma, self.V, self.unknown_q, self._a_idx
        row = self._row(p)
        tried = model.tried_actions(p)
        terms = []
        v_new = u if len(tried) < len(a_idx) else -math.inf
        for a in tried:
            n, r_sum, cont = model.backup_terms(p, a)
            future = 0.0
            stay = 0
            for q, c in cont.items():
                if q == p:
                    stay = c
                else:
                    future += c * V.get(q, u)
            c_a = (r_sum + g * future) / n
            g_a = g * stay / n
            terms.append((a_idx[a], c_a, g_a))
            v = c_a / (1.0 - g_a)
            if v > v_new:
                v_new = v
        for j, c_a, g_a in terms:
            row[j] = c_a + g_a * v_new
        self.Q[p] = np.array(row)  # a fresh array: rows handed out earlier stay as they were
        dv = abs(v_new - V[p])
        V[p] = v_new
        self.backups += 1
        return dv

    def update(self, changed: Sequence[str], dests: Sequence[str] = (),
               max_backups: int = 1_000_000) -> None:
        """Re-plan after the model of the states ``changed`` changed (new experiences from
        them); ``dests`` are states that may be new to the model (they get a row)."""
        for s in dests:
            self._row(s)
        heap: list[tuple[float, int, str]] = []
        pending: dict[str, float] = {}
        queued: set[str] = set()
        tick = 0
        for s in changed:
            self._row(s)
            heapq.heappush(heap, (-math.inf, tick, s))
            queued.add(s)
            tick += 1
        g, model, theta = self.gamma, self.model, self.theta
        done = 0
        while heap and done < max_backups:
            _, _, p = heapq.heappop(heap)
            queued.discard(p)
            pending.pop(p, None)
            dv = self._backup(p)
            done += 1
            if dv <= 0.0:
                continue
            for q, b in model.predecessors(p):
                if q == p:
                    continue  # solved exactly by the backup
                n, _, cont = model.backup_terms(q, b)
                bound = pending.get(q, 0.0) + g * cont[p] / n * dv
                pending[q] = bound
                if bound > theta and q not in queued:
                    heapq.heappush(heap, (-bound, tick, q))
                    queued.add(q)
                    tick += 1
