"""MCAP experience logs: round trip, determinism, crash safety, bad input."""

from __future__ import annotations

from conftest import EXPLORE  # noqa: E402

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from afford.worlds.foraging.config import WorldConfig
from afford.errors import LogError
from afford.logs import SCHEMAS, TOPIC_EXPERIENCE, read_log
from afford.simulate import run_simulate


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
    assert set(topics) == set(SCHEMAS)
    for _topic, schema in topics.items():
        assert schema.encoding == "jsonschema"
        assert json.loads(schema.data)["type"] == "object"
    assert all(ch.message_encoding == "json" for ch in summary.channels.values())


def test_same_seed_same_experiences(tmp_path: Path, foraging: WorldConfig) -> None:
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
    with pytest.warns(UserWarning, match=r"truncated .* recovered \d+ experiences"):
        log = read_log(p)
    assert log.truncated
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


def _run_and_kill(tmp_path: Path, sig: int) -> Path:
    out = tmp_path / f"killed{sig}"
    cfg = Path(__file__).resolve().parent.parent / "configs" / "world" / "foraging.yaml"
    task = cfg.parent.parent / "tasks" / "explore.yaml"
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(cfg), str(out), str(task)])
    log = out / "experiences.mcap"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # wait until at least two chunks are on disk
        if log.exists() and log.stat().st_size > 60_000:
            break
        time.sleep(0.2)
    time.sleep(1.5)
    proc.send_signal(sig)
    proc.wait(timeout=30)
    return out


def test_kill_9_loses_at_most_the_last_chunk(tmp_path: Path) -> None:
    out = _run_and_kill(tmp_path, signal.SIGKILL)
    with pytest.warns(UserWarning, match="truncated"):
        log = read_log(out)
    assert log.truncated
    n = len(log.experiences)
    assert n >= 200, n
    steps = [(e.episode, e.step) for e in log.experiences]
    assert steps == sorted(steps)  # a prefix, in order, nothing corrupt
    assert log.metadata["afford"]["kind"] == "simulate"


@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_sigterm_finishes_the_file(tmp_path: Path) -> None:
    out = _run_and_kill(tmp_path, signal.SIGTERM)
    log = read_log(out)  # finished properly: no truncation warning
    assert not log.truncated and len(log.experiences) >= 200
