"""docs/worlds.md's code blocks are the test: the FrozenLake tutorial (a Gymnasium env through
afford.worlds.gym, its task file, its entry point) runs through check-world, simulate,
learn-conditions and train-policy as written; the corridor code it quotes is still
tests/fake_world.py's."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "worlds.md"
pytest.importorskip("gymnasium.envs.toy_text", reason="gymnasium's toy_text envs are missing")


def _bench() -> object:
    spec = importlib.util.spec_from_file_location("bench_frozen_lake",
                                                  ROOT / "bench" / "frozen_lake.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


bench = _bench()


def test_quoted_corridor_code_is_the_tests_own() -> None:
    source = " ".join((ROOT / "tests" / "fake_world.py").read_text().split())
    quoted = [body for _, attrs, body in bench.blocks(PAGE.read_text())
              if attrs.get("excerpt") == "tests/fake_world.py"]
    assert len(quoted) == 3
    for body in quoted:
        assert " ".join(body.split()) in source, body[:80]


@pytest.fixture
def tutorial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, list[list[str]]]:
    """The page's files in tmp_path, its entry point installed there (on sys.path), cwd there."""
    commands = bench.materialize(PAGE.read_text(), tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    monkeypatch.chdir(tmp_path)
    yield tmp_path, commands
    sys.modules.pop("frozen_lake", None)
    from afford import worlds

    worlds._registered.pop("frozen-lake", None)


def _fast(cmd: list[str]) -> list[str]:
    """A command of the page with smaller sizes (the slow test runs them as written)."""
    out = list(cmd)
    if "--experiences" in out:
        out[out.index("--experiences") + 1] = "600"
    if cmd[1] == "learn-conditions":
        out += ["--ga", "fast-ga.yaml"]
    if cmd[1] == "train-policy":
        out += ["--experiences", "150"]
    return out


def _run(cmd: list[str]) -> str:
    from afford.cli import app

    res = CliRunner().invoke(app, cmd[1:])
    assert res.exit_code == 0, f"{' '.join(cmd)}: {res.output}"
    return res.output


def test_tutorial_runs_every_stage(tutorial: tuple[Path, list[list[str]]]) -> None:
    folder, commands = tutorial
    assert [c[1] for c in commands] == ["check-world", "simulate", "learn-conditions",
                                        "train-policy"]
    assert (folder / "frozen_lake_world-0.1.0.dist-info" / "entry_points.txt").is_file()
    (folder / "fast-ga.yaml").write_text("ga: {population: 20, generations: 20, patience: 5}\n")
    outputs = [_run(_fast(c)) for c in commands]
    assert "world 'frozen-lake': all 7 checks passed" in outputs[0]
    sim = yaml.safe_load((folder / "runs" / "fl-sim" / "config.yaml").read_text())
    assert sim["task"]["name"] == "explore" and sim["task"]["rewards"] == []  # world-neutral
    conds = yaml.safe_load((folder / "runs" / "fl-sim" / "conditions.yaml").read_text())
    assert conds["world"] == "frozen-lake" and conds["actions"] == ["left", "down", "right", "up"]
    train = yaml.safe_load((folder / "runs" / "fl-train" / "config.yaml").read_text())
    assert train["task"]["name"] == "reach-goal"  # the world's own task, by default
    assert (folder / "runs" / "fl-train" / "learning_curve.csv").is_file()


@pytest.mark.slow
def test_tutorial_as_written_reaches_the_goal(tutorial: tuple[Path, list[list[str]]]) -> None:
    """The page's commands as written; seed 0's greedy policy takes the shortest path."""
    folder, commands = tutorial
    for c in commands:
        _run(c)
    assert bench.final_return(folder / "runs" / "fl-train") == pytest.approx(0.9 ** 5, abs=1e-6)
