"""CLI smoke tests: commands run, and user mistakes are one-line errors with exit status 2."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from afford.cli import app
from afford.logs import read_log

runner = CliRunner()


def test_simulate_smoke(tmp_path: Path) -> None:
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--experiences", "40", "--seed", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "experiences per second" in r.output
    assert (out / "config.yaml").exists()
    assert len(read_log(out).experiences) == 40


def test_simulate_expert(tmp_path: Path) -> None:
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--experiences", "30", "--policy", "expert", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert sum(e.reward for e in read_log(out).experiences) >= 5


def test_simulate_bad_policy(tmp_path: Path) -> None:
    r = runner.invoke(app, ["simulate", "--policy", "greedy", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2
    assert "--policy: expected one of ['random', 'expert'], got 'greedy'" in r.output
    assert "Traceback" not in r.output


def test_simulate_bad_config(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("robot:\n  radius: -1\n")
    r = runner.invoke(app, ["simulate", "--config", str(p), "--out", str(tmp_path / "x")])
    assert r.exit_code == 2
    assert "bad.yaml: key 'robot.radius'" in r.output
    assert "Traceback" not in r.output
