"""The logs' Foxglove channels (afford/logs/foxglove.py, docs/logs.md): they decode with the
protobuf schemas the file carries, agree with the JSON records (same poses, same outcomes, one
clock), survive a killed run, and open in Rerun, the Python ``mcap`` reader and the TypeScript
``@mcap/core`` reader."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
from conftest import CONFIGS, EXPLORE

from afford.logs import SCHEMAS, TOPIC_EPISODE, TOPIC_EXPERIENCE, TOPIC_TRAJECTORY, read_log
from afford.logs.foxglove import (
    FOXGLOVE_SCHEMAS,
    FOXGLOVE_TOPICS,
    ROBOT_FRAME,
    TOPIC_LOG,
    TOPIC_SCENE,
    TOPIC_TF,
    WORLD_FRAME,
    end_line,
    read_foxglove,
    step_line,
)
from afford.simulate import run_simulate
from afford.worlds.foraging.config import ForagingConfig

JS = Path(__file__).resolve().parent / "js" / "read_mcap.cjs"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory, foraging: ForagingConfig) -> Path:
    d = tmp_path_factory.mktemp("fox") / "run"
    run_simulate(foraging, EXPLORE, d, experiences=250, seed=4, progress=False)
    return d / "experiences.mcap"


def _messages(path: Path) -> list[tuple[str, str, int, Any]]:
    """(topic, schema name, log time, decoded message) of every message, with the Python
    ``mcap`` reader; protobuf decoded by mcap-protobuf-support from the file's own schemas."""
    from mcap.decoder import DecoderFactory
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoders

    class JsonDecoders(DecoderFactory):
        def decoder_for(self, message_encoding: str, schema: Any) -> Any:
            return json.loads if message_encoding == "json" else None

    out = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[JsonDecoders(), ProtobufDecoders()])
        for schema, channel, msg, decoded in reader.iter_decoded_messages(log_time_order=False):
            out.append((channel.topic, schema.name, msg.log_time, decoded))
    return out


def _ns(ts: Any) -> int:
    return ts.seconds * 1_000_000_000 + ts.nanos


def test_every_channel_decodes_with_its_schema(run: Path) -> None:
    msgs = _messages(run)
    topics = {t: s for t, s, _, _ in msgs}
    assert topics == {**{t: n for t, (n, _) in SCHEMAS.items()}, **FOXGLOVE_SCHEMAS}
    assert {t for t, *_ in msgs} >= set(FOXGLOVE_TOPICS)
    for topic, _, _, m in msgs:
        if topic in FOXGLOVE_TOPICS:
            assert type(m).DESCRIPTOR.full_name == FOXGLOVE_SCHEMAS[topic]


def test_foxglove_agrees_with_json(run: Path) -> None:
    """Same poses, same outcomes, same objects, and every channel on one clock."""
    msgs = _messages(run)
    trajs = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_TRAJECTORY]
    tfs = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_TF]
    assert len(trajs) == len(tfs) == 250
    for (lt_j, j), (lt_f, f) in zip(trajs, tfs, strict=True):
        assert lt_j == lt_f == _ns(f.transforms[0].timestamp)
        assert len(f.transforms) == len(j["t"])
        t0 = j["t"][0]
        for k, tf in enumerate(f.transforms):
            assert (tf.parent_frame_id, tf.child_frame_id) == (WORLD_FRAME, ROBOT_FRAME)
            # same pose, metres; timestamps step as the trajectory's simulated time does
            assert tf.translation.x == pytest.approx(j["x"][k] * 0.001, abs=1e-12)
            assert tf.translation.y == pytest.approx(j["y"][k] * 0.001, abs=1e-12)
            yaw = 2.0 * math.atan2(tf.rotation.z, tf.rotation.w)
            assert math.remainder(yaw - j["theta"][k], 2 * math.pi) == pytest.approx(0, abs=1e-9)
            assert (_ns(tf.timestamp) - lt_j) / 1e9 == pytest.approx(j["t"][k] - t0, abs=1e-6)
    exps = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_EXPERIENCE]
    logs = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_LOG]
    ends = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_EPISODE and m["event"] == "end"]
    lines = {m.message: (lt, m) for lt, m in logs}
    assert len(logs) == len(exps) + len(ends)
    for lt, e in exps:  # one line per experience, at the experience's own time, same outcome
        lt_l, line = lines[step_line(e)]
        assert lt_l == lt == _ns(line.timestamp)
        assert line.level == (line.INFO if e["outcome"] == "success" else line.WARNING)
        assert f"{e['action']} -> {e['outcome']}" in line.message
    for lt, d in ends:
        assert lines[end_line(d)][0] == lt
    times = [lt for _, _, lt, _ in msgs]
    assert times == sorted(times)  # file order is time order: one clock


def test_scene_shows_the_layout_and_what_skills_did(run: Path) -> None:
    msgs = _messages(run)
    starts = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_EPISODE and m["event"] == "start"]
    scenes = [(lt, m) for t, _, lt, m in msgs if t == TOPIC_SCENE]
    by_time: dict[int, list[Any]] = {}
    for lt, s in scenes:
        by_time.setdefault(lt, []).append(s)
    for lt, ep in starts:
        (up,) = [s for s in by_time[lt] if s.deletions]
        assert up.deletions[0].type == up.deletions[0].ALL
        ents = {e.id: e for e in up.entities}
        objs = ep["layout"]["objects"]
        held = ep["layout"].get("held")
        assert set(ents) == {"arena", "robot"} | {f"object/{o['id']}" for o in objs} | \
            ({f"object/{held['id']}"} if held else set())
        if held:  # an episode that starts holding: the object rides in front of the robot
            assert ents[f"object/{held['id']}"].frame_id == ROBOT_FRAME
        assert ents["robot"].frame_id == ROBOT_FRAME and ents["robot"].frame_locked
        assert ents["arena"].lines and ents["robot"].lines
        for o in objs:
            e = ents[f"object/{o['id']}"]
            meta = {kv.key: kv.value for kv in e.metadata}
            # lengths in metres, like the geometry
            assert (meta["color"], meta["shape"], float(meta["size"])) == \
                (o["color"], o["shape"], pytest.approx(o["size"] * 1e-3, abs=1e-12))
            assert (float(meta["x"]), float(meta["y"])) == \
                pytest.approx((o["x"] * 1e-3, o["y"] * 1e-3), abs=1e-12)
            assert e.frame_id == WORLD_FRAME and (e.triangles or e.lines)
            pts = [(p.x, p.y) for p in (e.triangles[0] if e.triangles else e.lines[0]).points]
            cx, cy = (sum(c) / len(pts) for c in zip(*pts, strict=True))
            assert (cx, cy) == pytest.approx((o["x"] * 1e-3, o["y"] * 1e-3), abs=o["size"] * 1e-3)
    # every pick and drop the trajectories log moves its object in the scene
    events = [(m["events"], lt) for t, _, lt, m in msgs if t == TOPIC_TRAJECTORY and m["events"]]
    assert events, "no pick or drop in 250 experiences"
    scene_ids = {(lt, e.id, e.frame_id) for lt, s in scenes for e in s.entities}
    tf_end = {lt: _ns(m.transforms[-1].timestamp) for t, _, lt, m in msgs if t == TOPIC_TF}
    for evs, lt in events:
        for ev in evs:
            frame = ROBOT_FRAME if ev["kind"] == "picked" else WORLD_FRAME
            assert (tf_end[lt], f"object/{ev['object']['id']}", frame) in scene_ids


def test_every_scene_message_is_the_whole_scene(run: Path) -> None:
    """Foxglove shows only the latest message of a topic after a seek: each SceneUpdate is a
    delete-all and then the arena, the robot and every object where the JSON records put it
    at that moment, the held one in the robot's frame, frame-locked (it moves with the robot)."""
    msgs = _messages(run)
    scenes = {lt: m for t, _, lt, m in msgs if t == TOPIC_SCENE}
    tf_end = {lt: _ns(m.transforms[-1].timestamp) for t, _, lt, m in msgs if t == TOPIC_TF}
    lying: dict[int, dict[str, Any]] = {}
    held: dict[str, Any] | None = None
    checked = picks = 0
    for topic, _, lt, m in msgs:
        if topic == TOPIC_EPISODE and m["event"] == "start":
            lying = {o["id"]: o for o in m["layout"]["objects"]}
            held = m["layout"].get("held")
            at = lt
        elif topic == TOPIC_TRAJECTORY and m["events"]:
            for ev in m["events"]:
                o = ev["object"]
                if ev["kind"] == "picked":
                    lying.pop(o["id"], None)
                    held, picks = o, picks + 1
                else:
                    lying[o["id"]] = o
                    held = None if held is not None and held["id"] == o["id"] else held
            at = tf_end[lt]
        else:
            continue
        up = scenes[at]
        assert [d.type for d in up.deletions] == [up.deletions[0].ALL]
        ents = {e.id: e for e in up.entities}
        assert len(ents) == len(up.entities)
        want = {"arena", "robot"} | {f"object/{i}" for i in lying} | \
            ({f"object/{held['id']}"} if held else set())
        assert set(ents) == want
        assert ents["arena"].lines and ents["robot"].frame_locked
        for i, o in lying.items():
            e = ents[f"object/{i}"]
            meta = {kv.key: kv.value for kv in e.metadata}
            assert e.frame_id == WORLD_FRAME and not e.frame_locked
            assert (float(meta["x"]), float(meta["y"])) == \
                pytest.approx((o["x"] * 1e-3, o["y"] * 1e-3), abs=1e-12)
        if held:
            e = ents[f"object/{held['id']}"]
            meta = {kv.key: kv.value for kv in e.metadata}
            assert e.frame_id == ROBOT_FRAME and e.frame_locked and meta["held"] == "true"
            assert float(meta["size"]) == pytest.approx(held["size"] * 1e-3, abs=1e-12)
            assert float(meta["x"]) > 0 and float(meta["y"]) == 0  # just ahead of the robot
        checked += 1
    assert checked == len(scenes) and picks, (checked, len(scenes), picks)


def test_scene_messages_are_as_protobuf_serializes_them(run: Path) -> None:
    """The scene messages are put together from entity bytes (afford/logs/foxglove.py
    FoxgloveChannels._scene): decoded and serialized again, each gives the same bytes."""
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    with open(run, "rb") as f:
        raw = [m.data for _, c, m in make_reader(f).iter_messages(topics=[TOPIC_SCENE])]
    assert len(raw) > 10
    for data in raw:
        assert SceneUpdate.FromString(data).SerializeToString() == data


def test_no_foxglove_leaves_the_json_channels_as_they_were(tmp_path: Path,
                                                           foraging: ForagingConfig) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    run_simulate(foraging, EXPLORE, a, experiences=120, seed=9, progress=False)
    run_simulate(foraging, EXPLORE, b, experiences=120, seed=9, progress=False, foxglove=False)
    ma, mb = _messages(a / "experiences.mcap"), _messages(b / "experiences.mcap")
    assert {t for t, *_ in mb} == set(SCHEMAS)
    assert [m for m in ma if m[0] in SCHEMAS] == mb  # same records, same times
    assert read_log(a).experiences == read_log(b).experiences


def test_minigrid_gets_a_scene(tmp_path: Path) -> None:
    pytest.importorskip("minigrid", reason="the Minigrid world is the optional extra afford[minigrid]")
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    cfg = load_world_config(CONFIGS / "world" / "minigrid-doorkey.yaml")
    task = load_task(CONFIGS / "tasks" / "minigrid-explore.yaml", kind_of(cfg))
    run_simulate(cfg, task, tmp_path / "mg", experiences=40, seed=1, progress=False)
    fox, problems = read_foxglove(tmp_path / "mg" / "experiences.mcap")
    assert not problems
    first = fox[TOPIC_SCENE][0]
    ents = {e.id: e for e in first.entities}
    layout = read_log(tmp_path / "mg").episodes[0]["layout"]
    assert len(ents["arena"].lines) == len(layout["walls"])  # a wall strip per wall cell
    assert {f"object/{o['id']}" for o in layout["objects"]} <= set(ents)
    # a cell is a metre: the agent's first transform is on its cell
    j = read_log(tmp_path / "mg").trajectories[0]
    tf = fox[TOPIC_TF][0].transforms[0]
    assert (tf.translation.x, tf.translation.y) == (j["x"][0], j["y"][0])
    assert len(fox[TOPIC_LOG]) >= 40


KILL = """
import sys
from pathlib import Path
from afford.simulate import run_simulate
from afford.tasks import load_task
from afford.worlds.foraging.config import load_world
run_simulate(load_world(sys.argv[1]), load_task(sys.argv[3]), Path(sys.argv[2]),
             experiences=10**7, seed=6, progress=False)
"""


def test_killed_run_salvages_foxglove_channels(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", KILL, str(CONFIGS / "world" / "foraging.yaml"),
                             str(out), str(CONFIGS / "tasks" / "forage-explore.yaml")])
    deadline = time.monotonic() + 120
    log: Path | None = None
    while time.monotonic() < deadline:
        found = list(tmp_path.glob(".killed.tmp-*/experiences.mcap"))
        if found and found[0].stat().st_size > 150_000:
            log = found[0]
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert log is not None, "the run wrote no log"
    salvaged = read_log(log, policy="salvage", warn=False)
    assert salvaged.truncated and len(salvaged.experiences) > 0
    fox, problems = read_foxglove(log)
    assert "truncated (file not finished)" in problems
    assert not [p for p in problems if "truncated" not in p]
    # every step salvaged has its transforms and its log line: a chunk ends after an experience
    assert len(fox[TOPIC_TF]) == len(salvaged.trajectories) == len(salvaged.experiences)
    lines = {m.message for m in fox[TOPIC_LOG]}
    assert all(step_line(e.to_dict()) in lines for e in salvaged.experiences)
    for tf, j in zip(fox[TOPIC_TF], salvaged.trajectories, strict=True):
        assert [round(t.translation.x * 1000, 2) for t in tf.transforms] == j["x"]


def _rerun() -> str:
    exe = shutil.which("rerun", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.skip("the rerun CLI (from rerun-sdk) is not installed next to this Python")
    return exe


def test_rerun_checks_and_decodes_the_foxglove_channels(run: Path, tmp_path: Path) -> None:
    exe = _rerun()
    check = subprocess.run([exe, "mcap", "check", str(run)], capture_output=True, text=True,
                           timeout=120)
    assert check.returncode == 0, check.stderr
    rows = [ln.split() for ln in check.stdout.splitlines() if ln.strip().startswith(("ok", "✗"))]
    assert {r[3] for r in rows} == set(SCHEMAS) | set(FOXGLOVE_TOPICS)
    assert all(r[0] == "ok" and r[4] == "—" for r in rows), check.stdout
    rrd = tmp_path / "out.rrd"
    conv = subprocess.run([exe, "mcap", "convert", "-d", "foxglove", "-d", "protobuf", str(run),
                           "-o", str(rrd)], capture_output=True, text=True, timeout=300)
    assert conv.returncode == 0, conv.stderr
    assert subprocess.run([exe, "rrd", "verify", str(rrd)], capture_output=True,
                          timeout=120).returncode == 0
    text = subprocess.run([exe, "rrd", "print", str(rrd)], capture_output=True, text=True,
                          timeout=120).stdout
    cols = {}
    for ln in text.splitlines():
        if ln.startswith("Chunk(") and " - /foxglove/" in ln:
            topic = ln.split(" - ")[1].strip()
            cols.setdefault(topic, set()).update(ln.split("data columns: [")[1].rstrip("]").split())
    assert {"Transform3D:translation", "Transform3D:quaternion",
            "Transform3D:parent_frame", "Transform3D:child_frame"} <= cols[TOPIC_TF]
    assert {"TextLog:text", "TextLog:level"} <= cols[TOPIC_LOG]
    # Rerun 0.41 has no archetype for SceneUpdate: it decodes it by schema reflection (fields)
    assert cols[TOPIC_SCENE] == {"foxglove.SceneUpdate:message"}
    assert not any("raw" in c.lower() for c in set().union(*cols.values()))


def _node_modules() -> Path:
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are needed for the @mcap/core reader check")
    d = Path(tempfile.gettempdir()) / "afford-mcap-js"
    mods = d / "node_modules"
    if not all((mods / m).exists() for m in ("@mcap/core", "fzstd", "protobufjs")):
        d.mkdir(exist_ok=True)
        r = subprocess.run([npm, "install", "--no-audit", "--no-fund", "--silent", "--prefix",
                            str(d), "@mcap/core@2", "fzstd@0.1", "protobufjs@8"],
                           capture_output=True, text=True, timeout=300)
        if r.returncode != 0:
            pytest.skip(f"npm could not install @mcap/core ({r.stderr.strip()[:200]})")
    return mods


def test_typescript_reader_reads_every_channel(run: Path) -> None:
    mods = _node_modules()
    r = subprocess.run(["node", str(JS), str(run)], capture_output=True, text=True, timeout=120,
                       env={**os.environ, "NODE_PATH": str(mods)})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    counts: dict[str, int] = {}
    for t, *_ in _messages(run):
        counts[t] = counts.get(t, 0) + 1
    assert {t: v["count"] for t, v in out["topics"].items()} == counts
    assert all(v["decoded"] == v["count"] for v in out["topics"].values())
    assert {t: v["schema"] for t, v in out["topics"].items() if t in FOXGLOVE_TOPICS} == \
        FOXGLOVE_SCHEMAS
    tf = out["first"][TOPIC_TF]["value"]["transforms"][0]
    j = read_log(run).trajectories[0]
    assert tf["translation"]["x"] == pytest.approx(j["x"][0] * 1e-3)
    assert tf["child_frame_id"] == ROBOT_FRAME


def test_damaged_chunk_loses_its_foxglove_messages_only(run: Path, tmp_path: Path) -> None:
    from afford.logs.mcapfile import McapFile

    data = bytearray(run.read_bytes())
    with open(run, "rb") as f:
        m = McapFile(f, len(data))
        m.open()
        chunks = [(c.start, c.length) for c in m._chunk_indexes]
    assert len(chunks) >= 2
    start, length = chunks[0]
    data[start + length // 2] ^= 0xFF  # inside chunk 0's compressed records
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    log = read_log(bad, policy="salvage", warn=False)
    (problem,) = log.problems
    assert problem.startswith("chunk 0 (experiences 0–") and " Foxglove messages;" in problem
    fox, problems = read_foxglove(bad)
    assert problems and problems[0].startswith("chunk 0 damaged")
    # what is left of the Foxglove channels is exactly the surviving steps'
    assert len(fox[TOPIC_TF]) == len(log.trajectories) == len(log.experiences) > 0
    lines = {m.message for m in fox[TOPIC_LOG]}
    assert all(step_line(e.to_dict()) in lines for e in log.experiences)


def test_cli_switch(tmp_path: Path) -> None:
    from conftest import afford_command, cli_env

    for flag, want in (("--foxglove", set(SCHEMAS) | set(FOXGLOVE_TOPICS)),
                       ("--no-foxglove", set(SCHEMAS))):
        out = tmp_path / flag.strip("-")
        r = subprocess.run([*afford_command(), "simulate", "--experiences", "15", "--out", str(out),
                            flag], capture_output=True, text=True, timeout=120, env=cli_env())
        assert r.returncode == 0, r.stderr
        assert {t for t, *_ in _messages(out / "experiences.mcap")} == want
