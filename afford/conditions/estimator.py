"""``RuleListClassifier``: the rule-list GA as a scikit-learn estimator over a numeric matrix.

It keeps scikit-learn's estimator contract without depending on scikit-learn (an optional
extra, ``pip install afford[sklearn]``): every parameter is an explicit keyword of ``__init__``
stored unchanged, ``get_params`` / ``set_params`` / ``clone`` work, ``fit`` returns ``self``
and sets the fitted attributes ``classes_``, ``n_features_in_``, ``rule_list_``, ``fitness_``,
``n_generations_`` (of the last fit), ``max_rules_`` / ``max_tests_`` (the sizes it grew to); input is validated with scikit-learn's error messages; ``random_state``
(an int, None or a ``numpy.random.Generator``) is never mutated: a Generator is copied, so every
``fit`` with the same object gives the same rules. With scikit-learn installed the estimator
passes ``sklearn.utils.estimator_checks.check_estimator`` (tests/test_sklearn.py) and works in
``cross_val_score``, ``GridSearchCV`` and pipelines.

NaN in ``X`` means "missing" (every test on it is False), so NaN is accepted; infinity is not.
With ``tau > 0.5`` a prediction can also be ``"undetermined"`` (paper 2.2), which is not one of
``classes_``; the default ``tau = 0.5`` predicts only classes.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from afford.conditions.features import FeatureSpace
from afford.conditions.ga import evolve
from afford.conditions.gaconfig import GAConfig
from afford.conditions.rules import UNDETERMINED

_GA_PARAMS = tuple(GAConfig.model_fields)


#: growth rounds of a default fit: the 20-bit multiplexer needs one (16 rules of 5 tests, from
#: max_rules 10 / max_tests 4; bench/grow.py), a second leaves room for harder problems
GROW_ROUNDS = 2
MAX_GROW_ROUNDS = 10


def _saturated(rl: Any, config: GAConfig) -> bool:
    """Does the rule list fill ``max_rules`` or one of its rules ``max_tests``?"""
    return rl.n_rules >= config.max_rules or \
        any(len(r.tests) >= config.max_tests for r in rl.rules)


def _grown(config: GAConfig) -> GAConfig | None:
    """Twice the rules and one more test per rule (GAConfig's bounds); None at the bounds."""
    hi_rules = GAConfig.model_fields["max_rules"].metadata
    hi_tests = GAConfig.model_fields["max_tests"].metadata
    top_rules = min(m.le for m in hi_rules if hasattr(m, "le"))
    top_tests = min(m.le for m in hi_tests if hasattr(m, "le"))
    rules = min(top_rules, 2 * config.max_rules)
    tests = min(top_tests, config.max_tests + 1)
    if (rules, tests) == (config.max_rules, config.max_tests):
        return None
    return config.model_copy(update={"max_rules": rules, "max_tests": tests})


class NotFittedError(ValueError, AttributeError):
    """predict / score before fit (scikit-learn's NotFittedError is raised when it is installed)."""


def _not_fitted() -> Exception:
    msg = ("This RuleListClassifier instance is not fitted yet. Call 'fit' with appropriate "
           "arguments before using this estimator.")
    try:
        from sklearn.exceptions import NotFittedError as SkNotFitted
    except ImportError:
        return NotFittedError(msg)
    return SkNotFitted(msg)


def _data_conversion_warning() -> type[Warning]:
    try:
        from sklearn.exceptions import DataConversionWarning
    except ImportError:
        return UserWarning
    return DataConversionWarning


def _check_X(X: Any) -> np.ndarray:
    if X is None:
        raise ValueError("Expected 2D array, got None")
    if hasattr(X, "tocsr") or hasattr(X, "toarray"):
        raise TypeError("RuleListClassifier: sparse input is not supported; pass a dense "
                        "matrix (X.toarray())")
    arr = np.asarray(X)
    if np.iscomplexobj(arr):
        raise ValueError("Complex data not supported")
    try:
        arr = np.asarray(arr, dtype=np.float64)
    except TypeError as e:
        raise TypeError(f"X: expected a numeric matrix ({e})") from None
    except ValueError as e:
        raise ValueError(f"X: expected a numeric matrix ({e})") from None
    if arr.ndim != 2:
        raise ValueError(f"Expected 2D array, got {arr.ndim}D array instead. Reshape your data "
                         f"with array.reshape(-1, 1) if it has a single feature or "
                         f"array.reshape(1, -1) if it contains a single sample.")
    if arr.shape[0] == 0:
        raise ValueError(f"Found array with 0 sample(s) (shape={arr.shape}) while a minimum of "
                         f"1 is required.")
    if arr.shape[1] == 0:
        raise ValueError(f"Found array with 0 feature(s) (shape={arr.shape}) while a minimum of "
                         f"1 is required.")
    if np.isinf(arr).any():
        raise ValueError("Input X contains infinity or a value too large for dtype('float64').")
    return arr


def _check_y(y: Any, n: int) -> np.ndarray:
    if y is None:
        raise ValueError("RuleListClassifier requires y to be passed, but the target y is None")
    arr = np.asarray(y)
    if arr.ndim == 2 and arr.shape[1] == 1:
        warnings.warn("A column-vector y was passed when a 1d array was expected. Please change "
                      "the shape of y to (n_samples,), for example using ravel().",
                      _data_conversion_warning(), stacklevel=3)
        arr = arr.ravel()
    if arr.ndim != 1:
        raise ValueError(f"y should be a 1d array, got an array of shape {arr.shape} instead.")
    if arr.shape[0] != n:
        raise ValueError(f"Found input variables with inconsistent numbers of samples: "
                         f"[{n}, {arr.shape[0]}]")
    if arr.dtype.kind == "f":
        if not np.isfinite(arr).all():
            raise ValueError("Input y contains NaN or infinity.")
        if np.any(arr != np.round(arr)):
            raise ValueError("Unknown label type: continuous. Maybe you are trying to fit a "
                             "classifier, which expects discrete classes on a regression "
                             "target with continuous values.")
    elif arr.dtype.kind not in "iubUSO":
        raise ValueError(f"Unknown label type: y of dtype {arr.dtype}")
    return arr


class RuleListClassifier:
    """An ordered rule list learned by the GA of afford.conditions.ga (paper 2.1).

    Parameters are the :class:`~afford.conditions.gaconfig.GAConfig` fields (same bounds; see
    configs/conditions.yaml for what each does). The defaults are GAConfig's, the search of
    issue 14 (configs/conditions.yaml sets the same; tests/test_ga.py keeps the three equal).
    Further parameters:

    - ``tau``: purity threshold (paper 2.2); 0.5 = no undetermined label,
    - ``relations``: pairs of columns (indices, or names given to ``fit``) a rule may compare
      (``x0 <= x3``; relational tests, features.py); None = none,
    - ``grow``: the rule learner sizes itself: up to ``grow`` times, a fit whose rule list
      fills ``max_rules`` or a rule's ``max_tests`` while training samples are still
      misclassified is repeated with twice the rules and one more test per rule (within
      GAConfig's bounds), and the larger list is kept if its fitness is higher. The budget is a
      number of fits, not seconds, so that the same ``random_state`` gives the same rules on
      any machine; 0 = never grow,
    - ``random_state``: int seed, None (fresh entropy) or a ``numpy.random.Generator`` (copied,
      never advanced).

    ``fit(X, y, feature_names=None, categorical=None)``: ``categorical`` columns (indices or
    names) are compared with ``==`` / ``!=`` instead of thresholds.
    """

    _estimator_type = "classifier"

    def __init__(self, *, population: int = 60, generations: int = 120, patience: int = 30,
                 tournament: int = 3, elite: int = 2, crossover: float = 0.6,
                 random_share: float = 0.1, max_rules: int = 10, max_tests: int = 4,
                 init_rules: int = 3, rule_penalty: float = 0.01, test_penalty: float = 0.002,
                 refine_every: int = 10, islands: int = 2, migrate_every: int = 10,
                 beam: int = 8, significance: float = 1.5, rule_crossover: float = 0.5,
                 tau: float = 0.5,
                 relations: Sequence[Sequence[int | str]] | None = None,
                 grow: int = GROW_ROUNDS,
                 random_state: int | np.random.Generator | None = 0) -> None:
        self.population = population
        self.generations = generations
        self.patience = patience
        self.tournament = tournament
        self.elite = elite
        self.crossover = crossover
        self.random_share = random_share
        self.max_rules = max_rules
        self.max_tests = max_tests
        self.init_rules = init_rules
        self.rule_penalty = rule_penalty
        self.test_penalty = test_penalty
        self.refine_every = refine_every
        self.islands = islands
        self.migrate_every = migrate_every
        self.beam = beam
        self.significance = significance
        self.rule_crossover = rule_crossover
        self.tau = tau
        self.relations = relations
        self.grow = grow
        self.random_state = random_state

    # -- parameters ----------------------------------------------------------------------------
    @classmethod
    def _get_param_names(cls) -> list[str]:
        return [*_GA_PARAMS, "tau", "relations", "grow", "random_state"]

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self._get_param_names()}

    def set_params(self, **params: Any) -> RuleListClassifier:
        names = self._get_param_names()
        for k, v in params.items():
            if k not in names:
                raise ValueError(f"Invalid parameter {k!r} for estimator RuleListClassifier. "
                                 f"Valid parameters are: {', '.join(names)}.")
            setattr(self, k, v)
        return self

    def __sklearn_tags__(self) -> Any:
        from sklearn.utils import ClassifierTags, InputTags, Tags, TargetTags

        return Tags(estimator_type="classifier", target_tags=TargetTags(required=True),
                    classifier_tags=ClassifierTags(), input_tags=InputTags(allow_nan=True))

    def __repr__(self) -> str:
        init = type(self)().get_params()
        changed = [f"{k}={v!r}" for k, v in self.get_params().items()
                   if not (v is init[k] or (type(v) is type(init[k]) and v == init[k]))]
        return f"RuleListClassifier({', '.join(changed)})"

    def _config(self) -> GAConfig:
        return GAConfig(**{k: getattr(self, k) for k in _GA_PARAMS})

    def _rng(self) -> np.random.Generator:
        rs = self.random_state
        if isinstance(rs, np.random.Generator):
            return copy.deepcopy(rs)  # never advance the caller's generator
        if rs is None or (isinstance(rs, int | np.integer) and not isinstance(rs, bool)):
            return np.random.default_rng(rs)
        raise ValueError(f"random_state: expected an int, None or a numpy.random.Generator, "
                         f"got {rs!r}")

    # -- fit / predict -------------------------------------------------------------------------
    def fit(self, X: Any, y: Any, feature_names: Sequence[str] | None = None,
            categorical: Sequence[int | str] | None = None) -> RuleListClassifier:
        Xa = _check_X(X)
        ya = _check_y(y, Xa.shape[0])
        if not 0.5 <= float(self.tau) <= 1.0:
            raise ValueError(f"tau: expected a purity threshold in [0.5, 1], got {self.tau}")
        config = self._config()  # a one-line ValueError naming the bad parameter
        rng = self._rng()
        space = FeatureSpace.generic(Xa.shape[1], feature_names, categorical, self.relations)
        classes = np.unique(ya)
        grow = self.grow
        if isinstance(grow, bool) or not isinstance(grow, int | np.integer) \
                or not 0 <= grow <= MAX_GROW_ROUNDS:
            raise ValueError(f"grow: expected an int in [0, {MAX_GROW_ROUNDS}], got {grow!r}")
        ys = ya.tolist()

        def fit_once(cfg: GAConfig) -> Any:
            return evolve(Xa, ys, cfg, rng, space=space, tau=float(self.tau),
                          classes=classes.tolist(), undetermined_label=UNDETERMINED)

        res = fit_once(config)
        rounds = 0
        while rounds < int(grow) and _saturated(res.rule_list, config) \
                and np.any(res.rule_list.predict(Xa).astype(object) != ya.astype(object)):
            bigger = _grown(config)
            if bigger is None:
                break
            rounds += 1
            grown = fit_once(bigger)
            if grown.fitness <= res.fitness + 1e-12:
                break
            res, config = grown, bigger
        self.classes_ = classes
        self.n_features_in_ = Xa.shape[1]
        self.rule_list_ = res.rule_list
        self.fitness_ = res.fitness
        self.n_generations_ = res.generations
        self.max_rules_ = config.max_rules
        self.max_tests_ = config.max_tests
        return self

    def predict(self, X: Any) -> np.ndarray:
        if not hasattr(self, "rule_list_"):
            raise _not_fitted()
        Xa = _check_X(X)
        if Xa.shape[1] != self.n_features_in_:
            raise ValueError(f"X has {Xa.shape[1]} features, but RuleListClassifier is "
                             f"expecting {self.n_features_in_} features as input.")
        labels = self.rule_list_.region_labels
        regions = self.rule_list_.regions(Xa)
        classes = self.classes_.tolist()
        if all(lab in classes and lab != UNDETERMINED for lab in labels) or \
                UNDETERMINED in classes:
            index = np.array([classes.index(lab) for lab in labels], dtype=np.int64)
            return self.classes_[index[regions]]
        table = np.empty(len(labels), dtype=object)
        table[:] = labels
        return table[regions]

    def score(self, X: Any, y: Any, sample_weight: Any = None) -> float:
        """Mean accuracy (an undetermined prediction counts as wrong)."""
        pred = self.predict(X)
        ya = np.asarray(y).ravel()
        ok = (pred.astype(object) == ya.astype(object)).astype(np.float64)
        if sample_weight is not None:
            return float(np.average(ok, weights=np.asarray(sample_weight, dtype=np.float64)))
        return float(ok.mean()) if ok.size else 0.0
