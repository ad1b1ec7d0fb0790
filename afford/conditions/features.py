"""The feature language of the outcome conditions, declared in one place (paper 2.1, Table 1).

Every learned rule is a conjunction of tests over these features. Object features are about the
*closest visible object* ``x = snapshot.visible[0]`` and about the held object; scene features
summarise the snapshot. The feature matrix produced by :func:`featurize` is float64 with

- booleans as 0.0 / 1.0 (never NaN),
- numeric values in mm / rad / counts, NaN when the object is missing,
- categorical values as integer codes in the order of :data:`afford.types.COLORS` /
  :data:`afford.types.SHAPES`, NaN when the object is missing.

Any comparison test on NaN is False, so ``size(x) <= 250`` implies ``visible(x)``.

:class:`FeatureSpace` also describes plain numeric matrices (generic mode of
:class:`afford.conditions.ga.RuleListClassifier`), where columns are named ``x0, x1, ...`` and
categorical columns compare raw values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from afford.types import COLORS, SHAPES, Snapshot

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


@dataclass(frozen=True)
class FeatureSpace:
    """An ordered set of features: column ``i`` of a feature matrix is ``features[i]``."""

    features: tuple[Feature, ...]
    name: str = "generic"

    def __post_init__(self) -> None:
        names = [f.name for f in self.features]
        if len(set(names)) != len(names):
            raise ValueError(f"feature names must be unique, got {names}")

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
                categorical: Sequence[int | str] | None = None) -> FeatureSpace:
        """A space over a plain numeric matrix with ``d`` columns (RuleListClassifier)."""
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
        return FeatureSpace(
            tuple(Feature(n, "cat" if i in cat else "num") for i, n in enumerate(names))
        )


# The snapshot feature language. Order = columns of featurize().
SNAPSHOT_FEATURES: tuple[Feature, ...] = (
    Feature("visible", "bool", "an object is in view (x exists)", "{name}(x)"),
    Feature("size", "num", "size of x, mm", "{name}(x)"),
    Feature("distance", "num", "distance from the gripper point to x's nearest surface, mm",
            "{name}(x)"),
    Feature("bearing", "num", "bearing of x relative to the heading, rad", "{name}(x)"),
    Feature("color", "cat", "colour of x", "{name}(x)", COLORS),
    Feature("shape", "cat", "shape of x", "{name}(x)", SHAPES),
    Feature("holding", "bool", "the gripper holds an object", "{name}(x)"),
    Feature("held_size", "num", "size of the held object, mm", "{name}(x)"),
    Feature("held_color", "cat", "colour of the held object", "{name}(x)", COLORS),
    Feature("held_shape", "cat", "shape of the held object", "{name}(x)", SHAPES),
    Feature("n_visible", "num", "number of visible objects"),
    Feature("min_sonar", "num", "nearest sonar range, mm"),
)
SNAPSHOT_SPACE = FeatureSpace(SNAPSHOT_FEATURES, name="snapshot")
FEATURE_NAMES: tuple[str, ...] = SNAPSHOT_SPACE.names

_COLOR_CODE = {c: float(i) for i, c in enumerate(COLORS)}
_SHAPE_CODE = {s: float(i) for i, s in enumerate(SHAPES)}
_NAN = float("nan")


def _code(table: dict[str, float], value: str) -> float:
    # An unknown category (not in afford.types) is treated as missing rather than crashing.
    return table.get(value, _NAN)


def featurize_one(s: Snapshot) -> list[float]:
    """One snapshot -> one row of the feature matrix (column order of SNAPSHOT_FEATURES)."""
    x = s.visible[0] if s.visible else None
    h = s.held if s.holding else None
    return [
        1.0 if x is not None else 0.0,
        x.size if x is not None else _NAN,
        x.distance if x is not None else _NAN,
        x.bearing if x is not None else _NAN,
        _code(_COLOR_CODE, x.color) if x is not None else _NAN,
        _code(_SHAPE_CODE, x.shape) if x is not None else _NAN,
        1.0 if s.holding else 0.0,
        h.size if h is not None else _NAN,
        _code(_COLOR_CODE, h.color) if h is not None else _NAN,
        _code(_SHAPE_CODE, h.shape) if h is not None else _NAN,
        float(len(s.visible)),
        min(s.sonar) if s.sonar else _NAN,
    ]


def featurize(snapshots: Sequence[Snapshot]) -> np.ndarray:
    """Snapshots -> feature matrix of shape (n, len(SNAPSHOT_FEATURES)), float64."""
    if len(snapshots) == 0:
        return np.zeros((0, SNAPSHOT_SPACE.dim), dtype=np.float64)
    return np.array([featurize_one(s) for s in snapshots], dtype=np.float64)
