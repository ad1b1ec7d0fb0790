"""CLI tests: commands run, options are named alike everywhere, and user mistakes are one-line
errors with exit status 2 that leave the disk untouched."""

from __future__ import annotations

import shutil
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


def test_shell_completion(tmp_path: Path) -> None:
    """--install-completion / --show-completion, and completion itself (click's protocol)."""
    import subprocess

    from conftest import afford_command, cli_env

    r = runner.invoke(app, ["--help"])
    assert "--install-completion" in r.output and "--show-completion" in r.output
    for words, cword, want in (("afford sim", "1", "simulate"),
                               ("afford simulate --wo", "2", "--world")):
        env = {**cli_env(), "_AFFORD_COMPLETE": "complete_bash", "COMP_WORDS": words,
               "COMP_CWORD": cword}
        p = subprocess.run(afford_command(), capture_output=True, text=True, env=env,
                           cwd=tmp_path, timeout=120)
        assert p.returncode == 0 and p.stdout.split() == [want], (p.stdout, p.stderr)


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
    ("experiment", ["--workers", "--seeds", "--out", "--full", "--backend", "--address"],
     ["--config"]),
    ("replay", ["--out", "--spawn", "--connect", "--episodes"], []),
])
def test_one_name_per_concept(command: str, has: list[str], lacks: list[str]) -> None:
    r = runner.invoke(app, [command, "--help"])
    assert r.exit_code == 0, r.output
    for opt in has:
        assert opt in r.output, opt
    for opt in lacks:
        assert opt not in r.output, opt


def _commands() -> list[tuple[list[str], object]]:
    """Every command of the app (nested groups included), with its words after `afford`."""
    import typer.main

    out: list[tuple[list[str], object]] = []

    def walk(words: list[str], cmd: object) -> None:
        out.append((words, cmd))
        for name, sub in sorted(getattr(cmd, "commands", {}).items()):
            walk([*words, name], sub)

    walk([], typer.main.get_command(app))
    return out


#: A metavar: an upper-case word (FILE, DIR, N, SEED, ...), as users of click and argparse know.
METAVAR = r"[A-Z][A-Z0-9_]*"


@pytest.mark.parametrize("words", [w for w, _ in _commands()], ids=lambda w: " ".join(w) or "afford")
def test_help_shows_upper_case_metavars_and_no_python_types(words: list[str]) -> None:
    """`--help` of every command: each value's metavar an upper-case word, in the usage line
    and the option list; no Python type (`<list[Path]>`, `<str>`, `<path>`) anywhere."""
    import re

    r = runner.invoke(app, [*words, "--help"], terminal_width=200)
    assert r.exit_code == 0, r.output
    assert not re.search(r"<[^>\s]+>", r.output), r.output
    usage = r.output.splitlines()[0]
    for piece in re.findall(r"[\[{]([^\]}]+)[\]}]", usage):  # {ARG} / [ARG] of the usage line
        assert re.fullmatch(METAVAR, piece), (usage, piece)
    cmd = dict((tuple(w), c) for w, c in _commands())[tuple(words)]
    for param in cmd.params:  # type: ignore[attr-defined]
        if getattr(param, "is_flag", False) or param.name == "help":
            continue
        assert param.metavar is not None and re.fullmatch(METAVAR, param.metavar), \
            (words, param.name, param.metavar)
        assert param.metavar in r.output, (words, param.metavar)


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
    (["simulate", "--out", "afile/sub"], "--out afile/sub: cannot create it: afile is a file"),
    (["simulate", "--out", ""], "--out: expected a path, got ''"),
    (["simulate", "--out", "."], "not the current folder"),
    (["simulate", "--out", "folder/x", "--seed", "abc"], "Invalid value for '--seed'"),
    (["simulate", "--experiences", "10000000000"], "--experiences: expected an integer <= 1000000"),
    (["simulate", "--seed", "99999999999999999999"], "--seed: expected an integer <= "),
    (["simulate", "--nope"], "No such option: --nope"),
    (["simulate", "--out", "run"], "run: already holds a run (experiences.mcap); use --force"),
    (["simulate", "--out", "notes", "--force"], "notes: not empty and holds no run"),
    (["train-policy", "--representation", "expert", "--out", "run"], "already holds a run"),
    (["train-policy", "--representation", "expert", "--out", "afile/x"], "afile is a file"),
    (["train-policy", "--representation", "nope"], "representation: expected 'acquired', 'expert' or 'discretized:N'"),
    (["train-policy", "--representation", "discretised:10"], "'discretised:10'"),
    (["train-policy", "--representation", "expert", "--seed", "-1"], "--seed: expected"),
    (["train-policy", "--representation", "expert", "--experiences", "0"], "--experiences"),
    (["train-policy", "--representation", "expert", "--world", "bad.yaml"], "bad.yaml"),
    (["train-policy", "--representation", "expert", "--task", "missing.yaml"], "missing.yaml"),
    (["train-policy", "--representation", "expert", "--task", "badtask.yaml"],
     "badtask.yaml: key 'rewards.0.event'"),
    (["simulate", "--task", "badtask.yaml"], "badtask.yaml: key 'rewards.0.event'"),
    # a task of another world: foraging has no reward of its own (a run paying 0 throughout)
    (["train-policy", "--representation", "expert", "--task", "tasks/minigrid-doorkey"],
     "minigrid-doorkey.yaml: key 'rewards.0.event': the foraging world has no reward of its "
     "own, so event 'world' never fires; expected one of ['picked', 'dropped', 'action']"),
    (["simulate", "--task", "tasks/minigrid-explore"], "the foraging world has no reward"),
    (["train-policy", "--representation", "acquired"], "--conditions"),
    (["learn-conditions", "nolog.mcap"], "nolog.mcap"),
    (["learn-conditions", "folder", "--seed", "-1"], "--seed: expected an integer >= 0"),
    (["learn-conditions", "folder", "--ga", "missing.yaml"], "missing.yaml"),
    (["experiment", "--backend", "nope"], "--backend: expected one of ['local', 'serial', 'ray'], got 'nope'"),
    (["experiment", "--seeds", "0"], "--seeds: expected an integer >= 1"),
    (["experiment", "--workers", "0"], "--workers: expected an integer >= 1"),
    (["experiment", "missing.yaml"], "missing.yaml"),
    (["experiment", "--out", "afile/x"], "afile is a file"),
    (["experiment", "--out", "run"], "run: not empty and holds no experiment.yaml"),
    (["experiment", "--seeds", "100000"], "--seeds: expected an integer <= 1000"),
    (["experiment", "--workers", "100000"], "--workers: expected an integer <= "),
    (["learn-conditions", "run"], "run/conditions.yaml: already exists; use --force"),
    # the inputs are checked before the outputs: a file that is no log, beside a conditions.yaml
    (["learn-conditions", "run/config.yaml"], "run/config.yaml: not an MCAP file"),
    (["learn-conditions", "run", "folder"], "folder: not a run folder"),
    (["train-policy", "--representation", "expert", "--world", "bad.yaml", "--out", "run"],
     "bad.yaml"),
    (["train-policy", "--representation", "nope", "--out", "run"], "representation: expected"),
    (["simulate", "--task", "badtask.yaml", "--out", "run"], "badtask.yaml: key 'rewards.0.event'"),
    (["learn-conditions", "run", "--out", "folder"], "--out folder: expected a file name"),
    (["learn-conditions", "run", "--out", "afile/c.yaml"], "afile is a file"),
    (["learn-conditions"], "Missing argument 'LOGS'"),
    (["replay", "run"], "run/replay.rrd: already exists; use --force"),
    (["replay", "run", "--out", "folder"], "expected a .rrd file name"),
    (["replay", "run", "--out", "x.rrd/"], "expected a .rrd file name, got a folder name"),
    (["replay", "run", "--out", "afile/x.rrd"], "afile is a file"),
    (["replay", "run", "--episodes", ""], "--episodes: expected a value"),
    (["replay", "run", "--episodes", "0-" + "9" * 40], "--episodes: expected episode numbers up to"),
    (["replay", "run", "--episodes", "1," * 600], "--episodes: expected at most 1000 characters"),
    (["replay", "run", "--connect", ""], "--connect: expected a value"),
    (["report", "nope"], "nope"),
    (["nope"], "No such command 'nope'"),
]


@pytest.mark.parametrize(("args", "message"), MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_mistakes_are_one_line_errors_and_write_nothing(
        args: list[str], message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        small_log: Path) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text(BAD_WORLD)
    (tmp_path / "badtask.yaml").write_text(BAD_TASK)
    (tmp_path / "folder").mkdir()
    (tmp_path / "afile").write_text("x")
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "todo.txt").write_text("not a run")
    (tmp_path / "run").mkdir()  # a run folder: the inputs are checked, then the outputs
    shutil.copy(small_log / "experiences.mcap", tmp_path / "run" / "experiences.mcap")
    for name in ("conditions.yaml", "replay.rrd", "config.yaml"):
        (tmp_path / "run" / name).write_text("x")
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


# ---------------------------------------------------------------------------------------------
# Nothing is lost: outputs appear whole, an existing run is replaced only with --force
# ---------------------------------------------------------------------------------------------
def _hidden(root: Path) -> list[str]:
    return sorted(p.name for p in root.rglob(".*"))


def test_simulate_into_a_run_refuses_and_force_replaces_it_whole(tmp_path: Path) -> None:
    from afford.logs import read_log

    run = tmp_path / "run"
    assert runner.invoke(app, ["simulate", "--experiences", "12", "--out", str(run)]).exit_code == 0
    r = runner.invoke(app, ["learn-conditions", str(run), "--seed", "1"])
    assert r.exit_code == 0, r.output
    assert (run / "conditions.yaml").is_file()
    before = _listing(tmp_path)
    r = runner.invoke(app, ["simulate", "--experiences", "7", "--seed", "3", "--out", str(run)])
    assert r.exit_code == 2
    assert _one_line_error(r.output) == (f"error: {run}: already holds a run (experiences.mcap); "
                                         f"use --force to replace it")
    assert _listing(tmp_path) == before
    r = runner.invoke(app, ["simulate", "--experiences", "7", "--seed", "3", "--out", str(run),
                            "--force"])
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in run.iterdir()) == ["config.yaml", "experiences.mcap"]
    assert len(read_log(run).experiences) == 7  # the old conditions.yaml went with the old log
    assert _hidden(tmp_path) == []


def test_a_failed_run_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An error (or Ctrl-C) in the middle of a run removes its temporary folder and the folders
    made for it; the CLI says so in one line."""
    import afford.simulate

    real = afford.simulate.run_episode
    calls = []

    def flaky(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 3:
            raise exc
        return real(*args, **kwargs)

    monkeypatch.setattr(afford.simulate, "run_episode", flaky)
    for exc, code, line in ((KeyboardInterrupt(), 130, "interrupted; "),  # noqa: B007 (flaky reads exc)
                            (PermissionError(13, "Permission denied", "x.mcap"), 1,
                             "error: x.mcap: Permission denied")):
        calls.clear()
        out = tmp_path / "a" / "b" / "run"
        r = runner.invoke(app, ["simulate", "--experiences", "500", "--out", str(out)])
        assert r.exit_code == code, r.output
        assert "Traceback" not in r.output and r.output.strip().startswith(line), r.output
        assert len(r.output.strip().splitlines()) == 1, r.output
        assert list(tmp_path.iterdir()) == []  # no run, no temporary folder, no a/b


def test_a_killed_run_leaves_a_salvageable_temporary_folder(tmp_path: Path) -> None:
    """SIGKILL cannot be cleaned up after: the run stays in .RUN.tmp-XXXXXXXX (never in RUN),
    its log can be salvaged, and the next run into RUN warns about it."""
    import signal
    import subprocess
    import sys
    import time

    from afford.logs import read_log

    proc = subprocess.Popen([sys.executable, "-m", "afford.cli", "simulate", "--experiences",
                             "100000", "--out", "run"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    tmp: list[Path] = []
    while time.monotonic() < deadline:
        tmp = list(tmp_path.glob(".run.tmp-*/experiences.mcap"))
        if tmp and tmp[0].stat().st_size > 30_000:
            break
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert tmp and not (tmp_path / "run").exists()
    with pytest.warns(UserWarning, match="truncated"):
        log = read_log(tmp[0], policy="salvage")
    assert log.experiences
    r = subprocess.run([sys.executable, "-m", "afford.cli", "simulate", "--experiences", "5",
                        "--out", "run"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "left by a killed run into run (or one still running); salvage" in r.stderr
    assert tmp[0].exists()  # never deleted for the user


def test_learn_conditions_replaces_only_with_force_and_never_mixes(tmp_path: Path) -> None:
    run = tmp_path / "run"
    assert runner.invoke(app, ["simulate", "--experiences", "40", "--out", str(run)]).exit_code == 0
    fast = tmp_path / "ga.yaml"
    fast.write_text("ga:\n  population: 10\n  generations: 3\n  patience: 2\n")
    base = ["learn-conditions", str(run), "--ga", str(fast)]
    assert runner.invoke(app, [*base, "--convergence"]).exit_code == 0
    assert {"conditions.yaml", "conditions_config.yaml", "convergence.csv",
            "convergence.png"} <= {p.name for p in run.iterdir()}
    before = _listing(tmp_path)
    r = runner.invoke(app, base)
    assert r.exit_code == 2 and "already exists; use --force" in _one_line_error(r.output)
    assert _listing(tmp_path) == before
    r = runner.invoke(app, [*base, "--force"])  # without --convergence: the old figure goes
    assert r.exit_code == 0, r.output
    assert not (run / "convergence.csv").exists() and not (run / "convergence.png").exists()
    # another name in the same folder gets side files of its own
    r = runner.invoke(app, [*base, "--out", str(run / "c2.yaml")])
    assert r.exit_code == 0, r.output
    assert (run / "c2_config.yaml").is_file() and (run / "conditions_config.yaml").is_file()
    assert _hidden(tmp_path) == []


def test_train_policy_and_replay_force(tmp_path: Path) -> None:
    run = tmp_path / "t"
    args = ["train-policy", "--representation", "expert", "--experiences", "20", "--out", str(run)]
    assert runner.invoke(app, args).exit_code == 0
    assert runner.invoke(app, ["replay", str(run)]).exit_code == 0
    r = runner.invoke(app, ["replay", str(run)])
    assert r.exit_code == 2 and "replay.rrd: already exists; use --force" in r.output
    assert runner.invoke(app, ["replay", str(run), "--force"]).exit_code == 0
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "already holds a run (experiences.mcap)" in r.output
    assert runner.invoke(app, [*args, "--force"]).exit_code == 0
    assert not (run / "replay.rrd").exists()  # replaced whole: the old recording went too
    assert _hidden(tmp_path) == []


def test_episodes_are_intervals() -> None:
    import time

    from afford.replay import parse_episodes

    t0 = time.perf_counter()
    keep = parse_episodes("0-200000000000, 7")
    assert keep is not None and 199_999_999_999 in keep and 200_000_000_001 not in keep
    assert len(keep) == 200_000_000_001 and time.perf_counter() - t0 < 0.1
    assert parse_episodes("5,1-3,2-4") == {1, 2, 3, 4, 5}


def test_a_failed_experiment_job_leaves_no_finished_looking_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import afford.simulate
    from afford.experiment import run_job
    from afford.jobs import Job, is_done

    def boom(*args: object, **kwargs: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(afford.simulate, "run_episode", boom)
    job = Job("simulate", "exploration", str(tmp_path / "jobs" / "exploration"), {
        "world": str(config_path("world/foraging")), "task": str(config_path("tasks/forage-explore")),
        "policy": "random", "seed": 0, "experiences": 10})
    res = run_job(job)
    assert not res.ok and "boom" in res.error
    assert [p.name for p in job.path.iterdir()] == ["error.txt"] and not is_done(job)
    assert _hidden(tmp_path) == []


def test_an_unexpected_error_surfaces_as_itself(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """An exception the CLI does not expect (a bug) propagates as itself: the handler for
    usage errors must not fail on its own (typer 0.29's vendored click has no ``Abort``)."""
    import afford.simulate

    def boom(*_a: object, **_k: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(afford.simulate, "run_simulate", boom)
    with pytest.raises(RuntimeError, match="boom"):
        app(["simulate", "--experiences", "5", "--out", str(tmp_path / "r")])
