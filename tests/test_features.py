"""The feature language: featurize() columns, codes, NaN for missing, NaN tests are False."""

from __future__ import annotations

import math

import numpy as np

from afford.worlds.foraging.language import FEATURE_NAMES, SNAPSHOT_SPACE, featurize, featurize_one
from afford.conditions.rules import Rule, RuleList, make_test
from afford.worlds.foraging.types import COLORS, SHAPES, HeldObject, Pose, SeenObject, Snapshot


def snap(visible: tuple[SeenObject, ...] = (), held: HeldObject | None = None,
         sonar: tuple[float, ...] = (900.0, 300.0, 1200.0)) -> Snapshot:
    return Snapshot(t=0.0, pose=Pose(0.0, 0.0, 0.0), sonar=sonar, holding=held is not None,
                    held=held, visible=visible)


def obj(size: float, distance: float, color: str = "blue", shape: str = "square",
        bearing: float = 0.1) -> SeenObject:
    return SeenObject(id=1, color=color, shape=shape, size=size, distance=distance,
                      bearing=bearing)


def col(name: str) -> int:
    return FEATURE_NAMES.index(name)


def test_feature_language_is_declared_once() -> None:
    assert FEATURE_NAMES == ("visible", "size", "distance", "bearing", "color", "shape",
                             "holding", "held_size", "held_color", "held_shape", "n_visible",
                             "min_sonar")
    kinds = {f.name: f.kind for f in SNAPSHOT_SPACE.features}
    assert kinds["visible"] == kinds["holding"] == "bool"
    assert kinds["color"] == kinds["held_shape"] == "cat"
    assert kinds["size"] == kinds["min_sonar"] == "num"
    assert SNAPSHOT_SPACE[col("size")].label == "size(x)"
    assert SNAPSHOT_SPACE[col("n_visible")].label == "n_visible"


def test_closest_object_and_held_object_columns() -> None:
    s = snap(visible=(obj(200.0, 300.0, "green", "triangle", -0.5), obj(350.0, 900.0, "red")),
             held=HeldObject(id=7, color="yellow", shape="circle", size=120.0))
    row = featurize([s])[0]
    assert row.dtype == np.float64 and row.shape == (len(FEATURE_NAMES),)
    assert row[col("visible")] == 1.0
    assert row[col("size")] == 200.0
    assert row[col("distance")] == 300.0
    assert row[col("bearing")] == -0.5
    assert row[col("color")] == COLORS.index("green")
    assert row[col("shape")] == SHAPES.index("triangle")
    assert row[col("holding")] == 1.0
    assert row[col("held_size")] == 120.0
    assert row[col("held_color")] == COLORS.index("yellow")
    assert row[col("held_shape")] == SHAPES.index("circle")
    assert row[col("n_visible")] == 2.0
    assert row[col("min_sonar")] == 300.0


def test_missing_values_are_nan() -> None:
    row = featurize_one(snap(sonar=()))
    assert row[col("visible")] == 0.0 and row[col("holding")] == 0.0
    assert row[col("n_visible")] == 0.0
    for name in ("size", "distance", "bearing", "color", "shape", "held_size", "held_color",
                 "held_shape", "min_sonar"):
        assert math.isnan(row[col(name)]), name


def test_tests_on_nan_are_false() -> None:
    X = featurize([snap(), snap(visible=(obj(200.0, 300.0, "red"),)),
                   snap(visible=(obj(200.0, 300.0, "blue"),))])
    red = float(COLORS.index("red"))
    for t, expected in [
        (make_test(SNAPSHOT_SPACE, col("size"), "<=", 250.0), [False, True, True]),
        (make_test(SNAPSHOT_SPACE, col("size"), ">", 0.0), [False, True, True]),
        (make_test(SNAPSHOT_SPACE, col("color"), "==", red), [False, True, False]),
        (make_test(SNAPSHOT_SPACE, col("color"), "!=", red), [False, False, True]),
        (make_test(SNAPSHOT_SPACE, col("visible"), "==", 0.0), [True, False, False]),
    ]:
        assert t.mask(X).tolist() == expected, t
    rl = RuleList((Rule((make_test(SNAPSHOT_SPACE, col("size"), "<=", 250.0),), "success"),),
                  "failure", SNAPSHOT_SPACE)
    assert rl.predict(X).tolist() == ["failure", "success", "success"]


def test_empty_input_has_the_right_shape() -> None:
    assert featurize([]).shape == (0, len(FEATURE_NAMES))
