"""CLI tests: commands run, options are named alike everywhere, and user mistakes are one-line
errors with exit status 2 that leave the disk untouched."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

import afford
from afford.cli import app
from afford.resources import config_path, shipped_configs

runner = CliRunner()


def _listing(root: Path) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*"))


def _one_line_error(output: str) -> str:
    assert "Traceback" not in output, output
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1, output
    assert lines[0].startswith("error: "), output
    return lines[0]


# ---------------------------------------------------------------------------------------------
# Commands that run
# ---------------------------------------------------------------------------------------------
def test_simulate_smoke(tmp_path: Path) -> None:
    from afford.logs import read_log

    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--experiences", "40", "--seed", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "experiences per second" in r.output
    assert (out / "config.yaml").exists()
    assert len(read_log(out).experiences) == 40


def test_simulate_expert(tmp_path: Path) -> None:
    from afford.logs import read_log

    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--experiences", "30", "--policy", "expert",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert sum(e.reward for e in read_log(out).experiences) >= 5


def test_simulate_default_out_is_a_new_folder_in_runs(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    r = runner.invoke(app, ["simulate", "--experiences", "5", "--world", "world/sparse"])
    assert r.exit_code == 0, r.output
    (run,) = (tmp_path / "runs").iterdir()
    assert run.name.startswith("simulate-") and (run / "experiences.mcap").is_file()


def test_version() -> None:
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0
    assert r.output == f"afford {afford.__version__}\n"


def test_help_lists_every_command() -> None:
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    for cmd in ("simulate", "learn-conditions", "train-policy", "replay", "experiment", "report",
                "config"):
        assert cmd in r.output


@pytest.mark.parametrize(("command", "has", "lacks"), [
    ("simulate", ["--world", "--task", "--experiences", "--seed", "--policy", "--out"],
     ["--config"]),
    ("train-policy", ["--world", "--task", "--conditions", "--representation", "--experiences",
                      "--seed", "--out"], ["--config"]),
    ("learn-conditions", ["--ga", "--out", "--seed", "--convergence"], ["--config", "--world"]),
    ("experiment", ["--workers", "--seeds", "--out", "--full", "--backend"], ["--config"]),
    ("replay", ["--out", "--spawn", "--connect", "--episodes"], []),
])
def test_one_name_per_concept(command: str, has: list[str], lacks: list[str]) -> None:
    r = runner.invoke(app, [command, "--help"])
    assert r.exit_code == 0, r.output
    for opt in has:
        assert opt in r.output, opt
    for opt in lacks:
        assert opt not in r.output, opt


# ---------------------------------------------------------------------------------------------
# afford config
# ---------------------------------------------------------------------------------------------
def test_config_list() -> None:
    r = runner.invoke(app, ["config", "list"])
    assert r.exit_code == 0
    names = r.output.splitlines()
    assert names == [n.removesuffix(".yaml") for n in shipped_configs()]
    assert {"world/foraging", "tasks/forage", "conditions", "experiments/paper"} <= set(names)


@pytest.mark.parametrize("name", [n.removesuffix(".yaml") for n in shipped_configs()])
def test_config_show_prints_the_file_verbatim(name: str) -> None:
    text = config_path(name).read_text(encoding="utf-8")
    for arg in (name, name + ".yaml"):
        r = runner.invoke(app, ["config", "show", arg])
        assert r.exit_code == 0, r.output
        assert r.output == text
    assert "#" in text  # comments included


def test_config_show_unknown_is_a_one_line_error() -> None:
    r = runner.invoke(app, ["config", "show", "nope"])
    assert r.exit_code == 2
    line = _one_line_error(r.output)
    assert "'nope'" in line and "world/foraging" in line and "tasks/forage" in line


def test_shown_config_is_a_usable_world_file(tmp_path: Path) -> None:
    """afford config show world/foraging > my.yaml, edit, pass it back with --world."""
    r = runner.invoke(app, ["config", "show", "world/foraging"])
    my = tmp_path / "my.yaml"
    my.write_text(r.output.replace("radius: ", "radius: -", 1))
    r = runner.invoke(app, ["simulate", "--world", str(my), "--out", str(tmp_path / "x")])
    assert r.exit_code == 2
    assert "my.yaml" in _one_line_error(r.output)
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------------------------------------
# Mistakes: one line, exit status 2, nothing written (cwd = tmp_path, so a default runs/ shows)
# ---------------------------------------------------------------------------------------------
BAD_WORLD = "robot:\n  radius: -1\n"
#: A task whose reward event the foraging world does not have.
BAD_TASK = config_path("tasks/forage").read_text().replace("event: picked", "event: eaten", 1)

MISTAKES: list[tuple[list[str], str]] = [
    (["simulate", "--policy", "nope"], "--policy: expected one of ['random', 'expert'], got 'nope'"),
    (["simulate", "--policy", "greedy", "--out", "x"], "--policy: expected one of"),
    (["simulate", "--seed", "-1"], "--seed: expected an integer >= 0, got -1"),
    (["simulate", "--experiences", "0"], "--experiences: expected an integer >= 1, got 0"),
    (["simulate", "--world", "missing.yaml"], "missing.yaml"),
    (["simulate", "--world", "bad.yaml"], "bad.yaml: key 'robot.radius'"),
    (["simulate", "--world", "folder"], "folder"),
    (["simulate", "--task", "missing.yaml"], "missing.yaml"),
    (["simulate", "--out", "afile"], "--out afile: expected a folder"),
    (["train-policy", "--representation", "nope"], "representation: expected 'acquired', 'expert' or 'discretized:N'"),
    (["train-policy", "--representation", "discretised:10"], "'discretised:10'"),
    (["train-policy", "--representation", "expert", "--seed", "-1"], "--seed: expected"),
    (["train-policy", "--representation", "expert", "--experiences", "0"], "--experiences"),
    (["train-policy", "--representation", "expert", "--world", "bad.yaml"], "bad.yaml"),
    (["train-policy", "--representation", "expert", "--task", "missing.yaml"], "missing.yaml"),
    (["train-policy", "--representation", "expert", "--task", "badtask.yaml"],
     "badtask.yaml: key 'rewards.0.event'"),
    (["simulate", "--task", "badtask.yaml"], "badtask.yaml: key 'rewards.0.event'"),
    (["train-policy", "--representation", "acquired"], "--conditions"),
    (["learn-conditions", "nolog.mcap"], "nolog.mcap"),
    (["learn-conditions", "folder", "--seed", "-1"], "--seed: expected an integer >= 0"),
    (["learn-conditions", "folder", "--ga", "missing.yaml"], "missing.yaml"),
    (["experiment", "--backend", "nope"], "--backend: expected one of ['local', 'serial'], got 'nope'"),
    (["experiment", "--seeds", "0"], "--seeds: expected an integer >= 1"),
    (["experiment", "--workers", "0"], "--workers: expected an integer >= 1"),
    (["experiment", "missing.yaml"], "missing.yaml"),
    (["report", "nope"], "nope"),
]


@pytest.mark.parametrize(("args", "message"), MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_mistakes_are_one_line_errors_and_write_nothing(
        args: list[str], message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text(BAD_WORLD)
    (tmp_path / "badtask.yaml").write_text(BAD_TASK)
    (tmp_path / "folder").mkdir()
    (tmp_path / "afile").write_text("x")
    before = _listing(tmp_path)
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert message in _one_line_error(r.output)
    assert _listing(tmp_path) == before


def test_shipped_config_names_are_accepted_for_config_options(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    from afford.cli import _config

    monkeypatch.chdir(tmp_path)
    assert _config(None, "world/foraging") == config_path("world/foraging")
    assert _config(Path("world/sparse"), "world/foraging") == config_path("world/sparse")
    assert _config(Path("configs/world/sparse.yaml"), "x") == config_path("world/sparse")
    (tmp_path / "world").mkdir()
    (tmp_path / "world" / "sparse.yaml").write_text("{}\n")  # a real file wins
    assert _config(Path("world/sparse.yaml"), "x") == Path("world/sparse.yaml")
    assert _config(Path("other.yaml"), "x") == Path("other.yaml")  # the loader says not found
