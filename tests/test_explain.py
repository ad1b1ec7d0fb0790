"""afford explain: every rule and split traced to the experiences of the log (no extra needed)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from afford.errors import AffordError
from afford.planning.explain import explain, run_explain
from tests.conftest import EXPLORE, afford_command, cli_env
from tests.test_pddl import SKILLS, write_conditions

SPLIT = {"state": "11111011", "action": "pick", "kind": "reinforcement",
         "rule": "color(x) == red -> 1; otherwise -> 0", "coverage": 1.0, "experience": 200,
         "p_value": 0.004, "units": 9, "children": ["11111011:0", "11111011:1"],
         "blocks": [5, 4], "rule_data": {"rules": [{"tests": [
             {"feature": "color", "op": "==", "value": "red"}], "label": 1}], "default": 0}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, foraging) -> tuple[Path, Path]:
    from afford.simulate import run_simulate

    base = tmp_path_factory.mktemp("explain")
    d = base / "explore"
    run_simulate(foraging, EXPLORE, d, experiences=300, seed=1, progress=False, foxglove=False)
    write_conditions(d)
    train = base / "train"
    shutil.copytree(d, train)
    (train / "state_space.json").write_text(json.dumps({"splits": [SPLIT]}), encoding="utf-8")
    return d, train


def test_every_rule_is_traced_to_the_experiences_it_covers(runs: tuple[Path, Path]) -> None:
    from afford.learn_conditions import load_conditions, read_experiences

    run, _ = runs
    data = explain(run, examples=5)
    conds = load_conditions(run / "conditions.yaml")
    _, exps, _ = read_experiences([run / "experiences.mcap"])
    at = {(e.episode, e.step): e for e in exps}
    assert data["experiences"] == len(exps)
    for c in data["conditions"]:
        cond = conds.conditions[c["condition"]]
        mine = [e for e in exps if e.action == cond.action]
        assert c["experiences"] == len(mine)
        assert sum(r["covers"] for r in c["rules"]) == len(mine)
        for r in c["rules"]:
            assert r["text"] == cond.rule_list.lines()[r["rule"] - 1]
            for key, right in (("hits", True), ("errors", False)):
                for ep, st in r[key]:
                    e = at[(ep, st)]
                    snap = e.src if cond.kind == "pre" else e.dest
                    X = conds.language.featurize([snap])  # the rule that fires there
                    assert int(cond.rule_list.regions(X)[0]) == r["rule"] - 1
                    assert e.action == cond.action and (e.outcome == r["label"]) == right
            # right counted again from the log
            X = conds.language.featurize([e.src if cond.kind == "pre" else e.dest
                                          for e in mine])
            reg = cond.rule_list.regions(X)
            covered = [e for e, g in zip(mine, reg, strict=True) if g == r["rule"] - 1]
            assert r["covers"] == len(covered)
            assert r["right"] == sum(e.outcome == r["label"] for e in covered)
    assert data["splits"] == []


def test_splits_are_traced_to_their_sides_and_units(runs: tuple[Path, Path]) -> None:
    _, train = runs
    data = explain(train)
    (s,) = data["splits"]
    assert s["symbol"] == "color_red" and s["p_value"] == 0.004 and s["experience"] == 200
    assert set(s["sides"]) == {"11111011:0", "11111011:1"}
    total = sum(side["experiences"] for side in s["sides"].values())
    # the pick experiences in 11111011 among the first 200 of the log
    from afford.learn_conditions import load_conditions, read_experiences

    conds = load_conditions(train / "conditions.yaml")
    _, exps, _ = read_experiences([train / "experiences.mcap"])
    first = exps[:200]
    expected = [e for e in first if e.action == "pick" and conds.state(e.src) == "11111011"]
    assert total == len(expected)
    red = [e for e in expected if e.src.visible and e.src.visible[0].color == "red"]
    assert s["sides"]["11111011:1"]["experiences"] == len(red)
    units = {(e.episode, e.src.target) for e in red}
    assert s["sides"]["11111011:1"]["units"] == len(units)
    # this log: 3 and 6 experiences; a red object picked at again and again is one unit
    assert 0 < len(red) < total
    assert s["sides"]["11111011:1"]["units"] < s["sides"]["11111011:1"]["experiences"]


def test_state_explanation_and_its_errors(runs: tuple[Path, Path]) -> None:
    run, train = runs
    st = explain(run, state="11000011")["state"]
    assert [c["condition"] for c in st["conditions"]] == \
        [f"{a}.{k}" for a in SKILLS for k in ("pre", "ind")]
    goto_pre = next(c for c in st["conditions"] if c["condition"] == "goto.pre")
    assert goto_pre["value"] == "failure" and goto_pre["text"] == "otherwise -> failure"
    with pytest.raises(AffordError, match="--state: no logged snapshot in state '11111011'; "
                                          "the log's states are"):
        explain(train, state="11111011")  # split: only its children are states
    with pytest.raises(AffordError, match="no conditions.yaml"):
        shutil.copytree(run, run.parent / "bare", ignore=shutil.ignore_patterns("conditions*"))
        explain(run.parent / "bare")


def test_text_and_json_from_the_cli(runs: tuple[Path, Path]) -> None:
    _, train = runs
    text = run_explain(train)
    assert "split 0 (color_red): 11111011 by pick (reinforcement) at experience 200" in text
    assert "pick.pre (" in text and "hits (" in text
    r = subprocess.run([*afford_command(), "explain", str(train), "--json", "--examples", "1"],
                       capture_output=True, text=True, env=cli_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert all(len(rule.get("hits", [])) <= 1 for c in data["conditions"] for rule in c["rules"])
    r = subprocess.run([*afford_command(), "explain", str(train), "--examples", "-1"],
                       capture_output=True, text=True, env=cli_env(), timeout=120)
    assert r.returncode == 2 and "--examples" in r.stderr and r.stderr.count("\n") == 1
