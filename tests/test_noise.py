"""Noisy boundaries (afford.conditions.bands): chance-conjunct pruning and undetermined bands."""

from __future__ import annotations

import math

import numpy as np
import pytest

from afford.conditions.bands import (
    add_bands,
    band_of,
    binomial_cdf,
    binomial_tail,
    isotonic,
    logistic_band,
    prune_chance_tests,
)
from afford.conditions.features import Feature, FeatureSpace
from afford.conditions.learn import ConditionsConfig
from afford.conditions.rules import UNDETERMINED, Rule, RuleList, make_test
from afford.config import ConfigError, load_config

SPACE = FeatureSpace((Feature("visible", "bool"), Feature("size", "num"),
                      Feature("distance", "num"), Feature("min_sonar", "num")))


def _pick_data(n: int, noise: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """pick-like data: success iff true size <= 250 and true distance <= 500; readings noisy."""
    size = rng.uniform(100, 400, n)
    dist = rng.uniform(0, 1000, n)
    y = np.where((size <= 250) & (dist <= 500), "success", "failure")
    X = np.column_stack([np.ones(n), size + rng.normal(0, noise / 2, n) if noise else size,
                         dist + rng.normal(0, noise, n) if noise else dist,
                         rng.uniform(0, 3000, n)])
    return X, y


def _pick_rules(size: float = 250.0, dist: float = 500.0) -> RuleList:
    return RuleList((Rule((make_test(SPACE, 1, "<=", size), make_test(SPACE, 2, "<=", dist)),
                          "success"),), "failure", SPACE)


def _determined_accuracy(rl: RuleList, X: np.ndarray, y: np.ndarray) -> float:
    p = rl.predict(X)
    d = p != UNDETERMINED
    return float(np.mean(p[d] == y[d]))


def test_binomial_tail_is_exact() -> None:
    for n in range(0, 12):
        for a in range(0, n + 2):
            want = sum(math.comb(n, k) for k in range(a, n + 1)) / 2**n if a <= n else 0.0
            assert binomial_tail(a, n) == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_isotonic_pools_violators() -> None:
    fit = isotonic(np.array([0.0, 1.0, 0.0, 1.0, 1.0]), np.ones(5))
    assert fit.tolist() == [0.0, 0.5, 0.5, 1.0, 1.0]
    assert np.all(np.diff(isotonic(np.random.default_rng(0).random(50), np.ones(50))) >= 0)


def test_the_numerics_are_scipys() -> None:
    """The binomial tail / CDF and the monotone fit are scipy's (issue 22, item 10), bit for
    bit: scipy.special's binomial distribution functions and scipy.optimize's
    pool-adjacent-violators, not a copy of them."""
    from scipy.optimize import isotonic_regression
    from scipy.special import bdtr, bdtrc

    for n in (1, 7, 60, 333, 2500):
        for a in range(1, n + 1, max(1, n // 25)):
            assert binomial_tail(a, n) == float(bdtrc(a - 1, n, 0.5))
            assert binomial_cdf(a, n, 0.9) == float(bdtr(a, n, 0.9))
    rng = np.random.default_rng(3)
    for n in (1, 10, 1000, 5000):
        c = (rng.random(n) < np.linspace(0, 1, n)).astype(np.float64)
        w = rng.integers(1, 5, n).astype(np.float64)
        assert np.array_equal(isotonic(c, w), isotonic_regression(c, weights=w).x)


def test_prune_removes_a_chance_conjunct_and_keeps_the_real_tests() -> None:
    X, y = _pick_data(600, 0.0, np.random.default_rng(1))
    X[:3, 3] = 0.0  # three readings with a sonar at 0 mm
    y[:3] = "failure"
    chance = RuleList((Rule((make_test(SPACE, 1, "<=", 250.0), make_test(SPACE, 2, "<=", 500.0),
                             make_test(SPACE, 3, ">", 0.016)), "success"),), "failure", SPACE)
    pruned = prune_chance_tests(chance, X, y, 0.05)
    assert pruned.lines() == ["size <= 250 & distance <= 500 -> success", "otherwise -> failure"]
    # an unpruned real list is left as it is; alpha 0 switches pruning off
    assert prune_chance_tests(_pick_rules(), X, y, 0.05) == _pick_rules()
    assert prune_chance_tests(chance, X, y, 0.0) == chance


def test_prune_removes_a_rule_that_fits_one_sample() -> None:
    X, y = _pick_data(600, 0.0, np.random.default_rng(2))
    lone = make_test(SPACE, 3, "<=", float(np.sort(X[:, 3])[0]))
    y[np.argmin(X[:, 3])] = "success"
    rl = RuleList((Rule((lone,), "success"),) + _pick_rules().rules, "failure", SPACE)
    assert prune_chance_tests(rl, X, y, 0.05) == rl  # tests only
    assert prune_chance_tests(rl, X, y, 0.05, rules=True) == _pick_rules()


@pytest.mark.parametrize("method", ["logistic", "isotonic", "both"])
def test_no_band_on_noise_free_data(method: str) -> None:
    X, y = _pick_data(800, 0.0, np.random.default_rng(3))
    rl = _pick_rules(250.0, 500.0)
    assert add_bands(rl, X, y, 0.95, 2, method) == rl


def test_band_absorbs_the_noise_at_a_threshold() -> None:
    rng = np.random.default_rng(4)
    X, y = _pick_data(3000, 20.0, rng)
    Xt, yt = _pick_data(20000, 20.0, rng)
    rl = _pick_rules(247.0, 508.0)  # slightly off, as a GA leaves them
    banded = add_bands(rl, X, y, 0.95, 2, "both")
    bands = [r for r in banded.rules if r.label == UNDETERMINED]
    assert len(bands) == 2  # one on size, one on distance
    for r, limit in zip(bands, (250.0, 500.0), strict=True):
        lo, hi = sorted(t.value for t in r.tests[:2])
        assert lo < limit < hi
    # the shown thresholds are the logistic centres, close to the true limits
    last = banded.rules[-1]
    assert abs(last.tests[0].value - 250) / 250 < 0.02
    assert abs(last.tests[1].value - 500) / 500 < 0.02
    assert _determined_accuracy(banded, Xt, yt) > _determined_accuracy(rl, Xt, yt)
    assert _determined_accuracy(banded, Xt, yt) >= 0.995
    # the band is pure post-processing: same input, same rule list; the text reads back
    assert add_bands(rl, X, y, 0.95, 2, "both") == banded
    assert RuleList.from_dict(banded.to_dict(), SPACE) == banded


def test_band_estimates_on_one_axis() -> None:
    rng = np.random.default_rng(5)
    true = rng.uniform(0, 1000, 2000)
    u = true + rng.normal(0, 20, true.size)
    c = true > 500
    lo, hi, centre = logistic_band(u, c, 510.0, 0.95, 2) or (0, 0, 0)
    assert abs(centre - 500) < 10 and lo < 485 and hi > 515
    lo, hi, centre = band_of(u, c, 510.0, 0.95, 2) or (0, 0, 0)
    assert lo < 500 < hi
    assert logistic_band(true, c, 500.0, 0.95, 2) is None  # separable: nothing to absorb


def test_config_options_are_checked(tmp_path: object) -> None:
    from pathlib import Path

    p = Path(str(tmp_path)) / "c.yaml"
    p.write_text("band_tau: 1.5\n")
    with pytest.raises(ConfigError, match="band_tau"):
        load_config(ConditionsConfig, p)
    p.write_text("band_method: spline\n")
    with pytest.raises(ConfigError, match="band_method"):
        load_config(ConditionsConfig, p)


def test_prune_keeps_a_test_that_guards_an_undetermined_region() -> None:
    # find in a sparse world: with nothing in view the outcome is a coin; visible(x) keeps
    # those readings undetermined and must stay even though it gains no correct sample
    rng = np.random.default_rng(6)
    vis = rng.random(400) < 0.7
    X = np.column_stack([vis.astype(float), np.full(400, 200.0), np.full(400, 300.0),
                         np.full(400, 500.0)])
    y = np.where(vis | (rng.random(400) < 0.5), "success", "failure")
    rl = RuleList((Rule((make_test(SPACE, 0, "==", 1.0),), "success"),), UNDETERMINED, SPACE)
    assert prune_chance_tests(rl, X, y, 0.05, rules=True) == rl
