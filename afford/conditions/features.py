"""Feature languages: the vocabulary the outcome conditions' rules are written in (paper 2.1).

Every learned rule is a conjunction of tests over the features of a world's *declared*
:class:`FeatureLanguage` (the foraging world's is in ``afford/worlds/foraging/language.py``;
docs/worlds.md shows how to declare one). A feature matrix is float64 with

- booleans as 0.0 / 1.0 (never NaN),
- numeric values in the feature's unit, NaN when the thing it describes is missing,
- categorical values as integer codes in the order of the feature's ``categories``, NaN when
  missing.

Any comparison test on NaN is False, so ``size(x) <= 250`` implies that x exists.
*Relational* features (:class:`Relation`) are booleans derived from two categorical features of
the language, e.g. "the colour of the held object equals the colour of x"; the language computes
them, so a world only declares them.

*Relational tests* (:class:`Comparison`, issue 14) compare two features of the same kind inside
a rule, with no derived column: ``size(x) <= held_size(x)`` (numeric features of the same unit,
``<=`` / ``>``) or ``color(x) == held_color(x)`` (categorical features with the same categories,
``==`` / ``!=``). The language declares which pairs may be compared (``FeatureSpace.pairs``);
the rule learner proposes only those, and strict loading rejects any other pair.

:class:`FeatureSpace` also describes plain numeric matrices (generic mode of
:class:`afford.conditions.estimator.RuleListClassifier`), where columns are named ``x0, x1, ...`` and
categorical columns compare raw values.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

FeatureKind = Literal["bool", "num", "cat"]


@dataclass(frozen=True)
class Feature:
    """One feature of the language.

    ``template`` renders the feature in rule text (``"{name}(x)"`` -> ``size(x)``).
    ``categories`` (categorical features of the snapshot language) names the integer codes.
    """

    name: str
    kind: FeatureKind
    description: str = ""
    template: str = "{name}"
    categories: tuple[str, ...] | None = None
    unit: str = ""

    @property
    def label(self) -> str:
        return self.template.format(name=self.name)

    def encode(self, value: object) -> float:
        """Category name / bool / number -> the float stored in the feature matrix.

        Raises ``ValueError`` with a one-line message (the caller adds the key).
        """
        if self.kind == "bool":
            if isinstance(value, bool):
                return 1.0 if value else 0.0
            raise ValueError(f"expected true or false for boolean feature '{self.name}', "
                             f"got {value!r}")
        if self.kind == "cat" and self.categories is not None:
            if isinstance(value, str) and value in self.categories:
                return float(self.categories.index(value))
            raise ValueError(f"{value!r} is not a known {self.name}, expected one of "
                             f"{', '.join(self.categories)}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"expected a number for feature '{self.name}', got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"expected a finite number for feature '{self.name}', got {value!r}")
        return v

    def decode(self, code: float) -> bool | float | int | str:
        """The stored float -> the value written in structured YAML."""
        if self.kind == "bool":
            return bool(code >= 0.5)
        if self.kind == "cat" and self.categories is not None:
            return self.categories[int(code)]
        if float(code).is_integer() and abs(code) < 2**53:
            return int(code) if self.kind == "cat" else float(code)
        return float(code)

    def show(self, code: float) -> str:
        """The value as written in rule text."""
        if self.kind == "cat" and self.categories is not None:
            return self.categories[int(code)]
        if float(code).is_integer():
            return str(int(code))
        return f"{code:.6g}"


def comparable(a: Feature, b: Feature) -> str | None:
    """Why features ``a`` and ``b`` cannot be compared by a relational test (None: they can)."""
    if a.name == b.name:
        return f"a feature cannot be compared with itself ({a.name})"
    if a.kind == "bool" or b.kind == "bool" or a.kind != b.kind:
        return (f"expected two numeric or two categorical features, got {a.name} ({a.kind}) "
                f"and {b.name} ({b.kind})")
    if a.kind == "num" and a.unit != b.unit:
        return f"expected the same unit, got {a.name} ({a.unit or 'no unit'}) and " \
               f"{b.name} ({b.unit or 'no unit'})"
    if a.kind == "cat" and a.categories != b.categories:
        return f"expected the same categories, got {a.name} and {b.name}"
    return None


@dataclass(frozen=True)
class FeatureSpace:
    """An ordered set of features: column ``i`` of a feature matrix is ``features[i]``.

    ``pairs`` are the declared relational tests: ``(i, j)`` lets a rule compare column ``i``
    with column ``j`` (``x_i <= x_j``, ``x_i > x_j`` or ``==`` / ``!=``); the order of a pair is
    the order it is written in.
    """

    features: tuple[Feature, ...]
    name: str = "generic"
    pairs: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        names = [f.name for f in self.features]
        if len(set(names)) != len(names):
            raise ValueError(f"feature names must be unique, got {names}")
        seen: set[frozenset[int]] = set()
        for i, j in self.pairs:
            if not (0 <= i < len(names) and 0 <= j < len(names)):
                raise ValueError(f"relational pair ({i}, {j}): column out of range "
                                 f"0..{len(names) - 1}")
            why = comparable(self.features[i], self.features[j])
            if why:
                raise ValueError(f"relational pair {names[i]} / {names[j]}: {why}")
            if frozenset((i, j)) in seen:
                raise ValueError(f"relational pair {names[i]} / {names[j]} declared twice")
            seen.add(frozenset((i, j)))

    def pair(self, i: int, j: int) -> bool:
        """Is the relational test between columns ``i`` and ``j`` (in this order) declared?"""
        return (i, j) in self.pairs

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)

    @property
    def dim(self) -> int:
        return len(self.features)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(name) from None

    def __getitem__(self, i: int) -> Feature:
        return self.features[i]

    @staticmethod
    def generic(d: int, names: Sequence[str] | None = None,
                categorical: Sequence[int | str] | None = None,
                relations: Sequence[Sequence[int | str]] | None = None) -> FeatureSpace:
        """A space over a plain numeric matrix with ``d`` columns (RuleListClassifier).

        ``relations``: pairs of columns (indices or names) a rule may compare.
        """
        names = [f"x{i}" for i in range(d)] if names is None else [str(n) for n in names]
        if len(names) != d:
            raise ValueError(f"feature_names: expected {d} names (one per column), "
                             f"got {len(names)}")
        cat: set[int] = set()
        for c in categorical or ():
            if isinstance(c, str):
                if c not in names:
                    raise ValueError(f"categorical: unknown feature name {c!r}")
                cat.add(names.index(c))
            else:
                if not 0 <= int(c) < d:
                    raise ValueError(f"categorical: column index {c} out of range 0..{d - 1}")
                cat.add(int(c))
        pairs: list[tuple[int, int]] = []
        for pr in relations or ():
            if isinstance(pr, str) or len(pr) != 2:
                raise ValueError(f"relations: expected pairs of columns, got {pr!r}")
            ij = []
            for c in pr:
                if isinstance(c, str):
                    if c not in names:
                        raise ValueError(f"relations: unknown feature name {c!r}")
                    ij.append(names.index(c))
                elif isinstance(c, int | np.integer) and not isinstance(c, bool) \
                        and 0 <= int(c) < d:
                    ij.append(int(c))
                else:
                    raise ValueError(f"relations: column {c!r} is not an index in 0..{d - 1}")
            pairs.append((ij[0], ij[1]))
        return FeatureSpace(
            tuple(Feature(n, "cat" if i in cat else "num") for i, n in enumerate(names)),
            pairs=tuple(pairs),
        )


@dataclass(frozen=True)
class Relation:
    """A relational feature: the boolean ``left == right`` over two categorical features with the
    same categories; 0 when either is missing (NaN)."""

    name: str
    left: str
    right: str
    description: str = ""
    template: str = "{name}"


@dataclass(frozen=True)
class Comparison:
    """A declared relational test: rules may compare feature ``left`` with feature ``right``
    (same kind; numeric: same unit; categorical: same categories), written ``left op right``."""

    left: str
    right: str


class FeatureLanguage:
    """A world's declared feature language: base features computed by the world from one
    snapshot (``row``), followed by the relational features derived from them.

    ``space`` orders the columns of :meth:`featurize`: base features, then relations.
    ``comparisons`` declare the relational tests rules may use (no extra columns).
    """

    def __init__(self, name: str, features: Sequence[Feature],
                 row: Callable[[Any], Sequence[float]],
                 relations: Sequence[Relation] = (),
                 comparisons: Sequence[Comparison] = ()) -> None:
        base = FeatureSpace(tuple(features), name=name)
        pairs: list[tuple[int, int]] = []
        for r in relations:
            try:
                li, ri = base.index(r.left), base.index(r.right)
            except KeyError as e:
                raise ValueError(f"relation {r.name!r}: unknown feature {e.args[0]!r}") from None
            lf, rf = base[li], base[ri]
            if lf.kind != "cat" or rf.kind != "cat" or lf.categories != rf.categories:
                raise ValueError(f"relation {r.name!r}: expected two categorical features with "
                                 f"the same categories, got {lf.name} and {rf.name}")
            pairs.append((li, ri))
        extra = tuple(Feature(r.name, "bool", r.description or f"{r.left} == {r.right}",
                              r.template) for r in relations)
        allf = base.features + extra
        names = [f.name for f in allf]
        cpairs: list[tuple[int, int]] = []
        for c in comparisons:
            for side in (c.left, c.right):
                if side not in names:
                    raise ValueError(f"comparison {c.left} / {c.right}: unknown feature "
                                     f"{side!r}")
            cpairs.append((names.index(c.left), names.index(c.right)))
        self.name = name
        self.base = base
        self.relations = tuple(relations)
        self.comparisons = tuple(comparisons)
        self.space = FeatureSpace(allf, name=name, pairs=tuple(cpairs))
        self._row = row
        self._pairs = pairs

    @property
    def names(self) -> tuple[str, ...]:
        return self.space.names

    def row(self, snapshot: Any) -> Sequence[float]:
        """The base features of one snapshot as the world computes them (no relations)."""
        return self._row(snapshot)

    def featurize(self, snapshots: Sequence[Any]) -> np.ndarray:
        """Snapshots -> feature matrix of shape (n, space.dim), float64."""
        if len(snapshots) == 0:
            return np.zeros((0, self.space.dim), dtype=np.float64)
        X = np.array([self._row(s) for s in snapshots], dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.base.dim:
            raise ValueError(f"language {self.name!r}: the world's row() returned "
                             f"{X.shape[-1] if X.ndim else 0} values, expected {self.base.dim}")
        if not self._pairs:
            return X
        with np.errstate(invalid="ignore"):
            rel = [(X[:, li] == X[:, ri]).astype(np.float64) for li, ri in self._pairs]
        return np.column_stack([X, *rel])
