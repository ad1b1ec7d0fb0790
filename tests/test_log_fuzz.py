"""Damaged logs through the CLI: a clear answer for any bytes, and nothing intact is lost.

One small simulated log (500 experiences in chunks of 200) is damaged in many seeded ways:
truncated at random offsets, bit flips, zeroed and overwritten ranges, whole chunks, the
summary, footer, metadata and message index, files that are not MCAP or not afford logs, and
records that break their schema (``"holding": "false"``, NaN, Infinity, 1e308, unknown keys,
bad enums, invalid JSON, ...). Every damaged copy goes through ``python -m afford.cli
learn-conditions`` (strict reading) in a subprocess, is read in-process with the ``salvage``
policy, and some also go through ``afford replay`` (salvage). Outcome classes:

- ``error``: exit 2 and exactly one line on stderr, ``error: FILE: ...``;
- ``salvage``: exit 0 (replay) / a salvage read whose warnings name exactly what was lost:
  the experiences read are the base log's minus the ones the warnings name;
- ``located``: a salvage read whose warnings name the damaged bytes but cannot count the
  experiences in them (the message index is damaged too); what is read is still the base log's
  experiences in order, minus some;
- ``clean``: exit 0 and the file reads to exactly the base log's experiences (damage that lost
  nothing: in the summary, the footer or the closing magic, warned about or not);
- failures: ``traceback`` (on stderr, anywhere), ``hang`` (timeout), ``silent`` (an exit 0 or
  a salvage read whose experiences differ from what its warnings say), ``bad-error`` (exit 2
  with more than one line, or another exit status).

The default run tries about 55 damaged logs (about 30 s on 2 cores); ``-m slow`` tries several
hundred random ones and runs replay on every case, and repeats SIGINT / SIGTERM at random
moments of a running ``afford simulate`` and of the engine writing a log. ``python
tests/test_log_fuzz.py [--random N] [--replay]`` prints the outcome counts by class.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
import warnings
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from conftest import ENGINE_UNDER_SIGNAL, default_sigint  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-m", "afford.cli"]
MAGIC = b"\x89MCAP0\r\n"
FAST_GA = "ga:\n  population: 8\n  generations: 2\n  patience: 1\n  refine_every: 0\n"
FAILURES = ("traceback", "hang", "silent", "bad-error")
TIMEOUT = 120


# ------------------------------------------------------------------------------ the base log
@dataclass
class Base:
    path: Path
    data: bytes
    experiences: list[dict[str, Any]]
    chunks: list[tuple[int, int]]  # (start, length) of each chunk
    summary_start: int


def make_base(root: Path) -> Base:
    from afford.logs import TOPIC_EXPERIENCE, read_log
    from afford.logs.mcapfile import McapFile
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.worlds.foraging.config import load_world

    run = root / "base"
    run_simulate(load_world(ROOT / "configs" / "world" / "foraging.yaml"),
                 load_task(ROOT / "configs" / "tasks" / "forage-explore.yaml"), run, experiences=500,
                 seed=2, progress=False)
    path = run / "experiences.mcap"
    data = path.read_bytes()
    with open(path, "rb") as f:
        m = McapFile(f, len(data))
        m.open()
        assert m.indexed
        chunks = [(c.start, c.length) for c in m._chunk_indexes]
    import struct

    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    exps = [e.to_dict() for e in read_log(path, topics=(TOPIC_EXPERIENCE,)).experiences]
    assert len(exps) == 500 and len(chunks) >= 3
    return Base(path, data, exps, chunks, summary_start)


# ------------------------------------------------------------------------------ damaged copies
@dataclass
class Case:
    name: str
    data: bytes
    expect: str | None = None  # exact strict error (after "FILE: "), if known
    intact: bool = True  # the base log's experiences are what an undamaged read gives
    replay: bool = False  # also run afford replay in the default run


def rewrite(base: Base, edit: Callable[[str, int, bytes], bytes] | None = None,
            schema_name: dict[str, str] | None = None, encoding: str = "json",
            metadata: Callable[[str, dict[str, str]], dict[str, str]] | None = None,
            extra_channel: bool = False, chunk_size: int = 1 << 20) -> bytes:
    """The base log rewritten message by message through mcap's own writer."""
    import io

    from mcap.reader import make_reader
    from mcap.writer import Writer

    out = io.BytesIO()
    with open(base.path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary is not None
        w = Writer(out, chunk_size=chunk_size, enable_data_crcs=True)
        w.start(profile="afford", library="afford")
        ids: dict[int, int] = {}
        for cid, ch in summary.channels.items():
            s = summary.schemas[ch.schema_id]
            name = (schema_name or {}).get(ch.topic, s.name)
            sid = w.register_schema(name=name, encoding=s.encoding, data=s.data)
            ids[cid] = w.register_channel(topic=ch.topic, message_encoding=encoding, schema_id=sid)
        if extra_channel:
            sid = w.register_schema(name="Image", encoding="jsonschema", data=b"{}")
            extra = w.register_channel(topic="/camera", message_encoding="json", schema_id=sid)
        for md in r.iter_metadata():
            w.add_metadata(md.name, metadata(md.name, dict(md.metadata)) if metadata
                           else dict(md.metadata))
        seen: Counter[str] = Counter()
        for _, ch, msg in r.iter_messages(log_time_order=False):
            i = seen[ch.topic]
            seen[ch.topic] += 1
            data = edit(ch.topic, i, msg.data) if edit else msg.data
            w.add_message(channel_id=ids[ch.id], log_time=msg.log_time,
                          publish_time=msg.publish_time, data=data)
            if extra_channel and i % 50 == 0:
                w.add_message(channel_id=extra, log_time=msg.log_time,
                              publish_time=msg.publish_time, data=b'{"pixels": [1, 2]}')
        w.finish()
    return out.getvalue()


def on_record(topic: str, k: int, change: Callable[[dict[str, Any]], Any],
              raw: dict[str, bytes] | None = None) -> Callable[[str, int, bytes], bytes]:
    """An edit changing record ``k`` of ``topic``; ``raw`` replaces "<name>" by raw JSON."""
    def edit(t: str, i: int, data: bytes) -> bytes:
        if t != topic or i != k:
            return data
        d = json.loads(data)
        out = change(d)
        text = out if isinstance(out, bytes) else json.dumps(d).encode()
        for key, token in (raw or {}).items():
            text = text.replace(f'"<{key}>"'.encode(), token)
        return text
    return edit


def flip(data: bytes, at: int, bit: int = 0x10) -> bytes:
    b = bytearray(data)
    b[at] ^= bit
    return bytes(b)


def overwrite(data: bytes, start: int, fill: bytes) -> bytes:
    return data[:start] + fill + data[start + len(fill):]


def foreign_mcap(chunked: bool = True) -> bytes:
    import io

    from mcap.writer import Writer

    out = io.BytesIO()
    w = Writer(out, use_chunking=chunked)
    w.start(profile="ros2", library="other")
    sid = w.register_schema(name="Image", encoding="jsonschema", data=b"{}")
    cid = w.register_channel(topic="/camera/image", message_encoding="json", schema_id=sid)
    for t in range(20):
        w.add_message(channel_id=cid, log_time=t, publish_time=t, data=b'{"w": 1}')
    w.finish()
    return out.getvalue()


def empty_afford_mcap(work: Path) -> bytes:
    from afford.logs import LogWriter

    tmp = work / "empty-afford.mcap"
    with LogWriter(tmp, handle_signals=False):
        pass
    return tmp.read_bytes()


def fixed_cases(base: Base) -> list[Case]:
    d, ch = base.data, base.chunks
    s1, n1 = ch[1]
    exp_ = "/afford/experience"
    import struct

    md_start = 8 + 9 + struct.unpack_from("<Q", d, 9)[0]  # the first metadata record (afford)
    cases = [
        Case("empty file", b"", "not an MCAP file (bad magic bytes)", intact=False),
        Case("text file", b"hello, I am not an MCAP file\n", "not an MCAP file (bad magic bytes)",
             intact=False),
        Case("one magic", MAGIC, "an empty MCAP file (no records): not an afford log",
             intact=False),
        Case("two magics", MAGIC * 2, "an empty MCAP file (no records): not an afford log",
             intact=False, replay=True),
        Case("magic + junk", MAGIC + random.Random(1).randbytes(3000), intact=False),
        Case("junk", random.Random(2).randbytes(5000), "not an MCAP file (bad magic bytes)",
             intact=False),
        Case("foreign MCAP", foreign_mcap(), intact=False, replay=True),
        Case("foreign MCAP, unchunked", foreign_mcap(chunked=False), intact=False),
        Case("afford channels, no messages", empty_afford_mcap(base.path.parent.parent),
             intact=False, replay=True),
        Case("flip in chunk 1", flip(d, s1 + n1 // 2), replay=True),
        *[Case(f"flip in chunk {k}", flip(d, ch[k][0] + ch[k][1] // 3)) for k in (0, 2)],
        Case("zeroed chunk 1", overwrite(d, s1, bytes(n1))),
        Case("zeroed chunk 1 header", overwrite(d, s1, bytes(9))),
        Case("chunk 1 claims a huge length", overwrite(d, s1 + 1, b"\xff" * 8)),
        Case("cut mid chunk 1", d[:s1 + n1 // 2], replay=True),
        Case("cut at chunk 2", d[:ch[2][0]]),
        Case("cut after the data end", d[:base.summary_start]),
        Case("cut in the summary", d[:base.summary_start + 40]),
        Case("last byte missing", d[:-1]),
        Case("flip in the summary", flip(d, base.summary_start + 60)),
        Case("flip in the footer", flip(d, len(d) - 8 - 12)),
        Case("flip in the closing magic", flip(d, len(d) - 3)),
        Case("flip in the afford metadata", flip(d, md_start + 30)),
        Case("flip in a message index", flip(d, ch[0][0] + ch[0][1] + 30)),
        # records that break their schema (the strict message is exact)
        Case("holding 'false'", rewrite(base, on_record(exp_, 250, lambda r: r["src"].update(
            holding="false"))), "experience 250: key 'src.holding': expected a boolean, got "
            "'false' (500 experiences in the file)", replay=True),
        Case("NaN reward", rewrite(base, on_record(exp_, 250, lambda r: r.update(reward="<x>"),
                                                   {"x": b"NaN"})),
             "experience 250: not strict JSON: NaN is not a number (500 experiences in the file)"),
        Case("Infinity t_end", rewrite(base, on_record(exp_, 3, lambda r: r.update(t_end="<x>"),
                                                       {"x": b"Infinity"})),
             "experience 3: not strict JSON: Infinity is not a number (500 experiences in the "
             "file)"),
        Case("-Infinity in a pose", rewrite(base, on_record(exp_, 499, lambda r: r["dest"][
            "pose"].update(x="<x>"), {"x": b"-Infinity"})),
             "experience 499: not strict JSON: -Infinity is not a number (500 experiences in the "
             "file)"),
        Case("1e308 reward", rewrite(base, on_record(exp_, 250, lambda r: r.update(reward=1e308))),
             "experience 250: key 'reward': expected a finite number within +-1e15, got 1e+308 "
             "(500 experiences in the file)"),
        Case("1e400 sonar", rewrite(base, on_record(exp_, 7, lambda r: r["src"]["sonar"].__setitem__(
            0, "<x>"), {"x": b"1e400"})),
             "experience 7: key 'src.sonar[0]': expected a finite number within +-1e15, got "
             "Infinity (500 experiences in the file)"),
        Case("unknown nested key", rewrite(base, on_record(exp_, 250, lambda r: r["src"]["pose"]
                                                          .update(z=0.0))),
             "experience 250: key 'src.pose.z': unknown key (expected x, y, theta) (500 "
             "experiences in the file)"),
        Case("unknown key", rewrite(base, on_record(exp_, 0, lambda r: r.update(color="red"))),
             "experience 0: key 'color': unknown key (expected episode, step, action, outcome, "
             "degree, reward, src, dest, t_start, t_end, terminated, truncated, src_state, "
             "dest_state) (500 experiences in the file)"),
        Case("missing key", rewrite(base, on_record(exp_, 9, lambda r: r.pop("dest"))),
             "experience 9: key 'dest': missing (500 experiences in the file)"),
        Case("unknown outcome", rewrite(base, on_record(exp_, 9, lambda r: r.update(
            outcome="maybe"))), "experience 9: key 'outcome': expected one of success, failure, "
            "got 'maybe' (500 experiences in the file)"),
        Case("unknown action", rewrite(base, on_record(exp_, 9, lambda r: r.update(
            action="fly"))), "experience 9: key 'action': expected one of find, goto, pick, drop, "
            "got 'fly' (500 experiences in the file)"),
        Case("float step", rewrite(base, on_record(exp_, 9, lambda r: r.update(step=3.5))),
             "experience 9: key 'step': expected an integer >= 0, got 3.5 (500 experiences in the "
             "file)"),
        Case("integer boolean", rewrite(base, on_record(exp_, 9, lambda r: r.update(
            terminated=1))), "experience 9: key 'terminated': expected a boolean, got 1 (500 "
            "experiences in the file)"),
        Case("unknown colour", rewrite(base, on_record(exp_, 9, lambda r: r["src"].update(
            visible=[{"id": 1, "color": "mauve", "shape": "circle", "size": 1.0,
                      "distance": 1.0, "bearing": 0.0}]))),
             "experience 9: key 'src.visible[0].color': expected one of red, green, blue, "
             "yellow, purple, orange, got 'mauve' (500 experiences in the file)"),
        Case("invalid JSON", rewrite(base, on_record(exp_, 9, lambda r: b'{"episode": 0, "st'))),
        Case("not UTF-8", rewrite(base, on_record(exp_, 9, lambda r: b'{"episode": "\xff\xfe"}'))),
        Case("deeply nested layout", rewrite(base, on_record(
            "/afford/episode", 0, lambda r: b'{"episode":0,"event":"start","t":0,"layout":'
            + b"[" * 100_000 + b"]" * 100_000 + b"}")), replay=True),
        Case("trajectory lengths differ", rewrite(base, on_record(
            "/afford/trajectory", 5, lambda r: r["x"].append(1.0))), replay=True),
        Case("episode event 'begin'", rewrite(base, on_record(
            "/afford/episode", 2, lambda r: r.update(event="begin"))), replay=True),
        Case("layout object without a position", rewrite(base, on_record(
            "/afford/episode", 0, lambda r: [o.pop("x") for o in r["layout"]["objects"]])),
            replay=True),
        Case("unknown schema", rewrite(base, schema_name={exp_: "afford.Experience.v9"}),
             "channel /afford/experience has unknown schema 'afford.Experience.v9' (expected "
             "'afford.Experience.v1'; written by another afford version?)", intact=False),
        Case("message encoding cbor", rewrite(base, encoding="cbor"),
             "channel /afford/experience has message encoding 'cbor', expected 'json'",
             intact=False),
        Case("schema version 2", rewrite(base, metadata=lambda n, m: {**m, "schema_version": "2"}
                                         if n == "afford" else m),
             "log schema version '2' is not supported (expected '1')", intact=False),
        Case("unknown world", rewrite(base, metadata=lambda n, m: {**m, "world": "nowhere"}
                                      if n == "afford" else m), intact=False),
        Case("config not YAML", rewrite(base, metadata=lambda n, m: {"yaml": "a: [b"}
                                        if n == "config" else m), replay=True),
        # the metadata config is read with the bounded loader of config files (issue 20)
        Case("config nested 3000 deep", rewrite(base, metadata=lambda n, m: {
            "yaml": "world: " + "[" * 3000 + "]" * 3000 + "\n"} if n == "config" else m),
            replay=True),
        Case("config of 2 MiB", rewrite(base, metadata=lambda n, m: {
            "yaml": m["yaml"] + "junk: [" + "0, " * 700_000 + "0]\n"} if n == "config" else m),
            replay=True),
        Case("cut before the first experience", d[:ch[0][0]], intact=False, replay=True),
        Case("a foreign channel beside", rewrite(base, extra_channel=True)),
    ]
    return cases


def random_cases(base: Base, rng: random.Random, n: int) -> list[Case]:
    d = base.data
    out: list[Case] = []
    kinds = ("cut", "flip", "zeros", "garbage")
    for i in range(n):
        kind = kinds[i % len(kinds)]
        at = rng.randrange(len(d))
        if kind == "cut":
            out.append(Case(f"cut at {at}", d[:at]))
        elif kind == "flip":
            out.append(Case(f"flip bit at {at}", flip(d, at, 1 << rng.randrange(8))))
        elif kind == "zeros":
            k = rng.choice((1, 8, 64, 1024, 20_000))
            out.append(Case(f"{k} zeros at {at}", overwrite(d, at, bytes(min(k, len(d) - at)))))
        else:
            k = rng.choice((16, 512, 4096))
            out.append(Case(f"{k} random bytes at {at}",
                            overwrite(d, at, rng.randbytes(min(k, len(d) - at)))))
    return out


# ------------------------------------------------------------------------------ outcomes
@dataclass
class Outcome:
    case: str
    tool: str
    cls: str
    detail: str = ""
    messages: list[str] = field(default_factory=list)  # the salvage read's warnings
    lost: int | None = 0  # experiences of the base log not read (None: unknown)


@dataclass
class Report:
    outcomes: list[Outcome] = field(default_factory=list)

    def counts(self, tool: str) -> Counter[str]:
        return Counter(o.cls for o in self.outcomes if o.tool == tool)

    def failures(self) -> list[Outcome]:
        return [o for o in self.outcomes if o.cls in FAILURES]


def _lost(messages: list[str], n: int) -> set[int] | None:
    """The experiences the salvage warnings say were lost (None: not countable)."""
    lost: set[int] = set()
    for m in messages:
        if "is unknown" in m or "unreadable records" in m or "definition was lost" in m:
            return None
        for a, b in re.findall(r"experiences (\d+)–(\d+)", m):
            lost.update(range(int(a), int(b) + 1))
        for a in re.findall(r"chunk \d+ \(experience (\d+)[;,]", m):
            lost.add(int(a))
        for a in re.findall(r": experience (\d+): ", m):
            lost.add(int(a))
        t = re.search(r"truncated after experience (\d+)", m)
        if t:
            lost.update(range(int(t.group(1)) + 1, n))
        if "truncated before the first experience" in m:
            lost.update(range(n))
    return lost


def _subsequence(got: list[Any], base: list[Any]) -> bool:
    it = iter(base)
    return all(any(g == b for b in it) for g in got)


def salvage_outcome(case: Case, path: Path, base: Base) -> Outcome:
    """Read ``path`` in-process with the salvage policy and check what was lost."""
    from afford.errors import LogError
    from afford.logs import read_log

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            log = read_log(path, policy="salvage")
        except LogError as e:
            line = str(e)
            ok = "\n" not in line and line.startswith(f"{path}: ")
            return Outcome(case.name, "salvage", "error" if ok else "bad-error", line, lost=None)
        except Exception as e:  # noqa: BLE001 - the point of the test
            return Outcome(case.name, "salvage", "traceback", f"{type(e).__name__}: {e}",
                           lost=None)
    msgs = [str(w.message) for w in caught]
    got = [e.to_dict() for e in log.experiences]
    detail = "; ".join(msgs)
    if not case.intact:
        return Outcome(case.name, "salvage", "salvage" if msgs else "clean", detail, msgs, None)
    lost = _lost(msgs, len(base.experiences))
    if lost is None:
        ok = bool(msgs) and _subsequence(got, base.experiences)
        return Outcome(case.name, "salvage", "located" if ok else "silent", detail, msgs, None)
    want = [e for i, e in enumerate(base.experiences) if i not in lost]
    if got != want:
        return Outcome(case.name, "salvage", "silent",
                       f"read {len(got)}, warnings account for {len(want)}: {msgs}", msgs, None)
    return Outcome(case.name, "salvage", "salvage" if msgs else "clean", detail, msgs, len(lost))


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str] | None:
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=TIMEOUT, cwd=cwd,
                              env={**os.environ, "COLUMNS": "400", "NO_COLOR": "1"})
    except subprocess.TimeoutExpired:
        return None


def cli_outcome(case: Case, tool: str, path: Path, work: Path, base: Base,
                salvage: Outcome) -> Outcome:
    if tool == "learn-conditions":
        ga = work / "fast_ga.yaml"
        args = [*CLI, "learn-conditions", str(path), "--ga", str(ga), "--out",
                str(work / f"{path.stem}.conditions.yaml")]
    else:
        args = [*CLI, "replay", str(path), "--out", str(work / f"{path.stem}.rrd")]
    p = _run(args, work)
    if p is None:
        return Outcome(case.name, tool, "hang")
    err = p.stderr
    if "Traceback" in err or "Traceback" in p.stdout:
        return Outcome(case.name, tool, "traceback", err[-3000:])
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if p.returncode == 2:
        ok = len(lines) == 1 and lines[0].startswith(f"error: {path}: ")
        if ok and tool == "learn-conditions" and case.expect is not None:
            ok = lines[0].startswith(f"error: {path}: {case.expect}")
        return Outcome(case.name, tool, "error" if ok else "bad-error", err.strip())
    if p.returncode != 0:
        return Outcome(case.name, tool, "bad-error", f"exit {p.returncode}: {err.strip()}")
    warned = [ln[len("warning: "):] for ln in lines if ln.startswith("warning: ")]
    if tool == "learn-conditions":  # strict: exit 0 only for a log that lost no experience
        intact = salvage.lost == 0 or (not case.intact and salvage.cls == "clean")
        return Outcome(case.name, tool, "clean" if intact else "silent", "; ".join(warned))
    # replay reads with the salvage policy: its warnings about the log are the salvage read's
    about = [w for w in warned if w.startswith(f"{path}: ")]
    if salvage.cls in ("salvage", "located", "clean") and about == salvage.messages:
        return Outcome(case.name, tool, salvage.cls, "; ".join(about))
    return Outcome(case.name, tool, "silent", f"{about} vs {salvage.messages}")


def run_cases(base: Base, cases: list[Case], work: Path, replay_all: bool = False,
              workers: int = 2) -> Report:
    (work / "fast_ga.yaml").write_text(FAST_GA)
    report = Report()

    paths = []
    salvaged = []
    for k, case in enumerate(cases):  # in-process, one at a time (warnings are per process)
        path = work / f"case{k:04d}.mcap"
        path.write_bytes(case.data)
        paths.append(path)
        salvaged.append(salvage_outcome(case, path, base))

    def one(k: int) -> list[Outcome]:
        case, path, s = cases[k], paths[k], salvaged[k]
        out = [s, cli_outcome(case, "learn-conditions", path, work, base, s)]
        if replay_all or case.replay:
            out.append(cli_outcome(case, "replay", path, work, base, s))
        return out

    with ThreadPoolExecutor(max_workers=workers) as pool:  # the CLI runs, in parallel
        for outs in pool.map(one, range(len(cases))):
            report.outcomes.extend(outs)
    return report


def summary(report: Report) -> str:
    lines = []
    for tool in ("learn-conditions", "replay", "salvage"):
        c = report.counts(tool)
        if c:
            lines.append(f"{tool}: {sum(c.values())} damaged logs: " +
                         ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    return "\n".join(lines)


# ------------------------------------------------------------------------------ the tests
@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Base:
    return make_base(tmp_path_factory.mktemp("fuzz"))


def _check(report: Report) -> None:
    print("\n" + summary(report))
    bad = report.failures()
    assert not bad, "\n".join(f"{o.tool} / {o.case}: {o.cls}: {o.detail[:600]}" for o in bad)


def test_fuzz_damaged_logs(base: Base, tmp_path: Path) -> None:
    cases = fixed_cases(base) + random_cases(base, random.Random(20240611), 8)
    report = run_cases(base, cases, tmp_path)
    _check(report)
    by = {(o.case, o.tool): o for o in report.outcomes}
    # the headline cases, exactly
    assert by[("flip in chunk 1", "learn-conditions")].cls == "error"
    assert by[("flip in chunk 1", "salvage")].cls == "salvage"
    assert "chunk 1 (experiences 200–399" in by[("flip in chunk 1", "salvage")].detail
    assert "; 300 of 500 experiences read" in by[("flip in chunk 1", "salvage")].detail
    assert by[("cut mid chunk 1", "salvage")].detail.endswith(
        "truncated after experience 199 (file not finished); 200 experiences read")
    assert by[("holding 'false'", "salvage")].detail.endswith(
        "experience 250: key 'src.holding': expected a boolean, got 'false'; 499 of 500 "
        "experiences read")
    for name in ("foreign MCAP", "two magics"):
        assert by[(name, "replay")].cls == "error"
    assert "no afford channels" in by[("foreign MCAP", "replay")].detail
    for name in ("flip in the summary", "flip in the footer", "flip in the closing magic"):
        assert by[(name, "learn-conditions")].cls == "clean", by[(name, "learn-conditions")]
    # issue 20: a metadata config nested 3000 deep (was a RecursionError) or of 2 MiB (30 MB
    # took replay 64 s) is a one-line error naming the log and the key; learn-conditions does
    # not read it
    for name, why in (("config nested 3000 deep", "nested deeper than 50 levels"),
                      ("config of 2 MiB", "larger than 1 MiB")):
        o = by[(name, "replay")]
        assert o.cls == "error" and "metadata 'config'" in o.detail and why in o.detail, o
        assert by[(name, "learn-conditions")].cls == "clean"
    # a log with no readable experience is no recording (it was exit 0, an empty .rrd)
    for name in ("afford channels, no messages", "cut before the first experience"):
        o = by[(name, "replay")]
        assert o.cls == "error" and "no readable experiences" in o.detail, o


@pytest.mark.slow
def test_fuzz_many_random_damages(base: Base, tmp_path: Path) -> None:
    cases = random_cases(base, random.Random(7), 400)
    report = run_cases(base, cases, tmp_path, replay_all=False)
    _check(report)


@pytest.mark.slow
def test_fuzz_replay_on_every_case(base: Base, tmp_path: Path) -> None:
    cases = fixed_cases(base) + random_cases(base, random.Random(11), 40)
    _check(run_cases(base, cases, tmp_path, replay_all=True))


# ------------------------------------------------------------------------------ signals
def _signal_run(args: list[str], log: Path, sig: int, delay: float) -> tuple[int, str]:
    p = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                         preexec_fn=default_sigint)  # not the ignored SIGINT of a background job
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(
            q.exists() for q in [log, *log.parent.parent.glob(f".{log.parent.name}.tmp-*/"
                                                               f"{log.name}")]):
        time.sleep(0.01)
    time.sleep(delay)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    return p.returncode, err


def _paired_and_finished(path: Path) -> int:
    from afford.logs import read_log

    log = read_log(path)  # strict: finished, every record valid, nothing lost
    exps = {(e.episode, e.step) for e in log.experiences}
    trajs = {(int(t["episode"]), int(t["step"])) for t in log.trajectories}
    assert trajs == exps, (sorted(trajs - exps)[:3], sorted(exps - trajs)[:3])
    return len(log.experiences)


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_repeated_signals_at_random_moments(tmp_path: Path) -> None:
    """SIGINT / SIGTERM while the engine (pymunk) writes a log: the file is finished, every
    trajectory has its experience, exit 130 / 143, never a traceback (30 runs)."""
    rng = random.Random(5)
    cfg = ROOT / "configs" / "world" / "foraging.yaml"
    task = ROOT / "configs" / "tasks" / "forage-explore.yaml"
    results: Counter[str] = Counter()
    for i in range(30):
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        path = tmp_path / f"run{i}" / "experiences.mcap"
        rc, err = _signal_run([sys.executable, "-c", ENGINE_UNDER_SIGNAL, str(cfg),
                               str(path.parent), str(task), "20"],
                              path, sig, rng.uniform(0.0, 2.0))
        assert "Traceback" not in err, err
        assert rc == 128 + sig, (rc, err)
        n = _paired_and_finished(path)
        results[f"{signal.Signals(sig).name} exit {rc}, finished, paired"] += 1
        assert n >= 0
    print(dict(results))


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="signals")
def test_cli_simulate_interrupted(tmp_path: Path) -> None:
    """``afford simulate`` interrupted at random moments: exit 130 (SIGINT) / 143 (SIGTERM),
    one line, no traceback; whatever log is left reads strictly (finished) and is paired."""
    rng = random.Random(9)
    for i in range(12):
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        out = tmp_path / f"sim{i}"
        rc, err = _signal_run([*CLI, "simulate", "--experiences", "1000000", "--out", str(out)],
                              out / "experiences.mcap", sig, rng.uniform(0.0, 2.0))
        assert "Traceback" not in err, err
        assert rc == 128 + sig, (rc, err)
        if sig == signal.SIGINT:
            assert "interrupted" in err
        for log in [out / "experiences.mcap", *tmp_path.glob(f".sim{i}.tmp-*/experiences.mcap")]:
            if log.exists():
                _paired_and_finished(log)


if __name__ == "__main__":  # outcome counts by class, for reports
    import argparse
    import tempfile

    ap = argparse.ArgumentParser(description="afford log fuzz: outcome counts by class")
    ap.add_argument("--random", type=int, default=8, help="random damages besides the fixed ones")
    ap.add_argument("--seed", type=int, default=20240611)
    ap.add_argument("--replay", action="store_true", help="run afford replay on every case")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        b = make_base(Path(d))
        rep = run_cases(b, fixed_cases(b) + random_cases(b, random.Random(a.seed), a.random),
                        Path(d), replay_all=a.replay)
        print(summary(rep))
        for o in rep.failures():
            print(f"FAIL {o.tool} / {o.case}: {o.cls}: {o.detail[:800]}")
