"""``afford replay``.

The pure timeline builder is tested on small hand-made logs (no simulator, no rerun): objects
leave the arena when picked and come back where the log says they were dropped (or, in old logs
without events, at the gripper point), the held object, paths, rewards and text follow the
experiences, and the world's config comes from the registry with its model's defaults. The end
to end tests simulate a short run and replay it: recordings verify with Rerun's own tools, have
the expected entities, and user mistakes / unreachable viewers are one-line messages.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import re
import shutil
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel
from rich.console import Console

from afford.errors import AffordError
from afford.logs import Log, LogWriter, read_log
from afford.replay import (
    ENTITY_PATHS,
    GRAPH_PATHS,
    Folding,
    ReplayWorld,
    Timeline,
    build_timeline,
    load_run,
    parse_episodes,
    resolve_world,
    run_replay,
)
from afford.types import Experience, JSONDict
from afford.worlds.drawing import Drawing
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.drawing import ForagingDrawing
from afford.worlds.foraging.objects import WorldObject
from afford.worlds.foraging.types import SKILLS, HeldObject, Pose, Snapshot

RERUN = str(Path(sys.executable).parent / "rerun")
SPLIT_AT = 60
ROBOT_R = 150.0


# ------------------------------------------------------------------------ a hand-made log
RED: JSONDict = {"id": 1, "color": "red", "shape": "circle", "size": 200.0, "x": 1400.0,
                 "y": 1000.0, "angle": 0.0}
BLUE: JSONDict = {"id": 2, "color": "blue", "shape": "square", "size": 300.0, "x": 2000.0,
                  "y": 2000.0, "angle": 0.5}
DROPPED_AT: JSONDict = {**RED, "x": 1520.0, "y": 1180.0, "angle": 0.3}  # where the world put it


def snap(t: float, x: float, y: float, theta: float, held: JSONDict | None = None) -> Snapshot:
    h = None if held is None else HeldObject(id=held["id"], color=held["color"],
                                             shape=held["shape"], size=held["size"])
    return Snapshot(t=t, pose=Pose(x, y, theta), sonar=(), holding=h is not None, held=h)


def exp(step: int, action: str, src: Snapshot, dest: Snapshot, reward: float = 0.0,
        outcome: str = "success", **kw: Any) -> Experience:
    return Experience(episode=0, step=step, action=action, outcome=outcome, degree=1.0,
                      reward=reward, src=src, dest=dest, t_start=src.t, t_end=dest.t,
                      terminated=False, truncated=False, **kw)


def traj(step: int, action: str, src: Snapshot, dest: Snapshot,
         events: list[JSONDict] | None) -> JSONDict:
    t: JSONDict = {"episode": 0, "step": step, "action": action, "t": [src.t, dest.t],
                   "x": [src.pose.x, dest.pose.x], "y": [src.pose.y, dest.pose.y],
                   "theta": [src.pose.theta, dest.pose.theta]}
    if events is not None:
        t["events"] = events
    return t


def hand_log(with_events: bool = True, labels: bool = False) -> Log:
    """One episode: goto the red circle, pick it, turn, drop it, find."""
    s0 = snap(0.0, 1000.0, 1000.0, 0.0)
    s1 = snap(2.0, 1150.0, 1000.0, 0.0)
    s2 = snap(3.0, 1150.0, 1000.0, 0.0, held=RED)
    s3 = snap(4.0, 1150.0, 1000.0, 0.8, held=RED)
    s4 = snap(5.0, 1150.0, 1000.0, 0.8)
    s5 = snap(7.0, 1150.0, 1000.0, 1.6)
    steps = [("goto", s0, s1, 0.0, []), ("pick", s1, s2, 1.0, [{"kind": "picked", "object": RED}]),
             ("find", s2, s3, 0.0, []),
             ("drop", s3, s4, 0.0, [{"kind": "dropped", "object": DROPPED_AT}]),
             ("find", s4, s5, 0.0, [])]
    lab = ["00", "01", "10", "10", "00", "00"]
    exps = [exp(k, a, s, d, r, **({"src_state": lab[k], "dest_state": lab[k + 1]} if labels
                                  else {})) for k, (a, s, d, r, _) in enumerate(steps)]
    trajs = [traj(k, a, s, d, ev if with_events else None) for k, (a, s, d, _, ev)
             in enumerate(steps)]
    layout = {"arena": {"width": 3000.0, "height": 3000.0},
              "robot": {"x": 1000.0, "y": 1000.0, "theta": 0.0, "radius": ROBOT_R},
              "objects": [RED, BLUE], "held": None}
    episodes = [{"episode": 0, "event": "start", "t": 0.0, "seed": 0, "layout": layout},
                {"episode": 0, "event": "end", "t": 7.0, "return": 1.0, "length": 5}]
    return Log(path=Path("hand.mcap"), experiences=exps, trajectories=trajs, episodes=episodes,
               metadata={"afford": {"world": "foraging"}})


def foraging_world(drawing: Drawing | None = None) -> ReplayWorld:
    return ReplayWorld(name="foraging", config=ForagingConfig(), skills=SKILLS,
                       drawing=drawing if drawing is not None else ForagingDrawing())


def objects_at(tl: Timeline) -> list[tuple[int | None, dict[int, JSONDict]]]:
    return [(r.exp, {int(o["id"]): o for o in r.items}) for r in tl.objects]


# ------------------------------------------------------------------------ timeline (pure)
def test_drawing_protocol_reuses_world_geometry() -> None:
    d = ForagingDrawing()
    assert isinstance(d, Drawing)
    for o in (RED, BLUE, {**RED, "shape": "triangle", "angle": 1.0}):
        w = WorldObject(**o)
        pts = d.outline(o)
        assert np.allclose(pts[:-1], w.outline()) and np.allclose(pts[0], pts[-1])
        assert d.radius(o) == pytest.approx(w.radius)
    assert d.color(RED) == (220, 50, 47) and d.color({"color": "mauve"}) == (160, 160, 160)


def test_objects_follow_logged_events() -> None:
    """Picked: the object leaves the arena. Dropped: it is back where the log says."""
    tl = build_timeline(hand_log(), foraging_world())
    rows = objects_at(tl)
    assert [r[0] for r in rows] == [None, 0, 1, 3]  # episode start, first experience, changes
    assert set(rows[0][1]) == {1, 2} and set(rows[1][1]) == {1, 2}
    assert set(rows[2][1]) == {2}  # picked
    assert rows[3][1][1] == DROPPED_AT and rows[3][1][2] == BLUE  # dropped where logged
    strips = tl.objects[3].strips
    centre = strips[list(rows[3][1]).index(1)][:-1].mean(axis=0)
    assert centre == pytest.approx((DROPPED_AT["x"], DROPPED_AT["y"]), abs=1e-6)
    assert list(rows[3][1]) == [2, 1] and tl.objects[3].colors == [(38, 110, 220), (220, 50, 47)]
    held = [(r.exp, [o["id"] for o in r.items]) for r in tl.held]
    assert held == [(None, []), (0, []), (1, [1]), (3, [])]
    # held object drawn in the robot frame, just in front of the robot
    assert tl.held[2].strips[0][:-1].mean(axis=0) == pytest.approx((ROBOT_R + 100.0, 0.0))


def test_old_log_drop_at_gripper_point() -> None:
    """No events: picks and drops are inferred; a drop is drawn at the gripper point."""
    tl = build_timeline(hand_log(with_events=False), foraging_world())
    rows = objects_at(tl)
    assert [r[0] for r in rows] == [None, 0, 1, 3]
    assert set(rows[2][1]) == {2}
    red = rows[3][1][1]
    assert (red["x"], red["y"], red["angle"]) == pytest.approx(
        (1150.0 + ROBOT_R * math.cos(0.8), 1000.0 + ROBOT_R * math.sin(0.8), 0.8))


def test_paths_poses_series_and_text() -> None:
    tl = build_timeline(hand_log(), foraging_world())
    assert tl.experiences == 5 and tl.episodes == 1 and tl.graph is None
    assert tl.scenery is not None and tl.scenery.extent == (0.0, 0.0, 3000.0, 3000.0)
    cone = tl.scenery.sensors[0].points
    assert np.hypot(*cone[1]) == pytest.approx(4000.0)  # the model's camera range default
    paths = [r for r in tl.trajectory if r.exp is not None]
    assert [r.exp for r in paths] == [0, 1, 2, 3, 4]
    assert paths[0].colors == [ForagingDrawing().action_color("goto")]
    assert tl.poses is not None and len(tl.poses.sim) == 1 + 2 * 5
    assert tl.pose_ends is not None and tl.pose_ends.exp is not None
    assert list(tl.pose_ends.exp) == [0, 1, 2, 3, 4]
    assert tl.pose_ends.theta[-1] == pytest.approx(1.6)
    assert list(tl.series["metrics/rewards/reward"].values) == [0, 1, 0, 0, 0]
    ret = tl.series["metrics/rewards/episode_return"]
    assert list(ret.exp) == [4] and list(ret.values) == [1.0] and list(ret.sim) == [7.0]
    assert tl.series_paths == ["metrics/rewards/reward", "metrics/rewards/episode_return"]
    assert tl.experience_log.text[1] == "#1 ep 0 step 1: pick success r=1"
    assert tl.episode_log.text == ["episode 0 starts: 2 objects",
                                   "episode 0 ends: return 1, 5 actions"]


def test_episodes_laid_end_to_end_and_filtered() -> None:
    log = hand_log()
    second = [dataclasses.replace(e, episode=1) for e in log.experiences]
    log.experiences += second
    log.trajectories += [{**t, "episode": 1} for t in log.trajectories]
    log.episodes += [{**ev, "episode": 1} for ev in log.episodes]
    tl = build_timeline(log, foraging_world())
    assert tl.experiences == 10 and tl.episodes == 2
    assert tl.experience_log.sim[5] == pytest.approx(7.0 + 2.0)  # episode 1 starts at 7 s
    only = build_timeline(log, foraging_world(), keep={1})
    assert only.experiences == 5 and only.experience_log.exp[0] == 5
    assert [r.exp for r in only.objects] == [None, 5, 6, 8]


def test_graph_and_learning_series() -> None:
    ss = {"states": [{"label": s, "visits": 3, "greedy": "find", "V": 0.5} for s in ("00", "01",
                                                                                      "10")],
          "transitions": [{"src": "00", "action": "goto", "dest": "01", "count": 1}],
          "splits": []}
    curve = [{"experiences": 2.0, "eval_return": 0.5, "eval_ci_low": 0.1, "eval_ci_high": 0.9}]
    tl = build_timeline(hand_log(labels=True), foraging_world(), state_space=ss, curve=curve)
    assert tl.graph is not None and tl.graph.states == 3
    assert len(tl.graph.highlight) == 5 and tl.graph.snapshots[0].exp == 0
    assert list(tl.series["metrics/learning/eval_return"].exp) == [1]
    assert list(tl.series["metrics/states/states_visited"].values) == [2, 3, 3, 3, 3]
    assert list(tl.series["metrics/states/splits"].values) == [0] * 5


def test_world_without_drawing() -> None:
    world = dataclasses.replace(foraging_world(), drawing=None)
    tl = build_timeline(hand_log(), world)
    assert tl.scenery is None and not tl.objects and tl.poses is None
    assert tl.experiences == 5 and "metrics/rewards/reward" in tl.series


class ToyConfig(BaseModel):
    width: float = 10.0
    depth: int = 3


def test_world_config_from_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """The log's world kind gives the config model: defaults filled in, stale keys dropped."""
    import types

    import afford.worlds as worlds

    toy = types.SimpleNamespace(name="toy", config=ToyConfig, drawing=None, skills=("a", "b"))
    monkeypatch.setattr(worlds, "_registered", {**worlds._registered, "toy": toy})
    log = hand_log()
    log.metadata = {"afford": {"world": "toy"}}
    w = resolve_world(log, {"world": {"width": 4.0, "episode": {"max_actions": 3}}})
    assert (w.name, w.config, w.drawing, w.skills) == ("toy", ToyConfig(width=4.0), None,
                                                        ("a", "b"))
    with pytest.warns(UserWarning, match="defaults"):
        assert resolve_world(log, {"world": {"width": "wide"}}).config == ToyConfig()


# ------------------------------------------------------------------------ end to end
def invoke(args: list[str]) -> Any:
    from typer.testing import CliRunner

    from afford.cli import app

    return CliRunner().invoke(app, args)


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
                         list(zip(t["t"], t["x"], t["y"], t["theta"], strict=True)),
                         events=t.get("events"))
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
    screen = io.StringIO()
    s = run_replay(run, console=Console(file=screen, force_terminal=True, width=120))
    assert "━" in screen.getvalue()  # the progress bar ran
    assert "replay: 150 experiences in" in screen.getvalue()
    assert s.path == run / "replay.rrd" and s.path.exists()
    assert s.experiences == 150
    assert not list(run.glob(".*tmp*")), "temporary file left behind"
    verify(s.path)
    paths = entity_paths(s.path)
    assert set(ENTITY_PATHS) <= paths
    assert not set(GRAPH_PATHS) & paths


def test_drops_where_the_world_put_them(small_log: Path) -> None:
    """A simulated log's dropped objects are drawn where its events say the world put them."""
    inp = load_run(small_log)
    drops = [(int(t["episode"]), int(t["step"]), ev["object"]) for t in inp.log.trajectories
             for ev in t.get("events", []) if ev["kind"] == "dropped"]
    assert drops, "expected the 150-experience random-policy log to drop something"
    tl = build_timeline(inp.log, inp.world)
    index = {(e.episode, e.step): i for i, e in enumerate(inp.log.experiences)}
    rows = {r.exp: r for r in tl.objects if r.exp is not None}
    for episode, step, obj in drops:
        lying = {int(o["id"]): o for o in rows[index[(episode, step)]].items}
        assert lying[int(obj["id"])] == obj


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
    screen = io.StringIO()
    s = run_replay(log, console=Console(file=screen, force_terminal=True), progress=False)
    assert s.path == tmp_path / "foo.rrd"
    assert "━" not in screen.getvalue() and "replay: 150 experiences" in screen.getvalue()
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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_connect_nothing_listening(small_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "c.rrd"
    port = free_port()
    t0 = time.perf_counter()
    r = invoke(["replay", str(small_log), "--out", str(out), "--connect",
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
    r = invoke(["replay", str(small_log), "--out", str(out), "--spawn"])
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
    r = invoke(["replay", str(tmp_path)])
    assert r.exit_code == 2
    assert "not a run folder" in r.output
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_cli_bad_episodes(small_log: Path, tmp_path: Path) -> None:
    r = invoke(["replay", str(small_log), "--out", str(tmp_path / "x.rrd"),
                            "--episodes", "x-y"])
    assert r.exit_code == 2
    assert "--episodes" in r.output and len(r.output.strip().splitlines()) == 1


def _store_id(rrd: Path) -> tuple[str, str]:
    """(application id, recording id) of a .rrd, as ``rerun rrd print`` shows them."""
    r = subprocess.run([RERUN, "rrd", "print", str(rrd)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    m = re.search(r'store_id: StoreId\(\s*Recording,\s*"([^"]*)",\s*"([^"]*)"', r.stdout)
    assert m is not None, r.stdout[:2000]
    return m.group(1), m.group(2)


def test_replays_of_runs_in_like_named_folders_are_separate_recordings(
        small_log: Path, tmp_path: Path) -> None:
    """Every experiment job folder is ``seed-N``: the acquired and expert replays of one seed
    must not share a recording id, or the viewer merges them into one recording."""
    runs = [tmp_path / "jobs" / "train" / "forage" / rep / "seed-0" for rep in ("acquired",
                                                                              "expert")]
    ids = []
    for run in runs:
        shutil.copytree(small_log, run)
        ids.append(_store_id(run_replay(run, console=quiet(), progress=False).path))
    assert ids[0][0] == ids[1][0] == "afford"
    assert ids[0][1] != ids[1][1]
    again = run_replay(runs[0], out=tmp_path / "again.rrd", console=quiet(), progress=False)
    assert _store_id(again.path) == ids[0]  # one run, one recording, however often replayed
    bare = tmp_path / "foo.mcap"
    shutil.copy(small_log / "experiences.mcap", bare)
    shutil.copy(small_log / "experiences.mcap", tmp_path / "bar.mcap")
    bare_ids = {_store_id(run_replay(p, console=quiet(), progress=False).path)[1]
                for p in (bare, tmp_path / "bar.mcap")}
    assert len(bare_ids) == 2 and not bare_ids & {i for _, i in ids}
