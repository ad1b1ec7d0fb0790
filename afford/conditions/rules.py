"""Rule lists: the hierarchical rule-based classifiers of the outcome conditions (paper 2.1).

A :class:`Test` compares one feature with a value: ``<=`` / ``>`` for numeric features, ``==`` /
``!=`` for categorical ones, and boolean tests rendered as ``visible(x)`` / ``!visible(x)``.
A *relational* test compares two features of the same kind that the feature language declares
comparable (``size(x) <= held_size(x)``, ``color(x) == held_color(x)``; features.py). Any test on
a missing value (NaN) is False. A :class:`Rule` is a conjunction of tests with a
label; a :class:`RuleList` is ordered, the first matching rule wins, and a default label covers
the rest::

    visible(x) & size(x) <= 249.6 & distance(x) <= 497 -> success
    holding(x) -> success
    otherwise -> failure

Structured form (``to_dict`` / ``from_dict``)::

    rules:
      - tests: [{feature: visible, op: "==", value: true}, {feature: size, op: "<=", value: 249.6}]
        label: success
      - tests: [{feature: size, op: "<=", other: held_size}]   # a relational test
        label: failure
    default: failure

``from_dict`` validates everything and raises :class:`RuleFormatError` (an AffordError) with a
one-line message naming the key and what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.conditions.features import FeatureSpace
from afford.errors import AffordError

#: Labels of the outcome conditions (paper 2.2: triple-valued).
CONDITION_LABELS: tuple[str, ...] = ("success", "failure", "undetermined")
UNDETERMINED = "undetermined"

NUMERIC_OPS: tuple[str, ...] = ("<=", ">")
CATEGORICAL_OPS: tuple[str, ...] = ("==", "!=")


class RuleFormatError(AffordError):
    """Structured rule data is malformed (unknown feature, bad operator, bad label, ...)."""

    def __init__(self, key: str, problem: str) -> None:
        self.key = key
        self.problem = problem
        super().__init__(f"key '{key}': {problem}" if key else problem)


def ops_for(kind: str) -> tuple[str, ...]:
    return NUMERIC_OPS if kind == "num" else CATEGORICAL_OPS


def compare(a: np.ndarray, op: str, b: np.ndarray | float) -> np.ndarray:
    """``a op b`` elementwise; False wherever either side is missing (NaN)."""
    with np.errstate(invalid="ignore"):
        if op == "<=":
            return a <= b
        if op == ">":
            return a > b
        if op == "==":
            return a == b
        return (a != b) & ~np.isnan(a) & ~np.isnan(b)


@dataclass(frozen=True)
class Test:
    """``feature op value`` over column ``f`` of the feature matrix; value is the encoded float.

    A relational test has ``other`` (a column) instead: ``feature op other``, value unused (0).
    """

    f: int
    op: str
    value: float
    other: int | None = None

    def mask(self, X: np.ndarray) -> np.ndarray:
        if self.other is not None:
            return compare(X[:, self.f], self.op, X[:, self.other])
        return compare(X[:, self.f], self.op, self.value)

    def holds(self, x: Sequence[float]) -> bool:
        """:meth:`mask` of one row given as Python floats (the same answer, NaN included)."""
        a = x[self.f]
        b = x[self.other] if self.other is not None else self.value
        if self.op == "<=":
            return a <= b
        if self.op == ">":
            return a > b
        if self.op == "==":
            return a == b
        return a != b and a == a and b == b  # NaN on either side: False, as compare()

    def text(self, space: FeatureSpace) -> str:
        feat = space[self.f]
        if self.other is not None:
            return f"{feat.label} {self.op} {space[self.other].label}"
        if feat.kind == "bool":
            positive = (self.value >= 0.5) == (self.op == "==")
            return feat.label if positive else "!" + feat.label
        return f"{feat.label} {self.op} {feat.show(self.value)}"

    def to_dict(self, space: FeatureSpace) -> dict[str, Any]:
        feat = space[self.f]
        if self.other is not None:
            return {"feature": feat.name, "op": self.op, "other": space[self.other].name}
        return {"feature": feat.name, "op": self.op, "value": feat.decode(self.value)}


def make_test(space: FeatureSpace, f: int, op: str, value: float,
              other: int | None = None) -> Test:
    """A test in canonical form (boolean tests always ``==`` 0/1); with ``other``, the
    relational test ``f op other``, which the space must declare."""
    feat = space[f]
    if op not in ops_for(feat.kind):
        raise ValueError(f"operator {op!r} not allowed for {feat.kind} feature {feat.name!r}")
    if other is not None:
        if not space.pair(f, other):
            raise ValueError(f"relational test {feat.name} {op} {space[other].name} is not "
                             f"declared by the feature language")
        return Test(f, op, 0.0, other)
    if feat.kind == "bool":
        positive = (value >= 0.5) == (op == "==")
        return Test(f, "==", 1.0 if positive else 0.0)
    return Test(f, op, float(value))


@dataclass(frozen=True)
class Rule:
    """A conjunction of tests -> label. An empty conjunction matches everything."""

    tests: tuple[Test, ...]
    label: Any

    def mask(self, X: np.ndarray) -> np.ndarray:
        m = np.ones(X.shape[0], dtype=bool)
        for t in self.tests:
            m &= t.mask(X)
        return m

    def text(self, space: FeatureSpace) -> str:
        cond = " & ".join(t.text(space) for t in self.tests) if self.tests else "true"
        return f"{cond} -> {self.label}"


@dataclass(frozen=True)
class RuleList:
    """Ordered rules, first match wins, ``default`` for snapshots no rule matches."""

    rules: tuple[Rule, ...]
    default: Any
    space: FeatureSpace = field(compare=False)

    # -- evaluation -------------------------------------------------------------------------
    def region_of_row(self, x: Sequence[float]) -> int:
        """:meth:`regions` of one row given as Python floats (``x.tolist()``): the index of
        its first matching rule. The online learner labels one snapshot per experience, where
        the vectorised path costs more in numpy calls than the comparisons themselves."""
        for i, r in enumerate(self.rules):
            if all(t.holds(x) for t in r.tests):
                return i
        return len(self.rules)

    def regions(self, X: np.ndarray) -> np.ndarray:
        """Index of the first matching rule per row (``len(rules)`` = the default)."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.space.dim:
            raise ValueError(f"expected a feature matrix of shape (n, {self.space.dim}), "
                             f"got {X.shape}")
        out = np.full(X.shape[0], len(self.rules), dtype=np.int64)
        free = np.ones(X.shape[0], dtype=bool)
        for i, r in enumerate(self.rules):
            m = r.mask(X) & free
            out[m] = i
            free &= ~m
        return out

    @property
    def region_labels(self) -> list[Any]:
        return [r.label for r in self.rules] + [self.default]

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Vectorised: the label of every row of the feature matrix."""
        labels = self.region_labels
        table = np.empty(len(labels), dtype=object)
        table[:] = labels
        out = table[self.regions(X)]
        if all(isinstance(v, str) for v in labels):
            return out.astype(str)
        if all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in labels):
            return out.astype(np.int64)
        return out

    # -- size -------------------------------------------------------------------------------
    @property
    def n_rules(self) -> int:
        return len(self.rules)

    @property
    def n_tests(self) -> int:
        return sum(len(r.tests) for r in self.rules)

    # -- text and structured forms ------------------------------------------------------------
    def lines(self) -> list[str]:
        return [r.text(self.space) for r in self.rules] + [f"otherwise -> {self.default}"]

    def text(self) -> str:
        return "\n".join(self.lines())

    def __str__(self) -> str:
        return self.text()

    def to_dict(self) -> dict[str, Any]:
        return {
            "rules": [
                {"tests": [t.to_dict(self.space) for t in r.tests], "label": _plain(r.label)}
                for r in self.rules
            ],
            "default": _plain(self.default),
        }

    @staticmethod
    def from_dict(d: Any, space: FeatureSpace,
                  labels: Sequence[Any] | None = CONDITION_LABELS, key: str = "") -> RuleList:
        """Validate structured data; ``labels`` = allowed labels (None: any str / int)."""
        pre = f"{key}." if key else ""
        if not isinstance(d, dict):
            raise RuleFormatError(key or "<top level>",
                                  f"expected a mapping with 'rules' and 'default', "
                                  f"got {type(d).__name__}")
        unknown = sorted(set(d) - {"rules", "default"})
        if unknown:
            raise RuleFormatError(f"{pre}{unknown[0]}",
                                  "unknown key, expected only 'rules' and 'default'")
        if "default" not in d:
            raise RuleFormatError(f"{pre}default", "missing key")
        raw_rules = d.get("rules", [])
        if raw_rules is None:
            raw_rules = []
        if not isinstance(raw_rules, list):
            raise RuleFormatError(f"{pre}rules",
                                  f"expected a list of rules, got {type(raw_rules).__name__}")
        rules = []
        for i, rd in enumerate(raw_rules):
            rk = f"{pre}rules[{i}]"
            if not isinstance(rd, dict):
                raise RuleFormatError(rk, f"expected a mapping with 'tests' and 'label', "
                                          f"got {type(rd).__name__}")
            extra = sorted(set(rd) - {"tests", "label"})
            if extra:
                raise RuleFormatError(f"{rk}.{extra[0]}",
                                      "unknown key, expected only 'tests' and 'label'")
            if "label" not in rd:
                raise RuleFormatError(f"{rk}.label", "missing key")
            tests_raw = rd.get("tests", [])
            if tests_raw is None:
                tests_raw = []
            if not isinstance(tests_raw, list):
                raise RuleFormatError(f"{rk}.tests",
                                      f"expected a list of tests, got {type(tests_raw).__name__}")
            tests = tuple(_test_from_dict(td, space, f"{rk}.tests[{j}]")
                          for j, td in enumerate(tests_raw))
            rules.append(Rule(tests, _check_label(rd["label"], labels, f"{rk}.label")))
        default = _check_label(d["default"], labels, f"{pre}default")
        return RuleList(tuple(rules), default, space)


def _plain(v: Any) -> Any:
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.str_):
        return str(v)
    return v


def _check_label(v: Any, labels: Sequence[Any] | None, key: str) -> Any:
    if labels is not None:
        if v not in labels or isinstance(v, bool):
            raise RuleFormatError(key, f"bad label: expected one of "
                                       f"{', '.join(map(str, labels))}, got {v!r}")
        return v
    if isinstance(v, bool) or not isinstance(v, str | int | float):
        raise RuleFormatError(key, f"bad label: expected a string or number, got {v!r}")
    return v


def _test_from_dict(td: Any, space: FeatureSpace, key: str) -> Test:
    if not isinstance(td, dict):
        raise RuleFormatError(key, f"expected a mapping with feature, op, value, "
                                   f"got {type(td).__name__}")
    relational = "other" in td
    allowed_keys = {"feature", "op", "other"} if relational else {"feature", "op", "value"}
    extra = sorted(set(td) - allowed_keys)
    if extra:
        if relational and extra[0] == "value":
            raise RuleFormatError(f"{key}.value", "a relational test (with 'other') takes no "
                                                  "value")
        raise RuleFormatError(f"{key}.{extra[0]}",
                              "unknown key, expected only feature, op, value (or feature, op, "
                              "other for a relational test)")
    for k in sorted(allowed_keys):
        if k not in td:
            raise RuleFormatError(f"{key}.{k}", "missing key")
    name = td["feature"]
    try:
        f = space.index(str(name))
    except KeyError:
        raise RuleFormatError(f"{key}.feature", f"unknown feature {name!r}, expected one of "
                                                f"{', '.join(space.names)}") from None
    feat = space[f]
    op = td["op"]
    allowed = ops_for(feat.kind)
    if op not in allowed:
        raise RuleFormatError(f"{key}.op", f"bad operator {op!r} for {feat.kind} feature "
                                           f"'{feat.name}', expected one of {', '.join(allowed)}")
    if relational:
        oname = td["other"]
        try:
            g = space.index(str(oname)) if isinstance(oname, str) else -1
        except KeyError:
            g = -1
        if g < 0:
            raise RuleFormatError(f"{key}.other", f"unknown feature {oname!r}, expected one of "
                                                  f"{', '.join(space.names)}")
        if not space.pair(f, g):
            declared = ", ".join(f"{space[i].name} / {space[j].name}" for i, j in space.pairs)
            raise RuleFormatError(f"{key}.other", f"relational test {feat.name} {op} "
                                                  f"{space[g].name} is not declared by the "
                                                  f"feature language (declared: "
                                                  f"{declared or 'none'})")
        return make_test(space, f, op, 0.0, g)
    try:
        value = feat.encode(td["value"])
    except ValueError as e:
        raise RuleFormatError(f"{key}.value", str(e)) from None
    if math.isnan(value):
        raise RuleFormatError(f"{key}.value", "expected a number, got NaN")
    return make_test(space, f, op, value)
