"""RuleListClassifier under scikit-learn's estimator contract (issue 14, item 4).

Skipped without the optional extra (``pip install afford[sklearn]``).
"""

from __future__ import annotations

import importlib.util
import itertools
import pickle

import numpy as np
import pytest

sklearn = pytest.importorskip("sklearn", reason="scikit-learn is an optional extra "
                                                "(pip install afford[sklearn])")

from sklearn.base import clone  # noqa: E402
from sklearn.model_selection import GridSearchCV, cross_val_score  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import FunctionTransformer  # noqa: E402
from sklearn.utils.estimator_checks import check_estimator  # noqa: E402

from afford.conditions.estimator import RuleListClassifier  # noqa: E402

FAST = dict(population=12, generations=15, patience=5, islands=1, beam=4)


def _mux6() -> tuple[np.ndarray, np.ndarray]:
    X = np.array(list(itertools.product([0, 1], repeat=6)), dtype=float)
    addr = (X[:, 0] * 2 + X[:, 1]).astype(int)
    return X, X[np.arange(64), 2 + addr].astype(int)


def test_check_estimator_passes() -> None:
    """Every check of sklearn.utils.estimator_checks.check_estimator passes; the only one not
    run is check_array_api_input, which sklearn itself skips unless SCIPY_ARRAY_API is set
    (the estimator works on numpy arrays only), and the pandas check, which sklearn skips when
    pandas is not installed (it is not a dependency of afford or of its extras)."""
    with pytest.warns(UserWarning, match="does not inherit from"):
        # afford does not depend on scikit-learn, so the class cannot inherit BaseEstimator;
        # it implements the same protocol instead
        results = check_estimator(RuleListClassifier(**FAST), on_fail=None)
    failed = [(r["check_name"], repr(r["exception"])) for r in results
              if r["status"] == "failed"]
    assert not failed, failed
    skipped = {r["check_name"] for r in results if r["status"] == "skipped"}
    allowed = {"check_array_api_input"}
    if importlib.util.find_spec("pandas") is None:
        allowed.add("check_classifier_data_not_an_array")
    assert skipped <= allowed, skipped
    assert len(results) > 40


def test_cross_val_score_and_grid_search() -> None:
    X, y = _mux6()
    X = np.vstack([X] * 4)
    y = np.concatenate([y] * 4)
    scores = cross_val_score(RuleListClassifier(random_state=0), X, y, cv=3)
    assert scores.shape == (3,) and scores.min() == 1.0
    # grow=0: the sizes compared are the sizes used (a default fit grows a saturated list)
    grid = GridSearchCV(RuleListClassifier(**FAST, grow=0), {"max_tests": [1, 3]}, cv=3).fit(X, y)
    assert grid.best_params_ == {"max_tests": 3}
    assert grid.best_estimator_.rule_list_.n_rules >= 1
    pipe = make_pipeline(FunctionTransformer(), RuleListClassifier(**FAST)).fit(X, y)
    assert pipe.score(X, y) > 0.8


def test_pickle_and_clone() -> None:
    X, y = _mux6()
    clf = RuleListClassifier(random_state=3).fit(X, y)
    back = pickle.loads(pickle.dumps(clf))  # our own object, never a user's file
    assert back.rule_list_.text() == clf.rule_list_.text()
    np.testing.assert_array_equal(back.predict(X), clf.predict(X))
    c = clone(clf)
    assert c.get_params() == clf.get_params() and not hasattr(c, "rule_list_")


def test_random_state_is_never_mutated() -> None:
    X, y = _mux6()
    gen = np.random.default_rng(7)
    state = gen.bit_generator.state
    a = RuleListClassifier(random_state=gen, **FAST).fit(X, y)
    assert gen.bit_generator.state == state  # the Generator was copied, not advanced
    b = RuleListClassifier(random_state=gen, **FAST).fit(X, y)
    assert a.rule_list_.text() == b.rule_list_.text()
    assert a.random_state is gen
    clf = RuleListClassifier(random_state=5, **FAST)
    clf.fit(X, y)
    assert clf.random_state == 5
    with pytest.raises(ValueError, match="random_state"):
        RuleListClassifier(random_state="x").fit(X, y)
