"""afford plan: Fast Downward (through unified-planning) on the exported domain, closed loop.

Needs the ``planning`` extra (unified-planning, up-fast-downward, pddl); skips without it.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

pytest.importorskip("pddl", reason="afford plan needs the 'planning' extra: pip install "
                                   "'afford[planning]'")
pytest.importorskip("up_fast_downward", reason="afford plan needs the 'planning' extra "
                                               "(unified-planning, up-fast-downward)")

from afford.planning.export import load_export  # noqa: E402
from afford.planning.plan import Planner, run_plan  # noqa: E402
from tests.conftest import CONFIGS  # noqa: E402
from tests.test_pddl import explore_run as pddl_explore_run  # noqa: E402

explore_run = pddl_explore_run  # the same 300-experience exploration run and conditions


@pytest.mark.parametrize("determinization", ["most-likely-change", "all-outcomes"])
def test_planner_plans_pick_where_a_small_object_is_in_reach(explore_run: Path,
                                                             determinization: str) -> None:
    _, _, export = load_export(explore_run, None, determinization)
    planner = Planner(export)
    try:
        plan = planner.plan("11111011", False)  # visible, pickable, not holding
        assert plan is not None and [export.op_skill[o] for o in plan] == ["pick"]
        longer = planner.plan("11000011", False)  # nothing in view
        assert longer is not None and export.op_skill[longer[-1]] == "pick"
        assert export.op_skill[longer[0]] == "find"
        # every step of the plan is an effect the log showed, and it reaches the reward
        atoms = "11000011"
        for op in longer:
            atoms = export.effects[(op, atoms)][0]
        assert atoms[5] == "1"  # pick.ind
        assert planner.calls == 2
        planner.plan("11111011", False)  # the same start again: from the cache
        assert planner.calls == 2
    finally:
        planner.close()


def test_run_plan_logs_episodes_and_succeeds_on_forage(explore_run: Path, foraging,
                                                       tmp_path: Path) -> None:
    from afford.learn_conditions import read_experiences
    from afford.tasks import load_task

    task = load_task(CONFIGS / "tasks" / "forage.yaml")
    out = tmp_path / "plan"
    result = run_plan(explore_run, foraging, task, out, episodes=4)
    rows = list(csv.DictReader((out / "episodes.csv").open(encoding="utf-8")))
    assert len(rows) == 4 and result.success > 0
    # success is the task's own measure (discounted return > 0), as train-policy's eval_success
    for r in rows:
        assert (float(r["discounted_return"]) > 0) == (r["success"] == "1")
    _, exps, _ = read_experiences([out / "experiences.mcap"])
    assert len(exps) == sum(int(r["steps"]) for r in rows)
    assert all(e.src_state is not None and len(e.src_state) == 8 for e in exps)
    curve = (out / "learning_curve.csv").read_text(encoding="utf-8").splitlines()
    assert curve[0].startswith("experiences,") and curve[1].startswith("0,")
    # the same run again gives the same log
    again = run_plan(explore_run, foraging, task, tmp_path / "again", episodes=4)
    assert (out / "experiences.mcap").read_bytes() == \
        (tmp_path / "again" / "experiences.mcap").read_bytes()
    assert [e.actions for e in again.episodes] == [e.actions for e in result.episodes]


def test_planner_reuses_the_rest_of_a_plan_and_drops_excluded_effects(explore_run: Path) -> None:
    _, _, export = load_export(explore_run, None, "all-outcomes")
    planner = Planner(export)
    try:
        start = "11000011"  # nothing in view
        plan = planner.plan(start, False)
        assert plan is not None and len(plan) >= 2
        # the state the domain predicts after the first step has the rest of the plan, uncalled
        after = export.effects[(plan[0], start)][0]
        assert planner.plan(after, False) == plan[1:]
        assert planner.calls == 1
        # without the first step's effect from the start, the planner does not count on it
        other = planner.plan(start, False, frozenset({(plan[0], start)}))
        assert planner.calls == 2
        assert other is None or other[0] != plan[0]
    finally:
        planner.close()
