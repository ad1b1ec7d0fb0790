"""``afford replay``: recordings verify with Rerun's own tools, have the expected entities, and
user mistakes / unreachable viewers are one-line messages."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import shutil
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from afford.cli import app
from afford.errors import AffordError
from afford.logs import LogWriter, read_log
from afford.replay import (
    ENTITY_PATHS,
    GRAPH_PATHS,
    Folding,
    drop_position,
    parse_episodes,
    run_replay,
)

runner = CliRunner()
RERUN = str(Path(sys.executable).parent / "rerun")
SPLIT_AT = 60


def quiet() -> Console:
    return Console(file=open("/dev/null", "w"), width=200)  # noqa: SIM115


def label(holding: bool, visible: bool, size: float | None, after_split: bool) -> str:
    """A tiny hand-made internal state: holding/visible bits; '01' split by size at SPLIT_AT."""
    base = f"{int(holding)}{int(visible)}"
    if base == "01" and after_split and size is not None:
        return f"01:{int(size <= 250)}"
    return base


def fabricate_train_run(src: Path, dst: Path, flush_every: int = 10) -> Path:
    """Copy a simulate log into a train-policy-like run folder with states and learning curve."""
    log = read_log(src)
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy(src / "config.yaml", dst / "config.yaml")
    md = dict(log.metadata)
    md["afford"] = {**md["afford"], "kind": "train-policy"}
    with LogWriter(dst / "experiences.mcap", metadata=md, handle_signals=False,
                   flush_every=flush_every) as w:
        traj = {(t["episode"], t["step"]): t for t in log.trajectories}
        starts = {e["episode"]: e for e in log.episodes if e["event"] == "start"}
        ends = {e["episode"]: e for e in log.episodes if e["event"] == "end"}
        cur = -1
        for i, e in enumerate(log.experiences):
            if e.episode != cur:
                if cur in ends:
                    w.episode(ends[cur])
                cur = e.episode
                w.episode(starts[cur])
            after = i >= SPLIT_AT
            s = label(e.src.holding, bool(e.src.visible),
                      e.src.closest.size if e.src.closest else None, after)
            d = label(e.dest.holding, bool(e.dest.visible),
                      e.dest.closest.size if e.dest.closest else None, after)
            t = traj[(e.episode, e.step)]
            w.trajectory(e.episode, e.step, e.action,
                         list(zip(t["t"], t["x"], t["y"], t["theta"], strict=True)))
            w.experience(dataclasses.replace(e, src_state=s, dest_state=d))
        if cur in ends:
            w.episode(ends[cur])
    states = ["00", "01:0", "01:1", "10", "11"]
    ss = {
        "representation": "acquired", "actions": ["find", "goto", "pick", "drop"], "gamma": 0.9,
        "states": [{"label": s, "visits": 10, "greedy": "find", "V": 0.5,
                    "Q": {a: 0.5 for a in ("find", "goto", "pick", "drop")}, "terminal": False}
                   for s in states],
        "transitions": [{"src": "00", "action": "find", "dest": "01:0", "count": 3, "prob": 1.0,
                         "mean_reward": 0.0}],
        "splits": [{"state": "01", "action": "pick", "kind": "value", "rule": "size(x) <= 250",
                    "coverage": 0.9, "experience": SPLIT_AT, "children": ["01:0", "01:1"]}],
    }
    (dst / "state_space.json").write_text(json.dumps(ss))
    with open(dst / "learning_curve.csv", "w", newline="") as f:
        cw = csv.writer(f)
        cw.writerow(["experiences", "states_visited", "eval_return", "eval_ci_low",
                     "eval_ci_high", "splits"])
        for n in (25, 50, 100, 150):
            cw.writerow([n, 4, 0.1 * n / 25, 0.05, 0.3, int(n >= SPLIT_AT)])
    return dst


def verify(path: Path) -> None:
    r = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr + r.stdout


def entity_paths(path: Path) -> set[str]:
    r = subprocess.run([RERUN, "rrd", "stats", str(path)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    return {m.group(1).lstrip("/") for m in re.finditer(r"^(/\S+): \d+$", r.stdout, re.M)}


@pytest.fixture(scope="module")
def train_run(small_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return fabricate_train_run(small_log, tmp_path_factory.mktemp("train") / "run")


def test_replay_simulate_run(small_log: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(small_log, run)
    s = run_replay(run, console=quiet())
    assert s.path == run / "replay.rrd" and s.path.exists()
    assert s.experiences == 150
    assert not list(run.glob(".*tmp*")), "temporary file left behind"
    verify(s.path)
    paths = entity_paths(s.path)
    assert set(ENTITY_PATHS) <= paths
    assert not set(GRAPH_PATHS) & paths


def test_replay_train_run(train_run: Path) -> None:
    s = run_replay(train_run, console=quiet())
    verify(s.path)
    paths = entity_paths(s.path)
    assert set(ENTITY_PATHS) | set(GRAPH_PATHS) <= paths
    assert {"metrics/learning/eval_return", "metrics/states/states_visited",
            "metrics/states/splits"} <= paths
    assert s.graph_states == 5


def test_bare_log(small_log: Path, tmp_path: Path) -> None:
    log = tmp_path / "foo.mcap"
    shutil.copy(small_log / "experiences.mcap", log)
    s = run_replay(log, console=quiet())
    assert s.path == tmp_path / "foo.rrd"
    verify(s.path)


def test_episode_filter_and_out(small_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "sub" / "few.rrd"
    s = run_replay(small_log, out=out, episodes="0-1,3", console=quiet())
    want = sum(1 for e in read_log(small_log).experiences if e.episode in (0, 1, 3))
    assert s.experiences == want and s.episodes == 3
    verify(out)


def test_parse_episodes() -> None:
    assert parse_episodes("0-2, 7") == {0, 1, 2, 7}
    assert parse_episodes(None) is None
    for bad in ("a", "3-1", "1,,2", "-1"):
        with pytest.raises(AffordError, match="--episodes"):
            parse_episodes(bad)


def test_folding() -> None:
    f = Folding([{"state": "a", "experience": 10, "children": ["a:0", "a:1"]},
                 {"state": "a:1", "experience": 20, "children": ["a:1:0", "a:1:1"]}])
    assert f.at("a:1:0", 5) == "a"
    assert f.at("a:1:0", 15) == "a:1"
    assert f.at("a:1:0", 25) == "a:1:0"
    assert f.at("b", 0) == "b"


def test_drop_position_matches_world(foraging) -> None:  # type: ignore[no-untyped-def]
    """The re-derived drop position equals where the simulator put the object."""
    import numpy as np

    from afford.world import World

    world = World(foraging)
    world.reset(np.random.default_rng(5), start_holding=True)
    held = world.held
    assert held is not None
    others = [o.layout() for o in world.objects.values()]
    p = world.pose
    obj = world.release()
    assert obj is not None
    x, y = drop_position(held.layout(), p.x, p.y, p.theta, foraging.robot.radius,
                         foraging.arena.width, foraging.arena.height, others)
    assert (x, y) == pytest.approx((obj.x, obj.y))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_connect_nothing_listening(small_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "c.rrd"
    port = free_port()
    t0 = time.perf_counter()
    r = runner.invoke(app, ["replay", str(small_log), "--out", str(out), "--connect",
                            f"rerun+http://127.0.0.1:{port}/proxy"])
    assert time.perf_counter() - t0 < 5.0
    assert r.exit_code == 0, r.output
    line = [ln for ln in r.output.splitlines() if "no Rerun viewer listening" in ln]
    assert len(line) == 1 and f"rerun+http://127.0.0.1:{port}/proxy" in line[0]
    assert "wrote the file only" in line[0]
    verify(out)


def test_spawn_headless(small_log: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    out = tmp_path / "s.rrd"
    r = runner.invoke(app, ["replay", str(small_log), "--out", str(out), "--spawn"])
    assert r.exit_code == 0, r.output
    assert "viewer:" in r.output and out.exists()


def test_truncated_log(train_run: Path, tmp_path: Path) -> None:
    run = tmp_path / "cut"
    shutil.copytree(train_run, run)
    data = (run / "experiences.mcap").read_bytes()
    (run / "experiences.mcap").write_bytes(data[: len(data) * 2 // 3])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = run_replay(run, console=quiet())
    assert any("truncated" in str(w.message) for w in caught)
    assert s.truncated and 0 < s.experiences < 150
    verify(s.path)


def test_cli_not_a_run(tmp_path: Path) -> None:
    r = runner.invoke(app, ["replay", str(tmp_path)])
    assert r.exit_code == 2
    assert "not a run folder" in r.output
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_cli_bad_episodes(small_log: Path, tmp_path: Path) -> None:
    r = runner.invoke(app, ["replay", str(small_log), "--out", str(tmp_path / "x.rrd"),
                            "--episodes", "x-y"])
    assert r.exit_code == 2
    assert "--episodes" in r.output and len(r.output.strip().splitlines()) == 1
