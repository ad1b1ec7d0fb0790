"""The feature language: featurize() columns, codes, NaN for missing, NaN tests are False."""

from __future__ import annotations

import math

import numpy as np

from afford.conditions.rules import Rule, RuleList, make_test
from afford.worlds.foraging.language import FEATURE_NAMES, SNAPSHOT_SPACE, featurize, featurize_one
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


def _lang_with_comparisons():  # type: ignore[no-untyped-def]
    from afford.conditions.features import Comparison, Feature, FeatureLanguage

    feats = (Feature("size", "num", unit="mm", template="{name}(x)"),
             Feature("held_size", "num", unit="mm"),
             Feature("color", "cat", categories=("red", "blue"), template="{name}(x)"),
             Feature("held_color", "cat", categories=("red", "blue")),
             Feature("bearing", "num", unit="rad"))
    return FeatureLanguage("t", feats, lambda s: s,
                           comparisons=(Comparison("size", "held_size"),
                                        Comparison("held_color", "color")))


def test_declared_comparisons_and_their_rule_text() -> None:
    import pytest

    from afford.conditions.features import Comparison, Feature, FeatureLanguage
    from afford.conditions.rules import RuleFormatError

    lang = _lang_with_comparisons()
    space = lang.space
    assert space.pairs == ((0, 1), (3, 2))
    t = make_test(space, 0, "<=", 0.0, other=1)
    u = make_test(space, 3, "==", 0.0, other=2)
    rl = RuleList((Rule((t, u), "success"),), "failure", space)
    assert rl.lines()[0] == "size(x) <= held_size & held_color == color(x) -> success"
    X = np.array([[100, 200, 0, 0, 0], [300, 200, 0, 0, 0], [100, 200, 1, 0, 0],
                  [100, math.nan, 0, 0, 0]], dtype=float)
    assert rl.predict(X).tolist() == ["success", "failure", "failure", "failure"]
    d = rl.to_dict()
    assert d["rules"][0]["tests"][0] == {"feature": "size", "op": "<=", "other": "held_size"}
    assert RuleList.from_dict(d, space).text() == rl.text()
    bad = [({"feature": "size", "op": "<=", "other": "bearing"}, "not declared"),
           ({"feature": "size", "op": "<=", "other": "nope"}, "unknown feature 'nope'"),
           ({"feature": "size", "op": "==", "other": "held_size"}, "bad operator"),
           ({"feature": "size", "op": "<=", "other": "held_size", "value": 3}, "takes no value"),
           ({"feature": "held_size", "op": "<=", "other": "size"}, "not declared")]
    for td, msg in bad:
        with pytest.raises(RuleFormatError, match=msg):
            RuleList.from_dict({"rules": [{"tests": [td], "label": "success"}],
                                "default": "failure"}, space)
    with pytest.raises(ValueError, match="same unit"):
        FeatureLanguage("t", lang.base.features, lambda s: s,
                        comparisons=(Comparison("size", "bearing"),))
    with pytest.raises(ValueError, match="unknown feature"):
        FeatureLanguage("t", lang.base.features, lambda s: s,
                        comparisons=(Comparison("size", "width"),))
    with pytest.raises(ValueError, match="numeric or two categorical"):
        FeatureLanguage("t", lang.base.features, lambda s: s,
                        comparisons=(Comparison("size", "color"),))
    with pytest.raises(ValueError, match="declared twice"):
        FeatureLanguage("t", (Feature("a", "num"), Feature("b", "num")), lambda s: s,
                        comparisons=(Comparison("a", "b"), Comparison("b", "a")))


def test_a_relation_of_the_language_is_learned() -> None:
    """Synthetic snapshot features: the outcome is 'x is no larger than the held object'."""
    from afford.conditions.ga import evolve
    from afford.conditions.gaconfig import GAConfig

    lang = _lang_with_comparisons()
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(100, 400, 800), rng.uniform(100, 400, 800),
                         rng.integers(0, 2, 800), rng.integers(0, 2, 800),
                         rng.uniform(-1, 1, 800)]).astype(float)
    y = np.where(X[:, 0] <= X[:, 1], "success", "failure")
    cfg = GAConfig(islands=2, beam=8, rule_crossover=0.5, significance=2.0)
    rl = evolve(X, y.tolist(), cfg, np.random.default_rng(0), space=lang.space, tau=0.9,
                classes=["success", "failure"]).rule_list
    assert rl.lines() in (["size(x) <= held_size -> success", "otherwise -> failure"],
                          ["size(x) > held_size -> failure", "otherwise -> success"])


def test_foraging_declares_comparisons_x_against_the_held_object() -> None:
    import pytest

    from afford.conditions.rules import RuleFormatError

    assert SNAPSHOT_SPACE.pairs == ((col("color"), col("held_color")),
                                    (col("size"), col("held_size")))
    d = {"rules": [{"tests": [{"feature": "color", "op": "==", "other": "held_color"}],
                    "label": "success"}], "default": "failure"}
    rl = RuleList.from_dict(d, SNAPSHOT_SPACE)
    assert rl.lines()[0] == "color(x) == held_color(x) -> success"
    red_on_red = snap((obj(200, 300, color="red"),),
                      held=HeldObject(id=2, color="red", shape="circle", size=150.0))
    red_on_blue = snap((obj(200, 300, color="red"),),
                       held=HeldObject(id=2, color="blue", shape="circle", size=150.0))
    assert rl.predict(featurize([red_on_red, red_on_blue, snap()])).tolist() == \
        ["success", "failure", "failure"]
    d["rules"][0]["tests"][0]["other"] = "held_shape"
    with pytest.raises(RuleFormatError, match="not declared by the feature language"):
        RuleList.from_dict(d, SNAPSHOT_SPACE)
