"""afford replay's provenance: every state and split entity has exactly its experiences.

A real train-policy run (300 forage experiences over Table 1's conditions, one split) is
replayed, and the recording is read back with Rerun's own reader (``rerun.chunk.RrdReader``):
each ``provenance/states/<label>`` entity must have rows on the ``experience`` timeline at
exactly the experiences the log says started in that state, and each split's entity at exactly
the experiences of its state and skill before it (and a WARN row where it was made).
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rr = pytest.importorskip("rerun", reason="afford replay needs rerun-sdk")

from afford.learn_conditions import load_conditions, read_experiences  # noqa: E402
from afford.replay import run_replay  # noqa: E402
from tests.conftest import CONFIGS, EXPLORE  # noqa: E402
from tests.test_pddl import write_conditions  # noqa: E402


@pytest.fixture(scope="module")
def train_run(tmp_path_factory: pytest.TempPathFactory, foraging) -> Path:
    from rich.console import Console

    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.train_policy import run_train_policy

    base = tmp_path_factory.mktemp("provenance")
    run_simulate(foraging, EXPLORE, base / "explore", experiences=300, seed=1, progress=False,
                 foxglove=False)
    write_conditions(base / "explore")
    task = load_task(CONFIGS / "tasks" / "forage.yaml")
    task = task.model_copy(update={"evaluation": task.evaluation.model_copy(
        update={"every": 300, "episodes": 2})})
    run_train_policy(foraging, task, base / "train", conditions=base / "explore" /
                     "conditions.yaml", experiences=300, seed=0, progress=False,
                     console=Console(quiet=True))
    return base / "train"


def read_back(rrd: Path, prefix: str) -> dict[str, dict[str, Any]]:
    """Per entity under ``prefix``: its rows (experience, text, level) and static values."""
    out: dict[str, dict[str, Any]] = defaultdict(lambda: {"exp": [], "text": [], "level": [],
                                                          "experiences": None, "doc": None})
    for chunk in rr.chunk.RrdReader(rrd).stream():
        path = chunk.entity_path.lstrip("/")
        if not path.startswith(prefix):
            continue
        rb = chunk.to_record_batch()
        ent = out[path]
        if chunk.is_static:
            ent["experiences"] = [int(x) for x in rb.column("experiences").to_pylist()[0]]
            ent["doc"] = rb.column("TextDocument:text").to_pylist()[0][0]
            continue
        ent["exp"] += [int(x) for x in rb.column("experience").to_pylist()]
        ent["text"] += [t[0] for t in rb.column("TextLog:text").to_pylist()]
        ent["level"] += [v[0] for v in rb.column("TextLog:level").to_pylist()]
    return dict(out)


def test_each_state_and_split_entity_has_exactly_its_experiences(train_run: Path) -> None:
    summary = run_replay(train_run, progress=False)
    ents = read_back(summary.path, "provenance/")
    _, exps, _ = read_experiences([train_run / "experiences.mcap"])
    by_state: dict[str, list[int]] = defaultdict(list)
    for i, e in enumerate(exps):
        by_state[str(e.src_state)].append(i)
    states = {p: e for p, e in ents.items() if p.startswith("provenance/states/")}
    assert {rr.escape_entity_path_part(s) for s in by_state} == \
        {p.removeprefix("provenance/states/") for p in states}
    for label, idx in by_state.items():
        ent = states[f"provenance/states/{rr.escape_entity_path_part(label)}"]
        assert sorted(ent["exp"]) == idx, label
        assert ent["experiences"] == idx
        assert f"state `{label}`" in ent["doc"]
    # the rule that fired: goto.pre's rule on each experience's source snapshot is in its row
    cond = load_conditions(train_run / "conditions.yaml")
    rl = cond.conditions["goto.pre"].rule_list
    regions = rl.regions(cond.language.featurize([e.src for e in exps]))
    for ent in states.values():
        for i, text in zip(ent["exp"], ent["text"], strict=True):
            assert text.startswith(f"experience {i} (episode {exps[i].episode}, "
                                   f"step {exps[i].step}): {exps[i].action} -> ")
            r = int(regions[i])
            assert f"goto.pre = {rl.region_labels[r]} (rule {r + 1}: {rl.lines()[r]})" in text
    splits = json.loads((train_run / "state_space.json").read_text())["splits"]
    assert splits, "expected the forage run to split (its size split)"
    for k, rec in enumerate(splits):
        ent = ents[f"provenance/splits/{k}"]
        made = int(rec["experience"])
        evidence = [i for i, e in enumerate(exps[:made])
                    if e.src_state == rec["state"] and e.action == rec["action"]]
        info = [i for i, lv in zip(ent["exp"], ent["level"], strict=True) if lv == "INFO"]
        warn = [i for i, lv in zip(ent["exp"], ent["level"], strict=True) if lv == "WARN"]
        assert info == evidence and warn == [made - 1]
        assert ent["experiences"] == evidence
        assert str(rec["rule"]) in ent["doc"]
        assert all(" -> side " + rec["state"] + ":" in t
                   for t, lv in zip(ent["text"], ent["level"], strict=True) if lv == "INFO")
    assert np.all(np.diff([int(x) for x in states[next(iter(states))]["exp"]]) > 0)


def test_episodes_selection_keeps_only_the_replayed_experiences(train_run: Path,
                                                                tmp_path: Path) -> None:
    summary = run_replay(train_run, out=tmp_path / "ep.rrd", episodes="2", progress=False)
    ents = read_back(summary.path, "provenance/states/")
    _, exps, _ = read_experiences([train_run / "experiences.mcap"])
    in_ep = {i for i, e in enumerate(exps) if e.episode == 2}
    got = {i for ent in ents.values() for i in ent["exp"]}
    assert got == in_ep
