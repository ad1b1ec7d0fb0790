"""afford export-pddl: the learned symbols and the log's transitions as PDDL (afford/planning/).

The run folders are made here: a 300-experience exploration log and, instead of the GA, the
conditions of Table 1 written out (the rules learn-conditions finds on this world), so that the
tests take seconds. Needs the ``pddl`` package (the ``planning`` extra).
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest
import yaml

from afford.errors import AffordError

pddl = pytest.importorskip("pddl", reason="export-pddl needs the 'pddl' package: pip install "
                                          "'afford[planning]'")

from pddl.parser.domain import DomainParser  # noqa: E402
from pddl.parser.problem import ProblemParser  # noqa: E402

from afford.planning.export import load_export, run_export_pddl  # noqa: E402
from afford.planning.symbols import goal_holds, parse_goal  # noqa: E402
from tests.conftest import EXPLORE  # noqa: E402

SKILLS = ("find", "goto", "pick", "drop")
_T = {"feature": "visible", "op": "==", "value": True}
_H = {"feature": "holding", "op": "==", "value": True}
TABLE1: dict[str, dict] = {
    "find.pre": {"rules": [], "default": "success"},
    "find.ind": {"rules": [], "default": "success"},
    "goto.pre": {"rules": [{"tests": [_T], "label": "success"}], "default": "failure"},
    "goto.ind": {"rules": [{"tests": [{"feature": "distance", "op": ">", "value": 13.1}],
                            "label": "success"}], "default": "failure"},
    "pick.pre": {"rules": [{"tests": [_H], "label": "success"},
                           {"tests": [{"feature": "size", "op": "<=", "value": 250.0},
                                      {"feature": "distance", "op": "<=", "value": 500.0}],
                            "label": "success"}], "default": "failure"},
    "pick.ind": {"rules": [{"tests": [_H], "label": "success"}], "default": "failure"},
    "drop.pre": {"rules": [], "default": "success"},
    "drop.ind": {"rules": [], "default": "success"},
}


def write_conditions(folder: Path, conditions: dict[str, dict] = TABLE1) -> None:
    (folder / "conditions.yaml").write_text(yaml.safe_dump({
        "format": "afford.conditions", "version": 1, "world": "foraging",
        "actions": list(SKILLS), "conditions": conditions}), encoding="utf-8")


@pytest.fixture(scope="module")
def explore_run(tmp_path_factory: pytest.TempPathFactory, foraging) -> Path:
    from afford.simulate import run_simulate

    d = tmp_path_factory.mktemp("pddl") / "explore"
    run_simulate(foraging, EXPLORE, d, experiences=300, seed=1, progress=False, foxglove=False)
    write_conditions(d)
    return d


def test_export_writes_a_domain_that_pddl_reads_back(explore_run: Path, tmp_path: Path) -> None:
    out = run_export_pddl(explore_run, tmp_path / "pddl")
    names = sorted(p.name for p in out.iterdir())
    assert {"domain.pddl", "domain.ppddl", "problem-1.pddl", "symbols.json",
            "config.yaml"} <= set(names)
    _, _, export = load_export(explore_run)
    domain = DomainParser()((out / "domain.pddl").read_text(encoding="utf-8"))
    assert domain == export.domain  # the parser gives back the objects that were written
    # one predicate per condition (none of Table 1's can be undetermined) and the reward event
    assert sorted(p.name for p in domain.predicates) == sorted(
        [f"{a}-{k}" for a in SKILLS for k in ("pre", "ind")] + ["reward"])
    # one operator per skill, its precondition the skill's .pre condition
    assert sorted(a.name for a in domain.actions) == sorted(SKILLS)
    for a in domain.actions:
        assert str(a.precondition) == f"({a.name}-pre)"
    for p in sorted(out.glob("problem-*.pddl")):
        prob = ProblemParser()(p.read_text(encoding="utf-8"))
        assert str(prob.goal) == "(reward)"
    cfg = (out / "config.yaml").read_text(encoding="utf-8")
    assert "determinization: most-likely-change" in cfg and "# determinization:" in cfg


def test_export_is_deterministic(explore_run: Path, tmp_path: Path) -> None:
    a = run_export_pddl(explore_run, tmp_path / "a")
    b = run_export_pddl(explore_run, tmp_path / "b")
    for name in ("domain.pddl", "domain.ppddl", "problem-1.pddl", "symbols.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_effects_are_the_most_frequent_change_in_the_log(explore_run: Path) -> None:
    """Counted again here from the log, with the conditions applied state by state."""
    from afford.learn_conditions import load_conditions, read_experiences

    conds = load_conditions(explore_run / "conditions.yaml")
    _, exps, _ = read_experiences([explore_run / "experiences.mcap"])
    counts: dict[tuple[str, str], Counter[str]] = {}
    for e in exps:
        counts.setdefault((e.action, conds.state(e.src)), Counter())[conds.state(e.dest)] += 1
    _, _, export = load_export(explore_run)
    assert export.effects, "no effect exported"
    for (skill, src), (dest, p) in export.effects.items():
        seen = counts[(skill, src)]
        changed = {d: n for d, n in seen.items() if d != src}
        if changed:
            best = max(changed.values())
            assert seen[dest] == best and dest == min(d for d, n in changed.items() if n == best)
        assert p == pytest.approx(seen[dest] / sum(seen.values()))
        assert src[2 * SKILLS.index(skill)] == "1"  # only where the precondition holds
    # picking a small object in reach makes pick.ind true and is the rewarded event
    pickable = "11111011"
    assert export.effects[("pick", pickable)][0] == "11111111" or \
        export.effects[("pick", pickable)][0][5] == "1"
    text = str(export.domain)
    assert "(reward)" in text


def test_ppddl_keeps_the_observed_probabilities(explore_run: Path, tmp_path: Path) -> None:
    out = run_export_pddl(explore_run, tmp_path / "p")
    text = (out / "domain.ppddl").read_text(encoding="utf-8")
    assert ":probabilistic-effects" in text and "(probabilistic " in text
    data = json.loads((out / "symbols.json").read_text(encoding="utf-8"))
    for op in data["operators"]:
        for src in op["sources"]:
            assert sum(o["prob"] for o in src["outcomes"]) == pytest.approx(1, abs=1e-5)


def test_split_symbols_become_predicates(explore_run: Path, tmp_path: Path) -> None:
    """A train-policy folder's split (here written by hand) is one more predicate."""
    import shutil

    run = tmp_path / "train"
    shutil.copytree(explore_run, run)
    rule = {"rules": [{"tests": [{"feature": "color", "op": "==", "value": "red"}], "label": 1}],
            "default": 0}
    (run / "state_space.json").write_text(json.dumps({"splits": [
        {"state": "11111011", "action": "pick", "kind": "reinforcement",
         "rule": "color(x) == red -> 1; otherwise -> 0", "coverage": 1.0, "experience": 40,
         "children": ["11111011:0", "11111011:1"], "blocks": [5, 5], "rule_data": rule}]}))
    _, _, export = load_export(run, "pick.ind & color_red")
    assert "color_red" in [p.name for p in export.domain.predicates]
    out = run_export_pddl(run, tmp_path / "out", goal="pick.ind & color_red")
    prob = ProblemParser()((out / "problem-1.pddl").read_text(encoding="utf-8"))
    assert str(prob.goal) == "(and (pick-ind) (color_red))"
    assert DomainParser()((out / "domain.pddl").read_text(encoding="utf-8")) == export.domain


def test_goal_formulas() -> None:
    names = ["pick.ind", "color_red", "goto.pre"]
    g = parse_goal("pick.ind & !color_red | goto.pre", names)
    assert g == ("or", ("and", ("atom", "pick.ind"), ("not", ("atom", "color_red"))),
                 ("atom", "goto.pre"))
    assert goal_holds(g, {"pick.ind"}) and goal_holds(g, {"goto.pre", "color_red"})
    assert not goal_holds(g, {"pick.ind", "color_red"})
    assert parse_goal("(pick.ind)", names) == ("atom", "pick.ind")
    for bad, word in (("pick.ind & colour_red", "unknown symbol 'colour_red'"),
                      ("pick.ind &", "expected a symbol"), ("", "expected a formula"),
                      ("pick.ind )", "unexpected ')'"), ("__import__('os')", "unexpected")):
        with pytest.raises(AffordError, match=word.replace("(", r"\(").replace(")", r"\)")):
            parse_goal(bad, names)


def test_bad_runs_are_one_line_errors_and_write_nothing(explore_run: Path, small_log: Path,
                                                        tmp_path: Path) -> None:
    with pytest.raises(AffordError, match="no conditions.yaml; run `afford learn-conditions"):
        run_export_pddl(small_log, tmp_path / "x")
    with pytest.raises(AffordError, match="not found"):
        run_export_pddl(tmp_path / "missing", tmp_path / "y")
    with pytest.raises(AffordError, match="unknown symbol 'holding'"):
        run_export_pddl(explore_run, tmp_path / "z", goal="holding")
    assert not any(p.name in ("x", "y", "z") or p.name.startswith(".") for p in
                   tmp_path.iterdir())
    out = run_export_pddl(explore_run, tmp_path / "w")
    with pytest.raises(AffordError, match="--force"):
        run_export_pddl(explore_run, out)
    run_export_pddl(explore_run, out, force=True)


def test_cli_export_pddl(explore_run: Path, tmp_path: Path) -> None:
    import subprocess

    from tests.conftest import afford_command, cli_env

    out = tmp_path / "cli"
    r = subprocess.run([*afford_command(), "export-pddl", str(explore_run), "--out", str(out)],
                       capture_output=True, text=True, env=cli_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    assert (out / "domain.pddl").is_file()
    r = subprocess.run([*afford_command(), "export-pddl", str(explore_run), "--out",
                        str(tmp_path / "bad"), "--goal", "pick.ind &"],
                       capture_output=True, text=True, env=cli_env(), timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--goal" in r.stderr
    assert not (tmp_path / "bad").exists()


def test_an_undetermined_precondition_is_a_predicate_and_lets_the_skill_run(
        explore_run: Path, tmp_path: Path) -> None:
    """goto.pre with an undetermined band: its own predicate, and goto may run there."""
    import shutil

    run = tmp_path / "band"
    shutil.copytree(explore_run, run)
    conds = dict(TABLE1)
    conds["goto.pre"] = {"rules": [
        {"tests": [_T, {"feature": "distance", "op": ">", "value": 300.0}],
         "label": "undetermined"},
        {"tests": [_T], "label": "success"}], "default": "failure"}
    write_conditions(run, conds)
    out = run_export_pddl(run, tmp_path / "out")
    _, _, export = load_export(run)
    domain = DomainParser()((out / "domain.pddl").read_text(encoding="utf-8"))
    assert domain == export.domain
    assert "goto-pre-undetermined" in [p.name for p in domain.predicates]
    goto = next(a for a in domain.actions if a.name == "goto")
    assert str(goto.precondition) == "(or (goto-pre) (goto-pre-undetermined))"
    i = export.vocabulary.index("goto.pre.undetermined")
    band = [s for s in export.observed.sources("goto") if s[i] == "1"]
    assert band, "the log has gotos in the band"
    data = json.loads((out / "symbols.json").read_text(encoding="utf-8"))
    ops = {o["skill"]: o for o in data["operators"]}
    assert all(r["applies"] for r in ops["goto"]["sources"] if r["src"] in band)
    # every band state with a change seen has its conditional effect (none is dropped as
    # "precondition false")
    changed = [s for s in band if export.observed.most_likely_change("goto", s) is not None]
    assert changed and all(("goto", s) in export.effects for s in changed)


def test_a_log_without_rewards_warns_that_the_goal_reward_cannot_be_reached(
        tmp_path: Path, foraging) -> None:
    """A task-free exploration log (tasks/explore.yaml logs no reward) gives no operator the
    effect ``reward``: planning for the default goal would fail on every layout with "no plan".
    Export says why, naming the log; a goal over the vocabulary is not warned about."""
    import warnings

    from afford.planning.export import load_export
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from tests.conftest import CONFIGS

    d = tmp_path / "explore"
    run_simulate(foraging, load_task(CONFIGS / "tasks" / "explore.yaml"), d, experiences=60,
                 seed=1, progress=False, foxglove=False)
    write_conditions(d)
    with pytest.warns(UserWarning, match=r"experiences\.mcap: no experience in the log was "
                                         r"rewarded, so the goal 'reward' cannot be reached"):
        load_export(d)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_export(d, goal="pick.ind")
