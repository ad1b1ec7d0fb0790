"""What the rule learner guarantees about the list it returns (issue 21, item 5), as properties
over random noisy data (hypothesis):

- its fitness is at least the empty list's and, with ``significance: 0``, the best fitness of
  any rule list the search evaluated (with ``significance > 0`` the significance rule may give
  up training fitness for a boolean test on purpose, docs/rule-learner.md);
- no rule can be removed without changing a training prediction;
- pruning is the last step: no rule and no test can be removed without lowering the fitness.

The fitness is recomputed here from the returned list's regions alone (the best label of every
region, the penalties), not taken from the learner.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from afford.conditions.estimator import RuleListClassifier
from afford.conditions.features import Feature, FeatureSpace
from afford.conditions.ga import evolve
from afford.conditions.gaconfig import GAConfig
from afford.conditions.problem import Problem
from afford.conditions.rules import Rule, RuleList

SETTINGS = settings(max_examples=15, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def noisy_data(seed: int, n: int, noise: float, k: int, missing: bool
               ) -> tuple[np.ndarray, np.ndarray, FeatureSpace]:
    """Numeric, boolean, few-valued (ties) and categorical columns; a boolean ``b`` that
    nearly equals the threshold ``u > 0.5`` (where the significance rule swaps one for the
    other); labels from a random two-rule concept with a share ``noise`` of them redrawn
    among ``k`` classes; some missing values with ``missing``."""
    rng = np.random.default_rng(seed)
    u, v = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    b = (u > 0.5) ^ (rng.random(n) < rng.uniform(0, 0.1))
    h = rng.random(n) < 0.5
    ties = rng.integers(0, 4, n).astype(float)
    cat = rng.integers(0, 3, n).astype(float)
    X = np.stack([u, b.astype(float), v, h.astype(float), ties, cat], axis=1)
    t1, t2 = rng.uniform(0.2, 0.9, 2)
    lab = ((b & (v < t1)) | (h & (u > t2))).astype(int)
    flip = rng.random(n) < noise
    lab[flip] = rng.integers(0, k, int(flip.sum()))
    if missing:
        for c in (1, 2, 5):
            X[rng.random(n) < 0.05, c] = np.nan
    y = np.array([f"c{v}" for v in lab])
    kinds = ("num", "bool", "num", "bool", "num", "cat")
    space = FeatureSpace(tuple(Feature(f"x{j}", kd)  # type: ignore[arg-type]
                               for j, kd in enumerate(kinds)))
    return X, y, space


def fitness_of(rl: RuleList, X: np.ndarray, y: np.ndarray, classes: list[Any], tau: float,
               cfg: GAConfig) -> float:
    """The search's fitness of ``rl``'s rules: every region labelled with its best label
    (docs/rule-learner.md, Fitness), minus the penalties."""
    reg = rl.regions(X)
    total = 0.0
    for r in range(len(rl.rules) + 1):
        ys = y[reg == r]
        n = ys.size
        best = max([2.0 * np.count_nonzero(ys == c) - n for c in classes] or [0.0])
        if tau > 0.5:
            best = max(best, n * (2 * tau - 1))
        total += best if n else 0.0
    return total / len(y) - cfg.rule_penalty * len(rl.rules) \
        - cfg.test_penalty * sum(len(r.tests) for r in rl.rules)


def without_rule(rl: RuleList, i: int) -> RuleList:
    return RuleList(rl.rules[:i] + rl.rules[i + 1:], rl.default, rl.space)


def without_test(rl: RuleList, i: int, k: int) -> RuleList:
    r = rl.rules[i]
    tests = r.tests[:k] + r.tests[k + 1:]
    rules = rl.rules[:i] + ((Rule(tests, r.label),) if tests else ()) + rl.rules[i + 1:]
    return RuleList(rules, rl.default, rl.space)


def check_returned(rl: RuleList, fit: float, X: np.ndarray, y: np.ndarray, tau: float,
                   cfg: GAConfig) -> None:
    classes = sorted(set(y.tolist()))
    assert fitness_of(rl, X, y, classes, tau, cfg) == pytest.approx(fit, abs=1e-9)
    empty = RuleList((), classes[0], rl.space)
    assert fit >= fitness_of(empty, X, y, classes, tau, cfg) - 1e-9, "below the empty list"
    pred = rl.predict(X)
    for i in range(len(rl.rules)):
        assert not np.array_equal(without_rule(rl, i).predict(X), pred), \
            f"rule {i} ({rl.rules[i].text(rl.space)}) changes no training prediction"
        assert fitness_of(without_rule(rl, i), X, y, classes, tau, cfg) < fit - 1e-12, \
            f"rule {i} can be pruned"
        for k in range(len(rl.rules[i].tests)):
            assert fitness_of(without_test(rl, i, k), X, y, classes, tau, cfg) < fit - 1e-12, \
                f"test {k} of rule {i} can be pruned"


DATA = dict(seed=st.integers(0, 2**31), n=st.integers(8, 400),
            noise=st.sampled_from([0.0, 0.1, 0.2, 0.4]), k=st.integers(2, 3),
            missing=st.booleans(), tau=st.sampled_from([0.5, 0.8]))
#: the shipped search (configs/conditions.yaml) on a smaller population
SHIPPED = GAConfig(population=20, generations=30, patience=10, islands=2, beam=4,
                   significance=1.5, rule_crossover=0.5)


@SETTINGS
@given(**DATA, islands=st.integers(1, 2), beam=st.sampled_from([0, 4]),
       rule_penalty=st.sampled_from([0.0, 0.01, 0.05]), test_penalty=st.sampled_from([0.0, 0.002]),
       refine_every=st.sampled_from([0, 10]))
def test_evolve_returns_no_less_than_it_evaluated(seed: int, n: int, noise: float, k: int,
                                                  missing: bool, tau: float, islands: int,
                                                  beam: int, rule_penalty: float,
                                                  test_penalty: float, refine_every: int) -> None:
    """significance 0: at least the best list evaluated (every ``Problem.evaluate`` call is
    recorded) and the empty list; no removable rule or test."""
    X, y, space = noisy_data(seed, n, noise, k, missing)
    cfg = GAConfig(population=20, generations=30, patience=10, islands=islands, beam=beam,
                   rule_penalty=rule_penalty, test_penalty=test_penalty,
                   refine_every=refine_every, rule_crossover=0.5 if beam else 0.0,
                   significance=0.0)  # the code default is 1.5: > 0 trades training fitness
    seen: list[float] = []
    evaluate = Problem.evaluate

    def recording(self: Problem, g: Any) -> Any:
        out = evaluate(self, g)
        seen.append(out[0])
        return out

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Problem, "evaluate", recording)
        res = evolve(X, y, cfg, np.random.default_rng(seed), space=space, tau=tau)
    assert res.fitness >= max(seen) - 1e-12, "below the best list the search evaluated"
    check_returned(res.rule_list, res.fitness, X, y, tau, cfg)


@SETTINGS
@given(**DATA)
# found by a search over this generator: the pre-issue-21 learner left a rule that changes no
# prediction (seeds 30, 42) and a test that could be pruned (seed 39)
@example(seed=30, n=108, noise=0.0, k=3, missing=True, tau=0.5)
@example(seed=42, n=99, noise=0.2, k=3, missing=False, tau=0.5)
@example(seed=39, n=587, noise=0.1, k=2, missing=True, tau=0.8)
def test_evolve_with_significance_returns_a_pruned_list(seed: int, n: int, noise: float, k: int,
                                                        missing: bool, tau: float) -> None:
    """significance > 0 (the shipped search): at least the empty list; pruned last."""
    X, y, space = noisy_data(seed, n, noise, k, missing)
    res = evolve(X, y, SHIPPED, np.random.default_rng(seed), space=space, tau=tau)
    check_returned(res.rule_list, res.fitness, X, y, tau, SHIPPED)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(**DATA)
def test_default_estimator_fit_keeps_the_guarantees(seed: int, n: int, noise: float, k: int,
                                                    missing: bool, tau: float) -> None:
    """``RuleListClassifier().fit`` with its defaults (the shipped search settings)."""
    X, y, _ = noisy_data(seed, n, noise, k, missing)
    clf = RuleListClassifier(tau=tau, random_state=seed).fit(X, y, categorical=[5])
    check_returned(clf.rule_list_, clf.fitness_, X, y, tau, clf._config())


def test_the_closing_flip_never_lowers_the_fitness() -> None:
    """``!b -> l1; otherwise -> l2`` is shown as ``b -> l2; otherwise -> l1`` only when that is
    as fit: a missing ``b`` passes neither test, so the two differ where ``b`` is missing."""
    rng = np.random.default_rng(0)
    b = rng.integers(0, 2, 300).astype(float)
    b[:60] = np.nan
    X = np.stack([b, rng.uniform(0, 1, 300)], axis=1)
    y = np.where(b == 0, "c1", "c0")  # missing b: c0, like b == 1
    space = FeatureSpace((Feature("b", "bool"), Feature("u", "num")))
    res = evolve(X, y, SHIPPED, np.random.default_rng(0), space=space)
    assert res.rule_list.lines() == ["!b -> c1", "otherwise -> c0"]
    assert float(np.mean(res.rule_list.predict(X) == y)) == 1.0
