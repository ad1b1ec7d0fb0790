"""MCAP experience logs: round trip, determinism, crash safety, bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from conftest import ENGINE_UNDER_SIGNAL, EXPLORE  # noqa: E402

from afford.errors import LogError
from afford.logs import (
    SCHEMAS,
    TOPIC_EXPERIENCE,
    Log,
    LogWriter,
    iter_experiences,
    open_log,
    read_log,
)
from afford.logs.foxglove import FOXGLOVE_TOPICS
from afford.simulate import run_simulate
from afford.worlds.foraging.config import ForagingConfig


def test_round_trip(small_log: Path) -> None:
    log = read_log(small_log)
    assert not log.truncated
    assert len(log.experiences) == 150
    assert len(log.trajectories) == 150
    starts = [e for e in log.episodes if e["event"] == "start"]
    ends = [e for e in log.episodes if e["event"] == "end"]
    assert len(starts) == len(ends) >= 5
    assert log.metadata["afford"]["schema_version"] == "1"
    assert log.config is not None and log.config["world"]["name"] == "foraging"
    e = log.experiences[0]
    assert e.episode == 0 and e.step == 0 and e.action in ("find", "goto", "pick", "drop")
    assert sum(x.reward for x in log.experiences) == sum(x["return"] for x in ends)
    for a, b in zip(log.experiences, log.experiences[1:], strict=False):
        if a.episode == b.episode:
            assert a.dest == b.src


def test_schemas_are_json_schema(small_log: Path) -> None:
    from mcap.reader import make_reader

    with open(small_log / "experiences.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    # the afford channels, and next to them the Foxglove ones (protobuf; tests/test_foxglove.py)
    assert set(topics) == set(SCHEMAS) | set(FOXGLOVE_TOPICS)
    for topic in SCHEMAS:
        assert topics[topic].encoding == "jsonschema"
        assert json.loads(topics[topic].data)["type"] == "object"
    assert all(ch.message_encoding == ("json" if ch.topic in SCHEMAS else "protobuf")
               for ch in summary.channels.values())


def _nodes(schema: Any) -> list[dict]:
    """Every sub-schema (dict) of a JSON schema, depth first."""
    out, stack = [], [schema]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            out.append(x)
            stack.extend(x.values())
        elif isinstance(x, list):
            stack.extend(x)
    return out


def test_schemas_are_the_record_models_with_the_readers_bounds(small_log: Path) -> None:
    """The channels' JSON schemas are generated from the pydantic record models, and they state
    the bounds the reader enforces: numbers within +-1e15 (degree [0, 1]), counts in
    [0, 2**63), no other keys; the log holds them (with the world's snapshot and skills)."""
    from mcap.reader import make_reader

    from afford.logs.models import EpisodeRecord, ExperienceRecord, TrajectoryRecord, json_schema
    from afford.logs.records import TOPIC_EPISODE, TOPIC_TRAJECTORY, schemas_for
    from afford.logs.strictjson import MAX_INT, MAX_MAGNITUDE
    from afford.worlds.foraging import KIND

    models = {TOPIC_EXPERIENCE: ExperienceRecord, TOPIC_TRAJECTORY: TrajectoryRecord,
              TOPIC_EPISODE: EpisodeRecord}
    for topic, model in models.items():
        schema = SCHEMAS[topic][1]
        assert schema == json_schema(model)
        assert schema["additionalProperties"] is False
        nums = [n for n in _nodes(schema) if n.get("type") == "number"]
        ints = [n for n in _nodes(schema) if n.get("type") == "integer"]
        assert nums or topic == TOPIC_EPISODE and ints
        for n in nums:
            assert (n["minimum"], n["maximum"]) in ((-MAX_MAGNITUDE, MAX_MAGNITUDE), (0, 1)), n
        for n in ints:
            assert (n["minimum"], n["exclusiveMaximum"]) == (0, MAX_INT), n
    degree = SCHEMAS[TOPIC_EXPERIENCE][1]["properties"]["degree"]
    assert (degree["minimum"], degree["maximum"]) == (0, 1)
    with open(small_log / "experiences.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    written = {ch.topic: json.loads(summary.schemas[ch.schema_id].data)
               for ch in summary.channels.values() if ch.topic in SCHEMAS}
    assert written == {t: s for t, (_, s) in schemas_for(KIND.snapshot_schema, KIND.skills).items()}


#: Values tried for every key of a record: in and out of the reader's bounds, of other types.
_VALUES = [0, 1, -1, 0.5, 1.0000001, 3.0, 10**15, 10**15 + 1, 1e15, -1e15, 1.0000001e15,
           -1.0000001e15, 2**63 - 1, 2**63, float("nan"), float("inf"), True, False, None, "x",
           "success", "start", {}, {"a": 1}, []]
_BASE = {
    TOPIC_EXPERIENCE: {"episode": 0, "step": 1, "action": "find", "outcome": "success",
                       "degree": 1.0, "reward": 0.0, "src": {}, "dest": {}, "t_start": 0.0,
                       "t_end": 1.0, "terminated": False, "truncated": False,
                       "src_state": "a", "dest_state": None},
    "/afford/trajectory": {"episode": 0, "step": 1, "action": "find", "t": [0.0], "x": [1.0],
                           "y": [2.0], "theta": [0.5], "events": [{"kind": "picked",
                                                                   "object": {"id": 1}}]},
    "/afford/episode": {"episode": 0, "event": "end", "t": 1.0, "seed": 3, "layout": {},
                        "return": 1.0, "discounted_return": 0.5, "length": 2,
                        "evaluation": False},
}


def _variants(base: dict) -> list[dict]:
    """The record, then each key missing, set to each value (a list key: a one-element list of
    it; lengths stay equal, the one rule a JSON schema does not state), and an extra key."""
    out = [base, {**base, "extra": 1}]
    for k, v0 in base.items():
        out.append({kk: vv for kk, vv in base.items() if kk != k})
        out.extend({**base, k: [v] if isinstance(v0, list) else v} for v in _VALUES)
    return out


@pytest.mark.parametrize("topic", list(_BASE))
def test_the_record_models_accept_what_the_reader_accepts(topic: str) -> None:
    """The schema's model and the reader's checks give the same verdict on every variant."""
    from pydantic import ValidationError

    from afford.logs.models import EpisodeRecord, ExperienceRecord, TrajectoryRecord
    from afford.logs.records import check_episode, check_experience, check_trajectory
    from afford.logs.strictjson import RecordError

    model, check = {TOPIC_EXPERIENCE: (ExperienceRecord, lambda d: check_experience(d, None)),
                    "/afford/trajectory": (TrajectoryRecord, check_trajectory),
                    "/afford/episode": (EpisodeRecord, check_episode)}[topic]
    for d in _variants(_BASE[topic]):
        try:
            check(d)
            reader = True
        except RecordError:
            reader = False
        try:
            model.model_validate(d)
            schema = True
        except ValidationError:
            schema = False
        assert reader == schema, (d, reader, schema)


def test_same_seed_same_experiences(tmp_path: Path, foraging: ForagingConfig) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    run_simulate(foraging, EXPLORE, a, experiences=60, seed=11, progress=False)
    run_simulate(foraging, EXPLORE, b, experiences=60, seed=11, progress=False)
    ea = [e.to_dict() for e in read_log(a).experiences]
    eb = [e.to_dict() for e in read_log(b).experiences]
    assert ea == eb
    c = tmp_path / "c"
    run_simulate(foraging, EXPLORE, c, experiences=60, seed=12, progress=False)
    assert [e.to_dict() for e in read_log(c).experiences] != ea


def test_not_mcap(tmp_path: Path) -> None:
    p = tmp_path / "x.mcap"
    p.write_text("hello, I am not an MCAP file")
    with pytest.raises(LogError, match="not an MCAP file"):
        read_log(p)


def test_missing_and_not_a_run(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="log file not found"):
        read_log(tmp_path / "nope.mcap")
    with pytest.raises(LogError, match="not a run folder"):
        read_log(tmp_path)


def test_unknown_schema_version(tmp_path: Path) -> None:
    from mcap.writer import Writer

    p = tmp_path / "future.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="afford.Experience.v99", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic=TOPIC_EXPERIENCE, message_encoding="json", schema_id=sid)
        w.add_message(channel_id=cid, log_time=1, publish_time=1, data=b"{}")
        w.finish()
    with pytest.raises(LogError, match="unknown schema 'afford.Experience.v99'"):
        read_log(p)


def test_truncated_file_is_salvaged(tmp_path: Path, small_log: Path) -> None:
    data = (small_log / "experiences.mcap").read_bytes()
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogError, match=r"cut\.mcap: truncated (after experience \d+|before the "
                                       r"first experience) \(file not finished\)$"):
        read_log(p)  # strict by default
    with pytest.warns(UserWarning, match=r"truncated .*\(file not finished\); \d+ experiences read"):
        log = read_log(p, policy="salvage")
    assert log.truncated and log.problems
    full = read_log(small_log).experiences
    assert log.experiences == full[: len(log.experiences)]


KILL_SCRIPT = """
import sys, time
from pathlib import Path
from afford.worlds.foraging.config import load_world
from afford.simulate import run_simulate
from afford.tasks import load_task
cfg = load_world(sys.argv[1])
run_simulate(cfg, load_task(sys.argv[3]), Path(sys.argv[2]), experiences=10**7, seed=5, progress=False)
"""
CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def _log_of(out: Path) -> Path | None:
    """The log of a run into ``out``: there, or in the staged folder a killed run leaves."""
    for p in [out / "experiences.mcap", *out.parent.glob(f".{out.name}.tmp-*/experiences.mcap")]:
        if p.exists():
            return p
    return None


def _run_and_kill(tmp_path: Path, sig: int, script: str = KILL_SCRIPT, size: int = 60_000,
                  wait: float = 1.5, args: tuple[str, ...] = ()) -> tuple[Path, int]:
    out = tmp_path / f"killed{sig}"
    cfg = CONFIGS / "world" / "foraging.yaml"
    task = CONFIGS / "tasks" / "forage-explore.yaml"
    proc = subprocess.Popen([sys.executable, "-c", script, str(cfg), str(out), str(task), *args],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # wait until at least two chunks are on disk
        log = _log_of(out)
        if log is not None and log.stat().st_size > size:
            break
        time.sleep(0.05)
    time.sleep(wait)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert "Traceback" not in err, err
    log = _log_of(out)
    assert log is not None
    return log, proc.returncode


def _paired(log: Log) -> None:
    """Every trajectory has its experience (and, written together, the other way round)."""
    exps = {(e.episode, e.step) for e in log.experiences}
    trajs = {(int(t["episode"]), int(t["step"])) for t in log.trajectories}
    assert trajs <= exps, sorted(trajs - exps)[:5]


def test_kill_9_loses_at_most_the_last_chunk(tmp_path: Path) -> None:
    out, _ = _run_and_kill(tmp_path, signal.SIGKILL)
    with pytest.raises(LogError, match="truncated after experience"):
        read_log(out)
    with pytest.warns(UserWarning, match=r"truncated after experience (\d+) \(file not finished\)"):
        log = read_log(out, policy="salvage")
    assert log.truncated
    n = len(log.experiences)
    assert n >= 200, n
    steps = [(e.episode, e.step) for e in log.experiences]
    assert steps == sorted(steps)  # a prefix, in order, nothing corrupt
    assert log.metadata["afford"]["kind"] == "simulate"
    _paired(log)


@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_sigterm_finishes_the_file(tmp_path: Path) -> None:
    out, rc = _run_and_kill(tmp_path, signal.SIGTERM, ENGINE_UNDER_SIGNAL, args=("200",))
    assert rc == 128 + signal.SIGTERM
    log = read_log(out)  # finished properly: strict reading passes
    assert not log.truncated and len(log.experiences) >= 200
    _paired(log)
    assert len(log.trajectories) == len(log.experiences)


# ---------------------------------------------------------------------------- strict reading
def _chunks(path: Path) -> list[tuple[int, int]]:
    from afford.logs.mcapfile import McapFile

    with open(path, "rb") as f:
        m = McapFile(f, path.stat().st_size)
        m.open()
        assert m.indexed
        return [(c.start, c.length) for c in m._chunk_indexes]


@pytest.fixture(scope="module")
def chunked_log(tmp_path_factory: pytest.TempPathFactory, small_log: Path) -> Path:
    """The small log rewritten with a chunk every 50 experiences (3 chunks, and the last
    episode end in a fourth)."""
    p = tmp_path_factory.mktemp("chunked") / "experiences.mcap"
    log = read_log(small_log)
    traj = {(t["episode"], t["step"]): t for t in log.trajectories}
    starts = {e["episode"]: e for e in log.episodes if e["event"] == "start"}
    ends = {e["episode"]: e for e in log.episodes if e["event"] == "end"}
    from afford.worlds.foraging import KIND

    with LogWriter(p, metadata=log.metadata, flush_every=50, flush_seconds=1e9,
                   handle_signals=False, snapshot_schema=KIND.snapshot_schema,
                   skills=KIND.skills) as w:
        cur = -1
        for e in log.experiences:
            if e.episode != cur:
                if cur in ends:
                    w.episode(ends[cur])
                cur = e.episode
                w.episode(starts[cur])
            t = traj[(e.episode, e.step)]
            w.trajectory(e.episode, e.step, e.action,
                         list(zip(t["t"], t["x"], t["y"], t["theta"], strict=True)), t.get("events"))
            w.experience(e)
        w.episode(ends[cur])
    assert len(_chunks(p)) == 4
    return p


def test_a_damaged_chunk_loses_only_itself(tmp_path: Path, chunked_log: Path) -> None:
    data = bytearray(chunked_log.read_bytes())
    start, length = _chunks(chunked_log)[1]
    data[start + length // 2] ^= 0x10
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(data))
    with pytest.raises(LogError, match=r"flip\.mcap: chunk 1 \(experiences 50–99, 50 trajectories"
                                       r"(, \d+ episode events)?; bytes \d+–\d+\) damaged: "):
        read_log(p)
    with pytest.warns(UserWarning, match=r"chunk 1 \(experiences 50–99.*damaged: .*; 100 of 150 "
                                         r"experiences read$"):
        log = read_log(p, policy="salvage")
    full = read_log(chunked_log).experiences
    assert log.experiences == full[:50] + full[100:]
    assert len(log.problems) == 1


def _rewrite(src: Path, dst: Path, edit: Any) -> None:
    """Copy a log message by message; ``edit(topic, index, data) -> data``."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as g:
        r = make_reader(f)
        w = Writer(g, chunk_size=1 << 20)
        w.start(profile="afford", library="afford")
        ids: dict[int, int] = {}
        summary = r.get_summary()
        assert summary is not None
        for cid, ch in summary.channels.items():
            s = summary.schemas[ch.schema_id]
            sid = w.register_schema(name=s.name, encoding=s.encoding, data=s.data)
            ids[cid] = w.register_channel(topic=ch.topic, message_encoding=ch.message_encoding,
                                          schema_id=sid)
        for m in r.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        seen: dict[str, int] = {}
        for _, ch, msg in r.iter_messages():
            i = seen.get(ch.topic, 0)
            seen[ch.topic] = i + 1
            w.add_message(channel_id=ids[ch.channel_id if hasattr(ch, "channel_id") else ch.id],
                          log_time=msg.log_time, publish_time=msg.publish_time,
                          data=edit(ch.topic, i, msg.data))
        w.finish()


def _edit_experience(k: int, change: Any) -> Any:
    def edit(topic: str, i: int, data: bytes) -> bytes:
        if topic != TOPIC_EXPERIENCE or i != k:
            return data
        d = json.loads(data)
        change(d)
        return json.dumps(d).encode().replace(b'"<NaN>"', b"NaN")
    return edit


@pytest.mark.parametrize("change, message", [
    (lambda d: d["src"].update(holding="false"),
     "experience 40: key 'src.holding': expected a boolean, got 'false'"),
    (lambda d: d.update(reward="<NaN>"), "experience 40: not strict JSON: NaN is not a number"),
    (lambda d: d.update(reward=1e308),
     "experience 40: key 'reward': expected a finite number within +-1e15, got 1e+308"),
    (lambda d: d["dest"]["pose"].update(z=1.0),
     "experience 40: key 'dest.pose.z': unknown key (expected x, y, theta)"),
    (lambda d: d.update(outcome="maybe"),
     "experience 40: key 'outcome': expected one of success, failure, got 'maybe'"),
    (lambda d: d.update(action="fly"),
     "experience 40: key 'action': expected one of find, goto, pick, drop, got 'fly'"),
    (lambda d: d.update(step=3.0), "experience 40: key 'step': expected an integer >= 0, got 3.0"),
    (lambda d: d.update(terminated=0), "experience 40: key 'terminated': expected a boolean, got 0"),
])
def test_an_invalid_record_is_named(tmp_path: Path, small_log: Path, change: Any,
                                    message: str) -> None:
    p = tmp_path / "bad.mcap"
    _rewrite(small_log / "experiences.mcap", p, _edit_experience(40, change))
    with pytest.raises(LogError) as err:
        read_log(p)
    assert str(err.value) == f"{p}: {message} (150 experiences in the file)"
    with pytest.warns(UserWarning) as caught:
        log = read_log(p, policy="salvage")
    assert [str(w.message) for w in caught] == [f"{p}: {message}; 149 of 150 experiences read"]
    full = read_log(small_log).experiences
    assert log.experiences == full[:40] + full[41:]


def test_foreign_mcap_and_not_mcap(tmp_path: Path) -> None:
    from mcap.writer import Writer

    p = tmp_path / "foreign.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="Image", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/camera", message_encoding="json", schema_id=sid)
        w.add_message(channel_id=cid, log_time=1, publish_time=1, data=b"{}")
        w.finish()
    with pytest.raises(LogError, match=r"foreign\.mcap: no afford channels \(found channels "
                                       r"/camera; expected /afford/experience"):
        read_log(p, policy="salvage")
    magic = p.read_bytes()[:8]
    for name, data in (("two", magic * 2), ("one", magic), ("empty", b""), ("junk", os.urandom(99))):
        q = tmp_path / f"{name}.mcap"
        q.write_bytes(data)
        with pytest.raises(LogError, match=rf"{name}\.mcap: (an empty MCAP file|not an MCAP file)"):
            read_log(q, policy="salvage")


def test_streaming_matches_reading(small_log: Path) -> None:
    full = read_log(small_log)
    assert list(iter_experiences(small_log)) == full.experiences
    with open_log(small_log) as r:
        assert r.total == 150 and r.world == "foraging"
        assert [rec for t, rec in r.records() if t == TOPIC_EXPERIENCE] == full.experiences


# ---------------------------------------------------------------------------- the writer
def _experiences(small_log: Path) -> list[Any]:
    return read_log(small_log, topics=(TOPIC_EXPERIENCE,)).experiences[:3]


def test_writer_refuses_non_finite_numbers(tmp_path: Path, small_log: Path) -> None:
    import dataclasses

    e = _experiences(small_log)[0]
    bad = dataclasses.replace(e, src=dataclasses.replace(e.src, sonar=(float("inf"),) * 8))
    p = tmp_path / "inf.mcap"
    with pytest.raises(LogError, match=r"inf\.mcap: experience 0 \(episode 0, step 0\): key "
                                       r"'src\.sonar\[0\]': expected a finite number within "
                                       r"\+-1e15, got Infinity \(logs hold finite numbers only"):
        with LogWriter(p, handle_signals=False) as w:
            w.trajectory(0, 0, e.action, [(0.0, 1.0, 2.0, 0.0)])
            w.experience(bad)
    log = read_log(p)  # finished, strictly readable, neither record written
    assert log.experiences == [] and log.trajectories == []
    assert b"Infinity" not in p.read_bytes()


def test_simulate_with_an_infinite_config_value(tmp_path: Path, foraging: ForagingConfig) -> None:
    cfg = foraging.model_copy(update={"sonar": foraging.sonar.model_copy(
        update={"range": float("inf")})})
    with pytest.raises(LogError, match=r"key 'src\.sonar\[\d\]': expected a finite number .* "
                                       r"got Infinity \(logs hold finite numbers only: is a "
                                       r"config value \.inf or \.nan\?\)"):
        run_simulate(cfg, EXPLORE, tmp_path / "run", experiences=20, seed=1, progress=False)


def test_trajectory_only_with_its_experience(tmp_path: Path, small_log: Path) -> None:
    e1, e2, _ = _experiences(small_log)
    p = tmp_path / "pair.mcap"
    with LogWriter(p, handle_signals=False) as w:
        w.trajectory(e1.episode, e1.step, e1.action, [(0.0, 1.0, 2.0, 0.0)])
        w.experience(e1)
        w.trajectory(e2.episode, e2.step, e2.action, [(0.0, 1.0, 2.0, 0.0)])
    log = read_log(p)  # the second trajectory never got its experience: not written
    assert [(t["episode"], t["step"]) for t in log.trajectories] == [(e1.episode, e1.step)]
    assert log.experiences == [e1]


@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_a_signal_only_sets_a_flag(tmp_path: Path, small_log: Path, sigint_raises: None) -> None:
    e1, e2, e3 = _experiences(small_log)
    p = tmp_path / "sig.mcap"
    with pytest.raises(KeyboardInterrupt):
        with LogWriter(p) as w:
            w.experience(e1)
            # os.kill runs the (Python) handler before it returns; the handler only sets a flag
            os.kill(os.getpid(), signal.SIGINT)
            w.trajectory(e2.episode, e2.step, e2.action, [(0.0, 1.0, 2.0, 0.0)])  # raises
            w.experience(e2)
    log = read_log(p)  # finished: strict reading passes
    assert log.experiences == [e1] and log.trajectories == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@pytest.mark.slow  # a pytest in a subprocess: 34 s on the loaded 2-core machine
@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_the_signal_test_passes_in_a_background_job(tmp_path: Path) -> None:
    """The README's test command run as a background job (``pytest &`` in a script, nohup, a
    CI step) starts with SIGINT ignored, which the writer keeps: the signal test above failed
    there with 'DID NOT RAISE KeyboardInterrupt' and passed in a terminal."""
    test = f"{Path(__file__).resolve()}::test_a_signal_only_sets_a_flag"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", test],
                       capture_output=True, text=True, timeout=300,
                       cwd=tmp_path, preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                     signal.SIG_IGN))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "1 passed" in r.stdout


# ---------------------------------------------------------------------------- snapshots
def test_foraging_snapshots_are_decoded_strictly(small_log: Path) -> None:
    from afford.worlds.foraging.types import Snapshot

    e = read_log(small_log).experiences[5]
    d = e.src.to_dict()
    assert Snapshot.from_dict(d) == e.src
    cases = [
        ({"holding": "false"}, "key 'holding': expected a boolean, got 'false'"),
        ({"t": float("nan")}, "key 't': expected a finite number within +-1e15, got NaN"),
        ({"sonar": [1.0, True]}, "key 'sonar[1]': expected a finite number within +-1e15, got true"),
        ({"extra": 1}, "key 'extra': unknown key (expected t, pose, sonar, holding, held, visible)"),
        ({"pose": {"x": 1, "y": 2}}, "key 'pose.theta': missing"),
        ({"holding": True, "held": None}, "key 'holding': true but 'held' is null"),
        ({"visible": [{"id": 1, "color": "mauve", "shape": "circle", "size": 1.0,
                       "distance": 1.0, "bearing": 0.0}]},
         "key 'visible[0].color': expected one of red, green, blue, yellow, purple, orange, "
         "got 'mauve'"),
    ]
    for change, message in cases:
        with pytest.raises(ValueError) as err:
            Snapshot.from_dict({**d, **change})
        assert str(err.value) == message


# ---------------------------------------------------------------------------- bounded memory
def test_learning_from_streamed_features_is_identical(small_log: Path) -> None:
    import numpy as np

    from afford.conditions.gaconfig import GAConfig
    from afford.conditions.learn import (
        ConditionsConfig,
        convergence,
        convergence_from_features,
        learn_conditions,
        learn_conditions_from_features,
    )
    from afford.learn_conditions import read_features
    from afford.worlds.foraging import KIND

    cfg = ConditionsConfig(ga=GAConfig(population=20, generations=15, patience=5), seed=4)
    exps = read_log(small_log).experiences
    world, feats, sources = read_features([small_log])
    assert world == "foraging" and sources[0]["experiences"] == 150
    assert feats.table.n < 2 * len(exps)  # a step's source row is the previous destination's
    a = learn_conditions(exps, cfg, np.random.default_rng(4), KIND.skills, KIND.language,
                         world=KIND.name)
    b = learn_conditions_from_features(feats, cfg, np.random.default_rng(4), world=world)
    assert a.to_dict() == b.to_dict()
    assert convergence(exps, cfg, np.random.default_rng(1), KIND.skills, KIND.language,
                       sizes=(10, 50)) == \
        convergence_from_features(feats, cfg, np.random.default_rng(1), sizes=(10, 50))


def test_replay_streams_the_whole_log_recording(small_log: Path, tmp_path: Path) -> None:
    """Episode by episode, replay sends what the whole-log timeline holds (rerun's own compare)."""
    import rerun as rr
    from rich.console import Console

    from afford.replay import build_timeline, load_run, run_replay
    from afford.replay.ids import recording_id, recording_name
    from afford.replay.senders import build_blueprint, send_timeline

    rerun = str(Path(sys.executable).parent / "rerun")
    for episodes in (None, "1-2,4"):
        inp = load_run(small_log)
        from afford.replay import parse_episodes

        tl = build_timeline(inp.log, inp.world, inp.state_space, inp.curve,
                            parse_episodes(episodes))
        whole = tmp_path / f"whole-{episodes}.rrd"
        rec = rr.RecordingStream("afford", recording_id=recording_id(inp.log.path))
        rec.set_sinks(rr.FileSink(str(whole)))
        rec.send_recording_name(recording_name(inp.log.path))
        rec.send_blueprint(build_blueprint(False, False, tl.scenery.extent if tl.scenery else None))
        send_timeline(rec, tl)
        rec.flush(timeout_sec=10.0)
        rec.disconnect()
        del rec
        streamed = tmp_path / f"streamed-{episodes}.rrd"
        s = run_replay(small_log, out=streamed, episodes=episodes,
                       console=Console(file=open(os.devnull, "w")), progress=False)  # noqa: SIM115
        assert s.experiences == tl.experiences and s.episodes == tl.episodes
        r = subprocess.run([rerun, "rrd", "compare", "--unordered", str(whole), str(streamed)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr[-2000:]


def test_same_seed_gives_the_same_log_bytes_whatever_the_pace(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Chunks are cut by count and size only (no wall-clock flush by default): a run slowed down
    between experiences writes the same file as a fast one."""
    import afford.logs.writer as writer

    run_simulate(ForagingConfig(), EXPLORE, tmp_path / "fast", experiences=300, seed=5,
                 progress=False)
    real = writer.LogWriter.experience

    def slow(self: Any, *args: Any, **kwargs: Any) -> None:
        time.sleep(0.004)  # 300 experiences over > 1 s: the old 1 s wall-clock cut would fire
        real(self, *args, **kwargs)

    monkeypatch.setattr(writer.LogWriter, "experience", slow)
    run_simulate(ForagingConfig(), EXPLORE, tmp_path / "slow", experiences=300, seed=5,
                 progress=False)
    fast = (tmp_path / "fast" / "experiences.mcap").read_bytes()
    assert fast == (tmp_path / "slow" / "experiences.mcap").read_bytes()


# ---------------------------------------------------------------------------- the fast paths
def test_batch_writer_writes_what_add_message_writes() -> None:
    """BatchWriter.add_messages: the same bytes as mcap's add_message, message by message
    (also when a small chunk size ends chunks inside a batch)."""
    import io
    import random

    from mcap.writer import CompressionType, Writer

    from afford.logs.mcapbatch import BatchWriter

    rnd = random.Random(3)
    batches = [[(rnd.randint(1, 3), rnd.randint(0, 10**12), rnd.randint(0, 10**12), seq,
                 rnd.randbytes(rnd.randint(0, 3000))) for seq in range(rnd.randint(1, 6))]
               for _ in range(60)]
    for chunk_size in (1 << 40, 4096):
        files = []
        for batched in (False, True, "fallback"):
            out = io.BytesIO()
            w = (BatchWriter if batched else Writer)(out, chunk_size=chunk_size,
                                                     compression=CompressionType.ZSTD,
                                                     enable_data_crcs=True)
            if batched == "fallback":  # as under an mcap release whose writer state differs
                w._fast = False  # type: ignore[attr-defined]
            w.start(profile="afford", library="afford")
            sid = w.register_schema(name="s", encoding="jsonschema", data=b"{}")
            for topic in ("/a", "/b", "/c"):
                w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            for k, batch in enumerate(batches):
                if batched:
                    w.add_messages(batch)  # type: ignore[attr-defined]
                else:
                    for c, t, p, s, d in batch:
                        w.add_message(channel_id=c, log_time=t, publish_time=p, sequence=s,
                                      data=d)
                if k % 7 == 6:
                    w.flush()
            w.finish()
            files.append(out.getvalue())
        assert files[0] == files[1] == files[2]


def test_experience_payload_is_its_json(tmp_path: Path, small_log: Path) -> None:
    """The writer splices each snapshot's JSON (encoded once) into its experience: the payload
    is dumps(exp.to_dict()) whatever the strings hold, and whether or not src is the last dest."""
    import dataclasses

    from mcap.reader import make_reader

    from afford.logs.records import dumps

    e1, e2, e3 = _experiences(small_log)
    odd = dataclasses.replace(e3, action='x"src":{},"dest":{}\\', src_state='"dest":{}',
                              src=e1.dest, dest=e1.src)
    exps = [e1, e2, e3, odd, e1]
    p = tmp_path / "splice.mcap"
    with LogWriter(p, handle_signals=False) as w:
        for e in exps:
            w.experience(e)
    with open(p, "rb") as f:
        payloads = [m.data for _, c, m in make_reader(f).iter_messages(log_time_order=False)
                    if c.topic == TOPIC_EXPERIENCE]
    assert payloads == [dumps(e.to_dict()) for e in exps]


def test_dumps_plain_rejects_what_check_plain_rejects() -> None:
    """The writer's snapshot check (encode, then the full walk only where the text could hold
    a number out of range) gives check_plain's verdict and message."""
    import math

    from afford.logs.records import RecordError, check_plain, dumps, dumps_plain

    good = [{"a": [1e15, -1e15, 2**63 - 1, -(2**63) + 1, 1e-300, 123456789012345.6]},
            {"s": "1234567890123456789e+5", "b": True, "n": None}]
    for v in good:
        check_plain(v, "src")
        assert dumps_plain(v, "src") == dumps(v)
    bad = [1e15 * (1 + 1e-15), 1e16, -2e15, 1e300, 2**63, -(2**63), math.inf, -math.inf,
           math.nan, object()]
    for x in bad:
        v = {"pose": {"x": 1.0, "y": [0.5, x]}}
        with pytest.raises(RecordError) as want:
            check_plain(v, "src")
        with pytest.raises(RecordError) as got:
            dumps_plain(v, "src")
        assert str(got.value) == str(want.value) and "src.pose.y[1]" in str(got.value)


def test_dumps_is_strict_compact_json() -> None:
    """records.dumps (a C encoder built once, rebuilt every 4096 records) writes what
    json.dumps(separators=(",", ":"), allow_nan=False) writes, and refuses what it refuses."""
    import json
    import math

    from afford.logs.records import dumps

    values = [{"a": [1.5, 2e-05, -0.0, 10**18, True, None, "é\"\\\n"], "ü": {"x": {}}},
              {"t": [], "k": ({"y": 1e300},)}, {}]
    for k in range(5000):
        v = values[k % len(values)]
        assert dumps(v) == json.dumps(v, separators=(",", ":"), allow_nan=False).encode()
    for bad in (math.nan, math.inf, object()):
        with pytest.raises((ValueError, TypeError)):
            dumps({"a": [bad]})
