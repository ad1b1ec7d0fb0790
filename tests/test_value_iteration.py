"""Value iteration (eq. 9) and the greedy policy (eq. 8) against closed-form values."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from afford.policy.model import Model
from afford.policy.value_iteration import (
    PrioritizedSweeping,
    greedy,
    optimistic_q,
    policy,
    value_iteration,
    values,
)
from afford.worlds.foraging.types import SKILLS as ACTIONS

FIND, GOTO, PICK, DROP = range(4)


def test_two_state_chain() -> None:
    g = 0.9
    m = Model(ACTIONS)
    m.add("A", "find", 0.0, "B", False)
    m.add("B", "find", 1.0, "A", False)
    q = value_iteration(m, g)
    vb = 1.0 / (1.0 - g * g)
    assert q["B"][FIND] == pytest.approx(vb, abs=1e-8)
    assert q["A"][FIND] == pytest.approx(g * vb, abs=1e-8)
    assert list(q["A"][1:]) == [0.0, 0.0, 0.0]  # untried -> unknown_q = 0
    assert greedy(q, "A", ACTIONS) == "find"


def test_terminal_reward_has_no_future_even_when_optimistic() -> None:
    m = Model(ACTIONS)
    m.add("s", "pick", 1.0, "h", True)
    q = value_iteration(m, 0.9, unknown_q=5.0)
    assert q["s"][PICK] == pytest.approx(1.0)
    assert q["s"][FIND] == 5.0 and q["s"][GOTO] == 5.0 and q["s"][DROP] == 5.0
    assert list(q["h"]) == [5.0] * 4  # never a source: every action untried
    assert greedy(q, "s", ACTIONS) == "find"  # optimistic tie among untried -> first action


def test_stochastic_transition() -> None:
    g = 0.8
    m = Model(ACTIONS)
    m.add("s", "goto", 0.0, "g", False)
    m.add("s", "goto", 0.0, "g", False)
    m.add("s", "goto", 0.0, "s", False)
    m.add("g", "pick", 1.0, "h", True)
    q = value_iteration(m, g)
    vs = g * (2 / 3) / (1 - g / 3)  # V(s) = g (2/3 V(g) + 1/3 V(s)), V(g) = 1
    assert q["g"][PICK] == pytest.approx(1.0)
    assert q["s"][GOTO] == pytest.approx(vs, abs=1e-8)
    assert greedy(q, "s", ACTIONS) == "goto" and greedy(q, "g", ACTIONS) == "pick"


def test_partly_terminal_pair() -> None:
    g = 0.5
    m = Model(ACTIONS)
    m.add("s", "pick", 1.0, "h", True)
    m.add("s", "pick", 0.0, "s", False)
    q = value_iteration(m, g)
    # Q = 0.5 + g * 0.5 * Q  (the terminated half adds reward only)
    assert q["s"][PICK] == pytest.approx(0.5 / (1 - 0.5 * g), abs=1e-9)


def test_gamma_zero_is_immediate_reward() -> None:
    m = Model(ACTIONS)
    m.add("a", "find", 2.0, "b", False)
    m.add("b", "goto", 7.0, "a", False)
    q = value_iteration(m, 0.0)
    assert q["a"][FIND] == 2.0 and q["b"][GOTO] == 7.0


def _random_model(
    rng: np.random.Generator, n_states: int, n_exp: int, acts: tuple[str, ...]
) -> Model:
    m = Model(acts)
    for _ in range(n_exp):
        m.add(
            f"s{rng.integers(n_states)}",
            acts[rng.integers(len(acts))],
            float(rng.normal()),
            f"s{rng.integers(n_states)}",
            bool(rng.random() < 0.1),
        )
    return m


def _policy_values(m: Model, pol: dict[str, str], g: float) -> np.ndarray:
    """Exact V of a deterministic policy by a linear solve; untried pairs are worth 0, forever."""
    states = m.states()
    idx = {s: i for i, s in enumerate(states)}
    n = len(states)
    p = np.zeros((n, n))
    r = np.zeros(n)
    for s, a in pol.items():
        if not m.tried(s, a):
            continue
        r[idx[s]] = m.R(s, a)
        for q, pr in m.continue_probs(s, a).items():
            p[idx[s], idx[q]] += pr
    return np.linalg.solve(np.eye(n) - g * p, r)


@pytest.mark.parametrize("seed", range(5))
def test_matches_brute_force_over_all_policies(seed: int) -> None:
    acts = ("x", "y")
    g = 0.9
    m = _random_model(np.random.default_rng(seed), 3, 12, acts)
    states = m.states()
    q = value_iteration(m, g, tol=1e-11)
    v = np.array([values(q)[s] for s in states])
    best = np.full(len(states), -np.inf)
    for choice in itertools.product(acts, repeat=len(states)):
        vp = _policy_values(m, dict(zip(states, choice, strict=True)), g)
        best = np.maximum(best, vp)
    # the optimal V dominates every policy's V componentwise and is attained by one of them
    np.testing.assert_allclose(v, best, atol=1e-8)
    np.testing.assert_allclose(_policy_values(m, policy(q, acts), g), v, atol=1e-8)


def test_bellman_residual_large_model_and_warm_start() -> None:
    rng = np.random.default_rng(7)
    m = _random_model(rng, 2000, 20_000, ACTIONS)
    g = 0.95
    q = value_iteration(m, g, unknown_q=optimistic_q(3.0, g), tol=1e-9)
    v = values(q)
    worst = 0.0
    for s, a in m.pairs():
        target = m.R(s, a) + g * sum(pr * v[d] for d, pr in m.continue_probs(s, a).items())
        worst = max(worst, abs(q[s][ACTIONS.index(a)] - target))
    assert worst < 1e-8
    q2 = value_iteration(m, g, unknown_q=optimistic_q(3.0, g), tol=1e-9, init=q)
    v2 = values(q2)
    assert max(abs(v[s] - v2[s]) for s in v) < 1e-8


def test_q_rows_are_read_only_and_in_action_order() -> None:
    m = Model(ACTIONS)
    m.add("a", "drop", 1.0, "a", True)
    q = value_iteration(m, 0.9)
    assert q["a"].shape == (4,) and q["a"][DROP] == 1.0
    with pytest.raises(ValueError):
        q["a"][0] = 3.0


def test_greedy_ties_and_unknown_states() -> None:
    q = {"s": np.array([0.0, 1.0, 1.0 + 1e-15, 0.5]), "t": np.array([0.0, 0.0, 0.0, 0.2])}
    assert greedy(q, "s", ACTIONS) == "goto"  # rounding-noise tie -> earlier action
    assert greedy(q, "t", ACTIONS) == "drop"
    assert greedy(q, "never-seen", ACTIONS) == "find"
    assert values(q) == pytest.approx({"s": 1.0, "t": 0.2})
    with pytest.raises(ValueError, match="expected a Q row with 2 entries"):
        greedy(q, "s", actions=("a", "b"))


@pytest.mark.parametrize("gamma", [1.0, -0.1, 1.5, float("nan")])
def test_rejects_bad_gamma(gamma: float) -> None:
    with pytest.raises(ValueError, match="expected 0 <= gamma < 1"):
        value_iteration(Model(ACTIONS), gamma)


def test_empty_model() -> None:
    assert value_iteration(Model(ACTIONS), 0.9) == {}


# -- prioritized sweeping (the agent's incremental planner) -------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("unknown_q", [0.0, 10.0])
def test_prioritized_sweeping_stays_within_tol_of_value_iteration(seed: int,
                                                                  unknown_q: float) -> None:
    rng = np.random.default_rng(seed)
    states = [f"s{i}" for i in range(6)]
    model = Model(ACTIONS)
    gamma, tol = 0.9, 1e-3
    planner: PrioritizedSweeping | None = None
    for k in range(300):
        src = states[int(rng.integers(6))]
        dest = src if rng.random() < 0.4 else states[int(rng.integers(6))]  # many self-loops
        model.add(src, ACTIONS[int(rng.integers(4))], float(rng.random() < 0.1), dest,
                  bool(rng.random() < 0.05))
        if planner is None:
            planner = PrioritizedSweeping(model, gamma, unknown_q=unknown_q, tol=tol)
        else:
            planner.update([src], [dest])
        if k % 25 == 0 or k == 299:
            exact = value_iteration(model, gamma, unknown_q=unknown_q, tol=1e-12)
            assert set(planner.Q) == set(exact)
            for s, row in exact.items():
                assert np.max(np.abs(planner.Q[s] - row)) <= tol + 1e-12, (k, s)
                assert planner.V[s] == pytest.approx(float(np.max(planner.Q[s])))


def test_prioritized_sweeping_solves_self_loops_in_one_backup() -> None:
    """find in an empty spot stays there 9 times in 10: one backup gives the exact value."""
    model = Model(ACTIONS)
    for i in range(10):
        model.add("a", "find", 0.0, "a" if i < 9 else "b", False)
    model.add("b", "pick", 1.0, "end", True)
    planner = PrioritizedSweeping(model, 0.9, tol=1e-6)
    model.add("a", "find", 0.0, "a", False)
    before = planner.backups
    planner.update(["a"])
    assert planner.backups - before == 1
    exact = value_iteration(model, 0.9, tol=1e-12)
    assert planner.Q["a"][ACTIONS.index("find")] == pytest.approx(
        exact["a"][ACTIONS.index("find")], abs=1e-9)


def test_prioritized_sweeping_rejects_bad_tol() -> None:
    with pytest.raises(ValueError, match="tol"):
        PrioritizedSweeping(Model(ACTIONS), 0.9, tol=0.0)
