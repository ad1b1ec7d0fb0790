"""A world's own tasks (issue 23): ``WorldKind.exploration_task`` / ``WorldKind.task`` as shipped
names or files (package data), the world-neutral ``tasks/explore``, train-policy's default task,
and task files of the earlier schema (forage's unset defaults: a one-line warning)."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from afford import worlds
from afford.cli import app
from afford.resources import config_path
from afford.tasks import FORAGE_DEFAULTS, GENERIC_EVENTS, load_task, world_task

fake_world = pytest.importorskip("fake_world")


@pytest.fixture
def corridor(tmp_path: Path) -> Path:
    """The corridor world registered (it ships no task), and a config file of it."""
    worlds.register(fake_world.KIND)
    path = tmp_path / "corridor.yaml"
    path.write_text("kind: corridor\ntokens: 3\n")
    return path


def test_tasks_explore_is_world_neutral() -> None:
    task = load_task(config_path("tasks/explore"))
    assert all(r.event in GENERIC_EVENTS for r in task.rewards)
    assert task.terminate_when is None and task.start_holding is False
    for kind in ("foraging", "minigrid"):
        load_task(config_path("tasks/explore"), worlds.get_kind(kind))  # fits every world
    load_task(config_path("tasks/explore"), fake_world.KIND)


def test_foraging_keeps_its_exploration_and_task() -> None:
    """The foraging world's exploration is what tasks/explore was (its logs do not change)."""
    cfg = worlds.load_world_config(config_path("world/foraging"))
    explore = load_task(world_task(cfg, "explore"))
    assert explore.name == "explore" and explore.start_holding == 0.25
    assert [(r.event, r.reward) for r in explore.rewards] == [("picked", 1.0)]
    assert explore.max_actions == 30 and explore.terminate_when is None
    assert world_task(cfg) == config_path("tasks/forage")


def test_a_world_without_tasks_simulates_without_task(corridor: Path, tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["simulate", "--world", str(corridor), "--experiences", "20",
                                   "--out", str(tmp_path / "sim")])
    assert res.exit_code == 0, res.output
    task = yaml.safe_load((tmp_path / "sim" / "config.yaml").read_text())["task"]
    assert task["name"] == "explore" and task["rewards"] == []


def test_train_policy_without_task_on_a_world_that_ships_none(corridor: Path,
                                                               tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["train-policy", "--world", str(corridor), "--representation",
                                   "naive", "--out", str(tmp_path / "t")])
    assert res.exit_code == 2
    assert "--task: this world ships no task of its own" in res.output
    assert not (tmp_path / "t").exists()


def test_a_world_ships_its_tasks_as_files(corridor: Path, tmp_path: Path) -> None:
    """Package data beside a world's module: paths in WorldKind; the CLI defaults to them."""
    (tmp_path / "explore.yaml").write_text(
        "name: corridor-explore\nrewards: [{event: grabbed, reward: 1.0}]\n"
        "terminate_when: null\nmax_actions: 6\n")
    (tmp_path / "grab.yaml").write_text(
        "name: grab\nrewards: [{event: grabbed, reward: 1.0}]\nterminate_when: {}\n"
        "max_actions: 5\nevaluation: {every: 10, episodes: 3}\nlearning: {experiences: 20}\n")
    worlds.register(dataclasses.replace(fake_world.KIND, exploration_task=tmp_path / "explore.yaml",
                                        task=lambda cfg: tmp_path / "grab.yaml"))
    try:
        res = CliRunner().invoke(app, ["simulate", "--world", str(corridor), "--experiences",
                                       "12", "--out", str(tmp_path / "sim")])
        assert res.exit_code == 0, res.output
        cfg = yaml.safe_load((tmp_path / "sim" / "config.yaml").read_text())
        assert cfg["task"]["name"] == "corridor-explore"
        res = CliRunner().invoke(app, ["train-policy", "--world", str(corridor),
                                       "--representation", "naive", "--out", str(tmp_path / "t")])
        assert res.exit_code == 0, res.output
        cfg = yaml.safe_load((tmp_path / "t" / "config.yaml").read_text())
        assert cfg["task"]["name"] == "grab"
    finally:
        worlds.register(fake_world.KIND)


def test_another_worlds_task_is_a_one_line_error_before_anything_runs(tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["train-policy", "--task", "tasks/minigrid-doorkey",
                                   "--representation", "expert", "--out", str(tmp_path / "t")])
    assert res.exit_code == 2 and not (tmp_path / "t").exists()
    assert "the foraging world has no reward of its own" in res.output
    pytest.importorskip("minigrid", reason="the minigrid extra is not installed")
    res = CliRunner().invoke(app, ["simulate", "--task", "tasks/forage-circle", "--world",
                                   "world/minigrid-doorkey", "--out", str(tmp_path / "s")])
    assert res.exit_code == 2 and not (tmp_path / "s").exists()
    assert "key 'rewards.0.shape': unknown object property" in res.output


def test_earlier_schema_task_files_keep_working_with_one_line_warnings(tmp_path: Path) -> None:
    path = tmp_path / "old.yaml"
    path.write_text("max_actions: 10\n")  # relies on forage's name, rewards and terminate_when
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        task = load_task(path, worlds.get_kind("foraging"))
    assert task.name == "forage" and task.rewards[0].event == "picked"
    msgs = [str(w.message) for w in caught if w.category is FutureWarning]
    assert len(msgs) == len(FORAGE_DEFAULTS) and all("\n" not in m for m in msgs)
    assert msgs[1].startswith(f"{path}: key 'rewards' is unset and takes the forage task's")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_task(config_path("tasks/forage"))  # a complete file: no warning
