"""The GA over rule lists and the scikit-learn-style RuleListClassifier (generic mode)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from afford.conditions.estimator import RuleListClassifier
from afford.conditions.features import FeatureSpace
from afford.conditions.ga import evolve
from afford.conditions.gaconfig import GAConfig
from afford.conditions.rules import UNDETERMINED, RuleFormatError, RuleList


def multiplexer(k: int) -> tuple[np.ndarray, np.ndarray]:
    """All inputs of the (k + 2^k)-bit boolean multiplexer: k address bits then 2^k data bits."""
    n = k + 2**k
    X = np.array(list(itertools.product([0, 1], repeat=n)), dtype=float)
    addr = (X[:, :k] @ (2 ** np.arange(k)[::-1])).astype(int)
    return X, X[np.arange(len(X)), k + addr].astype(int)


def test_recovers_a_known_rule() -> None:
    rng = np.random.default_rng(3)
    X = rng.uniform(0, 1, size=(800, 4))
    y = np.where((X[:, 0] <= 0.3) & (X[:, 2] > 0.6), "yes", "no")
    clf = RuleListClassifier(random_state=1).fit(X[:600], y[:600])
    assert clf.score(X[600:], y[600:]) >= 0.99
    rl = clf.rule_list_
    tests = {(X_t.f, X_t.op): X_t.value for r in rl.rules for X_t in r.tests}
    assert tests.get((0, "<=")) == pytest.approx(0.3, abs=0.02) or \
        tests.get((0, ">")) == pytest.approx(0.3, abs=0.02)
    assert tests.get((2, ">")) == pytest.approx(0.6, abs=0.02) or \
        tests.get((2, "<=")) == pytest.approx(0.6, abs=0.02)
    assert set(clf.predict(X).tolist()) == {"yes", "no"}
    assert rl.n_rules <= 2


def test_six_bit_multiplexer_is_learned_exactly() -> None:
    X, y = multiplexer(2)
    clf = RuleListClassifier(random_state=0).fit(X, y)
    assert clf.score(X, y) == 1.0
    assert clf.predict(X).dtype.kind == "i"
    assert clf.rule_list_.n_rules <= 6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eleven_bit_multiplexer_in_one_default_fit(seed: int) -> None:
    """The issue-14 search (covering starts, islands): one default fit, all 2048 inputs.
    bench/conditions.py runs 10 seeds; the pre-issue-14 GA got 92.2% / 99.2% for seeds 0 / 1."""
    X, y = multiplexer(3)
    clf = RuleListClassifier(random_state=seed).fit(X, y)
    assert clf.score(X, y) == 1.0
    assert clf.rule_list_.n_rules == 8  # one rule per address, default for the rest


def test_the_current_search_is_the_one_default() -> None:
    """One way to learn a rule list (issue 23): GAConfig's defaults, the estimator's defaults
    and configs/conditions.yaml's ``ga:`` are the same search (issue 14's). The split
    classifier's plain GA is its own documented choice (SplitConfig), not a default."""
    from afford.conditions.learn import ConditionsConfig
    from afford.config import dump_config, load_config
    from afford.policy.config import SplitConfig
    from afford.resources import config_path

    cfg = GAConfig()
    assert (cfg.islands, cfg.beam, cfg.rule_crossover, cfg.significance) == (2, 8, 0.5, 1.5)
    est = RuleListClassifier().get_params()
    assert {k: est[k] for k in GAConfig.model_fields} == dump_config(cfg)
    assert load_config(ConditionsConfig, config_path("conditions")).ga == cfg == \
        ConditionsConfig().ga
    plain = SplitConfig().ga
    assert (plain.islands, plain.beam, plain.rule_crossover, plain.significance) == \
        (1, 0, 0.0, 0.0)
    X, y = multiplexer(3)
    rl = evolve(X, y, cfg, np.random.default_rng(0)).rule_list
    assert float(np.mean(rl.predict(X) == y)) == 1.0  # the plain GA missed it with this seed


def test_random_labels_inside_a_region_give_undetermined() -> None:
    rng = np.random.default_rng(5)
    X = rng.uniform(0, 1, size=(2000, 3))
    y = np.where(X[:, 1] > 0.5, 1, rng.integers(0, 2, size=2000))
    clf = RuleListClassifier(tau=0.9, random_state=2).fit(X, y)
    grid = np.column_stack([np.linspace(0.01, 0.99, 99)] * 3)
    pred = clf.predict(grid).tolist()
    for x1, p in zip(grid[:, 1], pred, strict=True):
        if x1 < 0.45:
            assert p == UNDETERMINED, (x1, p)
        elif x1 > 0.55:
            assert p == 1, (x1, p)
    # tau = 0.5 disables undetermined (2-class split classifiers)
    clf2 = RuleListClassifier(tau=0.5, random_state=2).fit(X, y)
    assert UNDETERMINED not in set(clf2.predict(grid).tolist())


def test_same_seed_same_rules() -> None:
    rng = np.random.default_rng(0)
    X = rng.uniform(0, 1, size=(500, 3))
    y = ((X[:, 0] > 0.4) | (X[:, 1] < 0.2)).astype(int)
    y[rng.random(500) < 0.05] ^= 1  # noise, so that the search has choices to make
    cfg = GAConfig(generations=30, patience=30)
    a = evolve(X, y, cfg, np.random.default_rng(42)).rule_list
    b = evolve(X, y, cfg, np.random.default_rng(42)).rule_list
    assert a.text() == b.text()
    assert a.to_dict() == b.to_dict()


def test_categorical_columns_and_feature_names() -> None:
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.integers(0, 4, 400), rng.uniform(0, 1, 400)]).astype(float)
    y = np.where(X[:, 0] == 2, "b", "a")
    clf = RuleListClassifier(random_state=0).fit(X, y, feature_names=["kind", "w"],
                                                 categorical=["kind"])
    assert clf.score(X, y) == 1.0
    assert clf.rule_list_.lines()[0] in ("kind == 2 -> b", "kind != 2 -> a")


def test_estimator_params() -> None:
    clf = RuleListClassifier(population=20, tau=0.8)
    params = clf.get_params()
    assert params["population"] == 20 and params["tau"] == 0.8 and "random_state" in params
    assert clf.set_params(generations=5) is clf and clf.generations == 5
    with pytest.raises(ValueError, match="Invalid parameter 'foo'"):
        clf.set_params(foo=1)
    with pytest.raises(ValueError, match="not fitted"):
        RuleListClassifier().predict(np.zeros((1, 1)))
    with pytest.raises(TypeError):
        RuleListClassifier(10)  # type: ignore[misc]  # keyword-only, like scikit-learn
    with pytest.raises(ValueError, match="population"):
        RuleListClassifier(population=2).fit(np.zeros((4, 1)), [0, 1, 0, 1])
    # rebuilt from its params like sklearn.base.clone does
    clone = RuleListClassifier(**clf.get_params())
    assert clone.get_params() == clf.get_params()


def test_rng_must_be_a_generator_and_empty_data() -> None:
    with pytest.raises(TypeError, match="Generator"):
        evolve(np.zeros((3, 1)), [0, 1, 0], GAConfig(), 0)  # type: ignore[arg-type]
    res = evolve(np.zeros((0, 2)), [], GAConfig(), np.random.default_rng(0), tau=0.9,
                 classes=["failure", "success"])
    assert res.rule_list.text() == "otherwise -> undetermined"


def test_relational_test_is_learned() -> None:
    """y = (x0 <= x1): no threshold on either column expresses it; a declared relation does."""
    rng = np.random.default_rng(4)
    X = rng.uniform(0, 100, size=(600, 3))
    y = (X[:, 0] <= X[:, 1]).astype(int)
    clf = RuleListClassifier(random_state=0, relations=[(0, 1)]).fit(X[:400], y[:400])
    assert clf.score(X[400:], y[400:]) == 1.0
    assert clf.rule_list_.n_rules == 1
    assert clf.rule_list_.lines()[0] in ("x0 <= x1 -> 1", "x0 > x1 -> 0")
    without = RuleListClassifier(random_state=0).fit(X[:400], y[:400])
    assert without.score(X[400:], y[400:]) < 0.97
    # round trip through the structured form, strict about undeclared pairs
    d = clf.rule_list_.to_dict()
    assert "other" in d["rules"][0]["tests"][0]
    space = clf.rule_list_.space
    assert RuleList.from_dict(d, space, labels=None).text() == clf.rule_list_.text()
    with pytest.raises(RuleFormatError, match="not declared"):
        RuleList.from_dict(d, FeatureSpace.generic(3), labels=None)


def test_relational_categorical_equality() -> None:
    """color(held) == color(x) with categorical codes (and NaN = missing is never equal)."""
    rng = np.random.default_rng(8)
    a = rng.integers(0, 4, 500).astype(float)
    b = rng.integers(0, 4, 500).astype(float)
    b[:50] = np.nan
    X = np.column_stack([a, b, rng.uniform(0, 1, 500)])
    y = np.where(a == b, "same", "other")
    clf = RuleListClassifier(random_state=1, relations=[("held", "seen")]).fit(
        X, y, feature_names=["held", "seen", "w"], categorical=[0, 1])
    assert clf.score(X, y) == 1.0
    assert clf.rule_list_.lines()[0] in ("held == seen -> same", "held != seen -> other")
    with pytest.raises(ValueError, match="relations"):
        RuleListClassifier(relations=[(0, 7)]).fit(X, y)
    with pytest.raises(ValueError, match="same categories|numeric or two categorical"):
        RuleListClassifier(relations=[(0, 2)]).fit(X, y, categorical=[0, 1])


def test_a_saturated_default_fit_grows() -> None:
    """Issue 20: a fit that fills max_rules with training errors left is repeated larger (the
    6-bit multiplexer needs 4 rules; 2 are allowed at first). bench/grow.py: the 20-bit one."""
    X, y = multiplexer(2)
    clf = RuleListClassifier(max_rules=2, init_rules=1, random_state=0).fit(X, y)
    assert clf.max_rules_ >= 4 and clf.score(X, y) == 1.0
    fixed = RuleListClassifier(max_rules=2, init_rules=1, random_state=0, grow=0).fit(X, y)
    assert fixed.max_rules_ == 2 and fixed.rule_list_.n_rules <= 2 and fixed.score(X, y) < 1.0
