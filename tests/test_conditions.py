"""Rule text / structured forms, learned conditions, internal-state strings, conditions.yaml."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from afford.conditions.gaconfig import GAConfig
from afford.conditions.learn import (
    Condition,
    Conditions,
    ConditionsConfig,
    ConditionsFileError,
    Scores,
    condition_names,
    learn_conditions,
)
from afford.conditions.rules import RuleFormatError, RuleList
from afford.errors import AffordError
from afford.learn_conditions import load_conditions, run_learn_conditions, save_conditions
from afford.types import Experience
from afford.worlds.foraging import KIND  # noqa: E402
from afford.worlds.foraging.language import FEATURE_NAMES, SNAPSHOT_SPACE, featurize
from afford.worlds.foraging.types import HeldObject, Pose, SeenObject, Snapshot

# --------------------------------------------------------------------------- helpers

PICK_PRE = {
    "rules": [
        {"tests": [{"feature": "visible", "op": "==", "value": True},
                   {"feature": "size", "op": "<=", "value": 249.6},
                   {"feature": "distance", "op": "<=", "value": 497.0}], "label": "success"},
        {"tests": [{"feature": "holding", "op": "==", "value": True}], "label": "success"},
    ],
    "default": "failure",
}

CONDITION_NAMES = condition_names(KIND.skills)


def visible_rl(yes: str, no: str) -> dict:
    return {"rules": [{"tests": [{"feature": "visible", "op": "==", "value": True}],
                       "label": yes}], "default": no}


TABLE1 = {  # paper Table 1 (find.pre undetermined where nothing is visible, paper 2.2)
    "find.pre": visible_rl("success", "undetermined"),
    "find.ind": visible_rl("success", "failure"),
    "goto.pre": visible_rl("success", "failure"),
    "goto.ind": visible_rl("success", "failure"),
    "pick.pre": PICK_PRE,
    "pick.ind": {"rules": [{"tests": [{"feature": "holding", "op": "==", "value": True}],
                            "label": "success"}], "default": "failure"},
    "drop.pre": {"rules": [], "default": "success"},
    "drop.ind": {"rules": [], "default": "success"},
}


def table1() -> Conditions:
    empty = Scores(0, None, 0.0, 0.0)
    return Conditions({n: Condition(n, RuleList.from_dict(TABLE1[n], SNAPSHOT_SPACE), empty, empty)
                       for n in CONDITION_NAMES}, KIND.skills, KIND.language, KIND.name, seed=0)


def snap(visible: tuple[SeenObject, ...] = (), held: HeldObject | None = None) -> Snapshot:
    return Snapshot(t=0.0, pose=Pose(0.0, 0.0, 0.0), sonar=(1000.0,) * 8,
                    holding=held is not None, held=held, visible=visible)


def obj(size: float, distance: float, color: str = "red") -> SeenObject:
    return SeenObject(id=1, color=color, shape="circle", size=size, distance=distance,
                      bearing=0.0)


HELD = HeldObject(id=9, color="blue", shape="square", size=150.0)


def random_snapshot(rng: np.random.Generator) -> Snapshot:
    holding = rng.random() < 0.2
    held = HELD if holding else None
    if rng.random() < 0.25:
        return snap((), held)
    o = obj(float(rng.uniform(100, 400)), float(rng.uniform(0, 1500)),
            str(rng.choice(["red", "green", "blue"])))
    return snap((o,), held)


def exp(i: int, action: str, src: Snapshot, dest: Snapshot, ok: bool) -> Experience:
    return Experience(episode=i // 30, step=i % 30, action=action,
                      outcome="success" if ok else "failure", degree=1.0 if ok else 0.0,
                      reward=0.0, src=src, dest=dest, t_start=0.0, t_end=1.0,
                      terminated=False, truncated=False)


def synthetic_experiences(n_per_action: int, seed: int = 0) -> list[Experience]:
    """Hand-built experiences following Table 1; find is random when nothing is visible."""
    rng = np.random.default_rng(seed)
    out: list[Experience] = []
    for i in range(n_per_action):
        for action in ("find", "goto", "pick", "drop"):
            s = random_snapshot(rng)
            x = s.closest
            if action == "pick":
                ok = (x is not None and x.size <= 250 and x.distance <= 500) or s.holding
                d = snap(s.visible, HELD if ok else None)
            elif action == "find":
                ok = x is not None or rng.random() < 0.5
                d = snap((obj(300.0, 800.0),) if ok else (), s.held)
            elif action == "goto":
                ok = x is not None
                d = snap((obj(x.size, 200.0),) if x is not None else (), s.held)
            else:
                ok = True
                d = snap(s.visible, None)
            out.append(exp(i, action, s, d, ok))
    return out


FAST = ConditionsConfig(ga=GAConfig(population=40, generations=60, patience=20), seed=0)

# --------------------------------------------------------------------------- rules


def test_rule_text_in_the_paper_notation() -> None:
    rl = RuleList.from_dict(PICK_PRE, SNAPSHOT_SPACE)
    assert rl.lines() == [
        "visible(x) & size(x) <= 249.6 & distance(x) <= 497 -> success",
        "holding(x) -> success",
        "otherwise -> failure",
    ]
    neg = RuleList.from_dict({"rules": [{"tests": [
        {"feature": "visible", "op": "==", "value": False},
        {"feature": "held_color", "op": "!=", "value": "red"}], "label": "failure"}],
        "default": "undetermined"}, SNAPSHOT_SPACE)
    assert neg.text() == "!visible(x) & held_color(x) != red -> failure\notherwise -> undetermined"


def test_rule_list_round_trip_and_predict() -> None:
    rl = RuleList.from_dict(PICK_PRE, SNAPSHOT_SPACE)
    again = RuleList.from_dict(yaml.safe_load(yaml.safe_dump(rl.to_dict())), SNAPSHOT_SPACE)
    assert again == rl and again.text() == rl.text()
    X = featurize([snap((obj(200, 300),)), snap((obj(260, 300),)), snap((obj(200, 600),)),
                   snap((), HELD), snap()])
    assert rl.predict(X).tolist() == ["success", "failure", "failure", "success", "failure"]
    assert rl.regions(X).tolist() == [0, 2, 2, 1, 2]


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d["rules"][0]["tests"][1].update(feature="sise"),
     r"rules\[0\]\.tests\[1\]\.feature': unknown feature 'sise'"),
    (lambda d: d["rules"][0]["tests"][1].update(op="<"),
     r"rules\[0\]\.tests\[1\]\.op': bad operator '<' for num feature 'size', "
     r"expected one of <=, >"),
    (lambda d: d["rules"][0]["tests"][0].update(op="<="),
     r"bad operator '<=' for bool feature 'visible'"),
    (lambda d: d["rules"][1].update(label="maybe"),
     r"rules\[1\]\.label': bad label: expected one of success, failure, undetermined, got 'maybe'"),
    (lambda d: d.update(default="yes"), r"'default': bad label"),
    (lambda d: d["rules"][0]["tests"].append({"feature": "color", "op": "==", "value": "pink"}),
     r"tests\[3\]\.value': 'pink' is not a known color, expected one of red, green"),
    (lambda d: d["rules"][0]["tests"][2].update(value="far"),
     r"tests\[2\]\.value': expected a number for feature 'distance', got 'far'"),
    (lambda d: d["rules"][0]["tests"][0].update(value="yes"),
     r"expected true or false for boolean feature 'visible'"),
    (lambda d: d["rules"][0]["tests"][0].pop("op"), r"tests\[0\]\.op': missing key"),
    (lambda d: d.pop("default"), r"'default': missing key"),
])
def test_malformed_rule_data(mutate, match) -> None:  # type: ignore[no-untyped-def]
    d = yaml.safe_load(yaml.safe_dump(PICK_PRE))
    mutate(d)
    with pytest.raises(RuleFormatError, match=match) as info:
        RuleList.from_dict(d, SNAPSHOT_SPACE)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, AffordError)


# --------------------------------------------------------------------------- internal state


def test_internal_state_strings_of_hand_made_snapshots() -> None:
    c = table1()
    cases = {
        snap(): "u0000011",  # nothing visible, gripper empty
        snap((obj(350, 900),)): "11110011",  # large object, far (the paper's split state)
        snap((obj(200, 900),)): "11110011",  # small object, out of reach
        snap((obj(200, 300),)): "11111011",  # small object within reach
        snap((obj(350, 300),)): "11110011",  # large object within reach
        snap((), HELD): "u0001111",  # holding, nothing visible
        snap((obj(350, 900),), HELD): "11111111",  # holding, another object visible
    }
    for s, expected in cases.items():
        assert c.state(s) == expected, (s, expected)
    snaps = list(cases)
    assert c.state_many(snaps) == list(cases.values())
    assert c.state_many([]) == []
    v = c.values(snap((obj(200, 300),)))
    assert list(v) == list(CONDITION_NAMES)
    assert v["pick.pre"] == "success" and v["pick.ind"] == "failure"


# --------------------------------------------------------------------------- learning


def test_learns_table1_from_synthetic_experiences() -> None:
    exps = synthetic_experiences(1500)
    c = learn_conditions(exps, FAST, np.random.default_rng(0), KIND.skills, KIND.language,
                         world=KIND.name)
    pick = c.conditions["pick.pre"]
    thresholds = {(t.f, t.op): t.value for r in pick.rule_list.rules for t in r.tests}
    size = [v for (f, _), v in thresholds.items() if FEATURE_NAMES[f] == "size"]
    dist = [v for (f, _), v in thresholds.items() if FEATURE_NAMES[f] == "distance"]
    assert len(size) == 1 and abs(size[0] - 250) <= 0.02 * 250, pick.rule_list.text()
    assert len(dist) == 1 and abs(dist[0] - 500) <= 0.02 * 500, pick.rule_list.text()
    for name in ("pick.pre", "pick.ind", "goto.pre", "drop.pre", "drop.ind"):
        ho = c.conditions[name].held_out
        assert ho.n == 300 and ho.accuracy is not None and ho.accuracy >= 0.995, (name, ho)
        assert ho.undetermined == 0.0, name
    assert c.conditions["drop.pre"].rule_list.text() == "otherwise -> success"
    assert c.conditions["pick.ind"].rule_list.predict(
        featurize([snap((), HELD), snap()])).tolist() == ["success", "failure"]
    # find is a coin flip when nothing is visible: undetermined exactly there (paper 2.2)
    fp = c.conditions["find.pre"].rule_list
    assert fp.text() == "visible(x) -> success\notherwise -> undetermined"
    assert 0.15 < c.conditions["find.pre"].held_out.undetermined < 0.35


def test_same_seed_same_conditions() -> None:
    exps = synthetic_experiences(300, seed=4)
    a = learn_conditions(exps, FAST, np.random.default_rng(7), KIND.skills, KIND.language,
                         world=KIND.name)
    b = learn_conditions(exps, FAST, np.random.default_rng(7), KIND.skills, KIND.language,
                         world=KIND.name)
    assert a.to_dict() == b.to_dict()


# --------------------------------------------------------------------------- files


def test_conditions_yaml_round_trip(tmp_path: Path) -> None:
    c = learn_conditions(synthetic_experiences(300, seed=1), FAST, np.random.default_rng(0),
                         KIND.skills, KIND.language,
                         world=KIND.name)
    c.sources = [{"path": "x.mcap", "sha256": "0" * 64, "experiences": 1200, "truncated": False}]
    p = save_conditions(c, tmp_path / "conditions.yaml")
    text = p.read_text()
    assert "visible(x) -> success" in text and "feature: size" in text
    back = load_conditions(p)
    assert back.to_dict() == c.to_dict()
    snaps = [random_snapshot(np.random.default_rng(i)) for i in range(50)]
    assert back.state_many(snaps) == c.state_many(snaps)
    assert load_conditions(tmp_path).to_dict() == c.to_dict()  # a run folder works too


def _write_bad(tmp_path: Path, edit) -> Path:  # type: ignore[no-untyped-def]
    d = table1().to_dict()
    edit(d)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(actions=["find", "goto", "pick"]),
     r"bad\.yaml: key 'actions': expected \['find', 'goto', 'pick', 'drop'\]"),
    (lambda d: d["conditions"]["pick.pre"]["rules"][0]["tests"][1].update(feature="weight"),
     r"bad\.yaml: key 'conditions\.pick\.pre\.rules\[0\]\.tests\[1\]\.feature': "
     r"unknown feature 'weight'"),
    (lambda d: d["conditions"]["pick.pre"]["rules"][0]["tests"][1].update(op="=<"),
     r"bad\.yaml: key 'conditions\.pick\.pre\.rules\[0\]\.tests\[1\]\.op': bad operator '=<'"),
    (lambda d: d["conditions"]["goto.ind"].update(default="maybe"),
     r"bad\.yaml: key 'conditions\.goto\.ind\.default': bad label"),
    (lambda d: d["conditions"].pop("drop.ind"),
     r"bad\.yaml: key 'conditions\.drop\.ind': missing condition"),
    (lambda d: d["conditions"].update({"jump.pre": d["conditions"]["drop.ind"]}),
     r"bad\.yaml: key 'conditions\.jump\.pre': unknown condition"),
    (lambda d: d.update(format="something"),
     r"bad\.yaml: key 'format': expected 'afford\.conditions'"),
    (lambda d: d.update(version=99), r"bad\.yaml: key 'version': expected 1, got 99"),
    (lambda d: d.update(features=["visible", "temperature"]),
     r"bad\.yaml: key 'features\[1\]': unknown feature 'temperature'"),
])
def test_malformed_conditions_files(  # type: ignore[no-untyped-def]
    tmp_path: Path, edit, match
) -> None:
    p = _write_bad(tmp_path, edit)
    with pytest.raises(ConditionsFileError, match=match) as info:
        load_conditions(p)
    assert "\n" not in str(info.value)


def test_unreadable_conditions_files(tmp_path: Path) -> None:
    with pytest.raises(ConditionsFileError, match=r"nope\.yaml: conditions file not found"):
        load_conditions(tmp_path / "nope.yaml")
    p = tmp_path / "broken.yaml"
    p.write_text("conditions: [unclosed\n")
    with pytest.raises(ConditionsFileError, match=r"broken\.yaml: not valid YAML at line"):
        load_conditions(p)
    p.write_text("- just\n- a list\n")
    with pytest.raises(ConditionsFileError, match=r"broken\.yaml: expected a mapping"):
        load_conditions(p)


def test_run_learn_conditions_end_to_end(tmp_path: Path) -> None:
    from afford.logs import LogWriter

    run = tmp_path / "run"
    with LogWriter(run / "experiences.mcap", handle_signals=False) as w:
        for e in synthetic_experiences(150, seed=2):
            w.experience(e)
    out = run_learn_conditions(FAST, [run], run / "conditions.yaml", seed=3, convergence=True)
    c = load_conditions(out)
    assert c.seed == 3
    src = c.sources[0]
    assert src["experiences"] == 600 and len(src["sha256"]) == 64
    assert src["path"].endswith("experiences.mcap")
    cfg = yaml.safe_load((run / "conditions_config.yaml").read_text())
    assert cfg["seed"] == 3 and cfg["ga"]["population"] == 40
    rows = (run / "convergence.csv").read_text().splitlines()
    assert rows[0].startswith("condition,n_train,n_held_out,error,undetermined")
    assert any(r.startswith("find.pre,10,") for r in rows)
    assert any(r.startswith("find.pre,120,") for r in rows)  # the full training size
    assert (run / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(AffordError, match="log file not found"):
        run_learn_conditions(FAST, [tmp_path / "missing.mcap"], tmp_path / "c.yaml")
