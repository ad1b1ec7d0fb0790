"""Reuse experiments (configs/experiments/reuse*.yaml): labellings over each task's own log,
or over a log of another world; the plan they make (nothing is run here)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from afford.errors import ConfigError
from afford.experiment import load_experiment, plan_experiment
from afford.resources import config_dir

EXPERIMENTS = config_dir() / "experiments"


def test_own_labelling_learns_each_task_over_its_own_log() -> None:
    cfg = load_experiment(EXPERIMENTS / "reuse.yaml")
    plan = plan_experiment(cfg, Path("/nonexistent"), seeds=2)
    jobs = {j.name: j for j in plan.jobs}
    for task in ("forage-red", "forage-circle"):
        own = jobs[f"exploration@own/{task}"]
        # the task's own rules and rewards, the shared log's size, world, policy and seed
        assert own.params["task"] == str(plan.task_files[task])
        assert {k: v for k, v in own.params.items() if k != "task"} == \
            {k: v for k, v in plan.exploration.params.items() if k != "task"}
        cond = jobs[f"conditions@own/{task}"]
        assert cond.params["log"] == str(own.path / "experiences.mcap")
        for s in plan.seeds:
            run = plan.train[(task, "acquired@own", s)]
            assert run.params["conditions"] == str(cond.path / "conditions.yaml")
            shared = plan.train[(task, "acquired", s)]
            assert shared.params["conditions"] == str(plan.conditions.path / "conditions.yaml")
            # the same budget of task experiences in both rows
            assert run.params["experiences"] == shared.params["experiences"]
    assert "exploration@own" not in jobs  # an own labelling has no shared log


def test_world_labelling_learns_in_that_world_and_trains_in_the_experiment_s() -> None:
    cfg = load_experiment(EXPERIMENTS / "reuse-grip.yaml")
    plan = plan_experiment(cfg, Path("/nonexistent"), seeds=1)
    jobs = {j.name: j for j in plan.jobs}
    lx = jobs["exploration@shipped-world"]
    assert Path(lx.params["world"]).name == "foraging.yaml"
    assert Path(plan.exploration.params["world"]).name == "foraging-grip.yaml"
    run = plan.train[("forage", "acquired@shipped-world", 0)]
    assert Path(run.params["world"]).name == "foraging-grip.yaml"
    assert run.params["conditions"] == str(jobs["conditions@shipped-world"].path /
                                           "conditions.yaml")


def test_world_labelling_of_another_kind_is_a_one_line_error(tmp_path: Path) -> None:
    data = yaml.safe_load((EXPERIMENTS / "reuse-grip.yaml").read_text(encoding="utf-8"))
    data["labellings"][0]["world"] = str(config_dir() / "world" / "minigrid-doorkey.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data), encoding="utf-8")
    pytest.importorskip("minigrid", reason="the Minigrid world needs the minigrid extra")
    with pytest.raises(ConfigError) as e:
        load_experiment(bad)
    msg = str(e.value)
    assert "labellings[0].world" in msg and "kind 'foraging'" in msg and "\n" not in msg


def test_labelling_name_must_be_a_folder_name(tmp_path: Path) -> None:
    data = yaml.safe_load((EXPERIMENTS / "reuse.yaml").read_text(encoding="utf-8"))
    data["labellings"][0]["name"] = "../up"
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(ConfigError) as e:
        load_experiment(bad)
    assert "labellings" in str(e.value) and "name" in str(e.value)
