"""``afford experiment SUITE``: several experiments into one folder, one stacked summary."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml

from afford.errors import ConfigError
from afford.resources import config_dir
from afford.suite import is_suite, load_suite, run_suite

CONFIG_DIR = config_dir()


def _tiny_experiment(tmp: Path, name: str, seed: int) -> Path:
    task = yaml.safe_load((CONFIG_DIR / "tasks" / "forage.yaml").read_text())
    task["evaluation"] = {"every": 5, "episodes": 2, "seed": 1000000}
    task["learning"]["experiences"] = 10
    (tmp / f"{name}-task.yaml").write_text(yaml.safe_dump(task))
    cfg = {"name": name, "world": str(CONFIG_DIR / "world" / "foraging.yaml"),
           "conditions": str(CONFIG_DIR / "conditions.yaml"),
           "exploration": {"experiences": 100, "seed": seed}, "figure1": {"enabled": False},
           "tasks": [f"{name}-task.yaml"], "reference": {"forage": "expert"},
           "representations": ["expert"], "seeds": 3}
    (tmp / f"{name}.yaml").write_text(yaml.safe_dump(cfg))
    return tmp / f"{name}.yaml"


def test_a_suite_runs_each_experiment_and_stacks_their_summaries(tmp_path: Path) -> None:
    _tiny_experiment(tmp_path, "one", 0)
    _tiny_experiment(tmp_path, "two", 1)
    (tmp_path / "suite.yaml").write_text(yaml.safe_dump(
        {"name": "s", "experiments": ["one.yaml", "two.yaml"], "seeds": 1}))
    assert is_suite(tmp_path / "suite.yaml") and not is_suite(tmp_path / "one.yaml")
    cfg, experiments = load_suite(tmp_path / "suite.yaml")
    out = tmp_path / "out"
    run_suite(cfg, experiments, out, workers=1, backend="serial")
    rows = list(csv.reader((out / "summary.csv").open()))
    assert rows[0][0] == "experiment" and rows[0][1:] == next(csv.reader(
        (out / "one" / "summary.csv").open()))
    assert [r[0] for r in rows[1:]] == ["one", "two"]
    assert [r[3] for r in rows[1:]] == ["1"] * 2  # the suite's seeds override each experiment's
    for name in ("one", "two"):
        assert (out / name / "results.json").is_file()
        assert f"## {name}" in (out / "summary.md").read_text()


def test_a_suite_with_two_experiments_of_one_name_is_refused(tmp_path: Path) -> None:
    _tiny_experiment(tmp_path, "one", 0)
    (tmp_path / "suite.yaml").write_text(yaml.safe_dump({"experiments": ["one.yaml"] * 2}))
    with pytest.raises(ConfigError, match=r"key 'experiments.1': two experiments named 'one'"):
        load_suite(tmp_path / "suite.yaml")


def test_the_shipped_suite_names_every_shipped_task() -> None:
    """Every shipped world's tasks (not exploration) are in the suite, with their ablations."""
    _, experiments = load_suite(CONFIG_DIR / "experiments" / "suite.yaml")
    in_suite = {t.resolve() for e in experiments for t in e.tasks}
    shipped = {p.resolve() for p in (CONFIG_DIR / "tasks").glob("*.yaml")
               if "explore" not in p.name}
    ablations = {p.resolve() for p in (CONFIG_DIR / "tasks" / "ablations").glob("*.yaml")}
    assert shipped <= in_suite
    assert ablations <= in_suite
