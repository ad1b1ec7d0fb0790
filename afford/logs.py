"""Experience logs in MCAP: JSON messages with JSON-schema schemas (docs/architecture.md, "Logs").

Channels
    ``/afford/experience``  one message per experience (:class:`afford.types.Experience`)
    ``/afford/trajectory``  agent pose during each skill at the control rate (arrays per skill),
                            and the skill's object ``events`` (e.g. where a drop put an object)
    ``/afford/episode``     episode start (object layout) and end (return, length)
Metadata records
    ``afford``  schema version, afford version, kind of run, seed, world kind; ``config`` the
    resolved config. The experience schema embeds the world's snapshot schema and skill names.

Crash safety: :class:`LogWriter` finishes a chunk and flushes the file at least every
``flush_seconds`` or every ``flush_every`` experiences, so a killed run loses at most the last
unflushed chunk; it finishes the file properly on SIGINT/SIGTERM (and on ``close``).
:func:`read_log` reads a finished file through its index and salvages a truncated one by
streaming up to its last complete chunk, with a warning.
"""

from __future__ import annotations

import io
import json
import os
import signal
import struct
import sys
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, BinaryIO

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from afford.errors import AffordError, LogError
from afford.types import Experience, JSONDict

SCHEMA_VERSION = "1"
PROFILE = "afford"
TOPIC_EXPERIENCE = "/afford/experience"
TOPIC_TRAJECTORY = "/afford/trajectory"
TOPIC_EPISODE = "/afford/episode"
MAGIC = b"\x89MCAP0\r\n"

_NUM = {"type": "number"}
#: Placeholder for a world's snapshot schema (``WorldKind.snapshot_schema``).
_SNAPSHOT: JSONDict = {"type": "object"}
_EVENT = {"type": "object", "required": ["kind", "object"],
          "properties": {"kind": {"type": "string"}, "object": {"type": "object"}}}
SCHEMAS: dict[str, tuple[str, JSONDict]] = {
    TOPIC_EXPERIENCE: (f"afford.Experience.v{SCHEMA_VERSION}", {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "afford experience: one execution of one action",
        "type": "object",
        "required": ["episode", "step", "action", "outcome", "degree", "reward", "src", "dest",
                     "t_start", "t_end", "terminated", "truncated"],
        "properties": {
            "episode": {"type": "integer"}, "step": {"type": "integer"},
            "action": {"type": "string"},
            "outcome": {"type": "string", "enum": ["success", "failure"]},
            "degree": _NUM, "reward": _NUM, "src": _SNAPSHOT, "dest": _SNAPSHOT,
            "t_start": _NUM, "t_end": _NUM, "terminated": {"type": "boolean"},
            "truncated": {"type": "boolean"},
            "src_state": {"type": ["string", "null"]}, "dest_state": {"type": ["string", "null"]},
        },
    }),
    TOPIC_TRAJECTORY: (f"afford.Trajectory.v{SCHEMA_VERSION}", {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "afford trajectory: robot pose during one action at the control rate",
        "type": "object",
        "required": ["episode", "step", "action", "t", "x", "y", "theta"],
        "properties": {"episode": {"type": "integer"}, "step": {"type": "integer"},
                       "action": {"type": "string"},
                       "t": {"type": "array", "items": _NUM}, "x": {"type": "array", "items": _NUM},
                       "y": {"type": "array", "items": _NUM},
                       "theta": {"type": "array", "items": _NUM},
                       "events": {"type": "array", "items": _EVENT}},
    }),
    TOPIC_EPISODE: (f"afford.Episode.v{SCHEMA_VERSION}", {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "afford episode event: start (layout) or end (return, length)",
        "type": "object",
        "required": ["episode", "event", "t"],
        "properties": {"episode": {"type": "integer"},
                       "event": {"type": "string", "enum": ["start", "end"]}, "t": _NUM,
                       "seed": {"type": "integer"}, "layout": {"type": "object"},
                       "return": _NUM, "discounted_return": _NUM, "length": {"type": "integer"},
                       "evaluation": {"type": "boolean"}},
    }),
}
KNOWN_SCHEMAS = {name: topic for topic, (name, _) in SCHEMAS.items()}


def schemas_for(snapshot_schema: JSONDict | None = None,
                skills: tuple[str, ...] | None = None) -> dict[str, tuple[str, JSONDict]]:
    """The channel schemas with a world's snapshot schema and skill names filled in."""
    out = json.loads(json.dumps(SCHEMAS))
    exp = out[TOPIC_EXPERIENCE][1]["properties"]
    if snapshot_schema is not None:
        exp["src"] = exp["dest"] = snapshot_schema
    if skills is not None:
        exp["action"] = {"type": "string", "enum": list(skills)}
    return {k: (v[0], v[1]) for k, v in out.items()}


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


class LogWriter:
    """Append-only, crash-safe MCAP writer of experiences, trajectories and episode events.

    Use as a context manager. Log times are a monotonically increasing logical clock
    (1 ms per message) so that files from different runs compare byte-for-byte when the
    content is the same; simulated time is inside every message.
    """

    def __init__(self, path: Path | str, metadata: dict[str, dict[str, str]] | None = None,
                 flush_every: int = 200, flush_seconds: float = 1.0,
                 handle_signals: bool = True, snapshot_schema: JSONDict | None = None,
                 skills: tuple[str, ...] | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._w = Writer(self._f, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        self._w.start(profile=PROFILE, library="afford")
        self._channels: dict[str, int] = {}
        for topic, (name, schema) in schemas_for(snapshot_schema, skills).items():
            sid = self._w.register_schema(name=name, encoding="jsonschema",
                                          data=json.dumps(schema).encode())
            self._channels[topic] = self._w.register_channel(topic=topic, message_encoding="json",
                                                             schema_id=sid)
        for name, data in (metadata or {}).items():
            self._w.add_metadata(name, {k: str(v) for k, v in data.items()})
        self.flush_every = flush_every
        self.flush_seconds = flush_seconds
        self._since_flush = 0
        self._last_flush = time.monotonic()
        self._seq = 0
        self._clock = 0
        self.n_experiences = 0
        self.closed = False
        self._old_handlers: dict[int, Any] = {}
        if handle_signals:
            self._install_signal_handlers()
        self.flush()

    # ------------------------------------------------------------------ signals
    def _install_signal_handlers(self) -> None:
        import threading

        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old_handlers[sig] = signal.signal(sig, self._on_signal)
            except (ValueError, OSError):
                pass

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.close()
        self._restore_handlers()
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        sys.exit(128 + signum)

    def _restore_handlers(self) -> None:
        for sig, h in self._old_handlers.items():
            try:
                signal.signal(sig, h)
            except (ValueError, OSError):
                pass
        self._old_handlers = {}

    # ------------------------------------------------------------------ writing
    def _write(self, topic: str, data: JSONDict) -> None:
        if self.closed:
            raise ValueError(f"{self.path}: log is closed")
        self._clock += 1_000_000
        payload = json.dumps(data, separators=(",", ":")).encode()
        self._w.add_message(channel_id=self._channels[topic], log_time=self._clock,
                            publish_time=self._clock, sequence=self._seq, data=payload)
        self._seq += 1

    def experience(self, exp: Experience) -> None:
        self._write(TOPIC_EXPERIENCE, exp.to_dict())
        self.n_experiences += 1
        self._since_flush += 1
        if (self._since_flush >= self.flush_every
                or time.monotonic() - self._last_flush >= self.flush_seconds):
            self.flush()

    def trajectory(self, episode: int, step: int, action: str,
                   trace: list[tuple[float, float, float, float]],
                   events: list[JSONDict] | None = None) -> None:
        data: JSONDict = {
            "episode": episode, "step": step, "action": action,
            "t": [round(p[0], 6) for p in trace], "x": [round(p[1], 2) for p in trace],
            "y": [round(p[2], 2) for p in trace], "theta": [round(p[3], 5) for p in trace]}
        if events is not None:
            data["events"] = events
        self._write(TOPIC_TRAJECTORY, data)

    def episode(self, data: JSONDict) -> None:
        self._write(TOPIC_EPISODE, data)

    def flush(self) -> None:
        """Finish the current chunk and push it to the OS (survives kill -9 of this process)."""
        if self.closed:
            return
        self._w.flush()
        self._since_flush = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._w.finish()
            self._f.flush()
            os.fsync(self._f.fileno())
        finally:
            self._f.close()
            self._restore_handlers()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------- reading
@dataclass
class Log:
    """Everything read back from one experience log."""

    path: Path
    experiences: list[Experience] = field(default_factory=list)
    trajectories: list[JSONDict] = field(default_factory=list)
    episodes: list[JSONDict] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: bool = False
    raw_experiences: list[JSONDict] = field(default_factory=list, repr=False)

    @property
    def world(self) -> str:
        """The world kind that wrote the log (logs from before worlds were named: foraging)."""
        return self.metadata.get("afford", {}).get("world", "foraging")

    @property
    def config(self) -> JSONDict | None:
        import yaml

        text = self.metadata.get("config", {}).get("yaml")
        return yaml.safe_load(text) if text else None


def resolve_log_path(path: Path | str) -> Path:
    """A run folder means its ``experiences.mcap``; a file is taken as it is."""
    p = Path(path)
    if p.is_dir():
        q = p / "experiences.mcap"
        if not q.exists():
            raise LogError(f"{p}: not a run folder (expected {q.name} inside it)")
        return q
    if not p.exists():
        raise LogError(f"{p}: log file not found")
    return p


def _check_schema(schema: Schema | None, channel: Channel, path: Path) -> str:
    if channel.topic not in SCHEMAS:
        return ""  # foreign channels are ignored
    if schema is None or schema.name not in KNOWN_SCHEMAS:
        got = schema.name if schema is not None else "no schema"
        raise LogError(f"{path}: channel {channel.topic} has unknown schema {got!r} "
                       f"(expected {SCHEMAS[channel.topic][0]!r}; written by another afford version?)")
    return channel.topic


def _check_metadata(md: dict[str, dict[str, str]], path: Path) -> None:
    v = md.get("afford", {}).get("schema_version")
    if v is not None and v != SCHEMA_VERSION:
        raise LogError(f"{path}: log schema version {v!r} is not supported (expected {SCHEMA_VERSION!r})")


def read_log(path: Path | str, topics: tuple[str, ...] = (TOPIC_EXPERIENCE, TOPIC_TRAJECTORY,
                                                          TOPIC_EPISODE),
             warn: bool = True) -> Log:
    """Read an afford log (or run folder). Truncated files are salvaged with a warning.

    Experiences are decoded with the snapshot decoder of the world kind that wrote the log.
    """
    log = _read_raw(path, topics, warn)
    from afford.worlds import get_kind

    try:
        decode = get_kind(log.world).snapshot_from_dict
    except AffordError as e:
        raise LogError(f"{log.path}: {e}") from None
    for i, d in enumerate(log.raw_experiences):
        try:
            log.experiences.append(Experience.from_dict(d, decode))
        except (KeyError, TypeError, ValueError) as e:
            raise LogError(f"{log.path}: experience {i} is not a valid {log.world} experience "
                           f"({type(e).__name__}: {e})") from None
    log.raw_experiences = []
    return log


def _read_raw(path: Path | str, topics: tuple[str, ...], warn: bool) -> Log:
    p = resolve_log_path(path)
    with open(p, "rb") as f:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise LogError(f"{p}: not an MCAP file (bad magic bytes)")
        f.seek(0, io.SEEK_END)
        size = f.tell()
        complete = False
        if size >= len(MAGIC) * 2:
            f.seek(size - len(MAGIC))
            complete = f.read(len(MAGIC)) == MAGIC
        f.seek(0)
        if complete:
            try:
                return _read_indexed(f, p, topics)
            except (McapError, struct.error, ValueError, KeyError):
                f.seek(0)  # fall back to streaming
    log = _read_streaming(p, topics)
    if warn:
        warnings.warn(f"{p}: log is truncated (killed run?); recovered {len(log.raw_experiences)} "
                      f"experiences up to the last complete chunk", stacklevel=2)
    return log


def _decode(log: Log, topic: str, data: bytes) -> None:
    d = json.loads(data)
    if topic == TOPIC_EXPERIENCE:
        log.raw_experiences.append(d)
    elif topic == TOPIC_TRAJECTORY:
        log.trajectories.append(d)
    elif topic == TOPIC_EPISODE:
        log.episodes.append(d)


def _read_indexed(f: BinaryIO, p: Path, topics: tuple[str, ...]) -> Log:
    reader = make_reader(f)
    log = Log(path=p)
    for m in reader.iter_metadata():
        log.metadata[m.name] = dict(m.metadata)
    _check_metadata(log.metadata, p)
    summary = reader.get_summary()
    if summary is not None:
        for ch in summary.channels.values():
            _check_schema(summary.schemas.get(ch.schema_id), ch, p)
    for schema, channel, message in reader.iter_messages(topics=list(topics), log_time_order=True):
        topic = _check_schema(schema, channel, p)
        if topic:
            _decode(log, topic, message.data)
    return log


def _read_streaming(p: Path, topics: tuple[str, ...]) -> Log:
    """Stream records up to the last complete chunk (everything the killed writer flushed)."""
    log = Log(path=p, truncated=True)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(p, "rb") as f:
        reader = StreamReader(f, skip_magic=False)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                    _check_schema(schemas.get(rec.schema_id), rec, p)
                elif isinstance(rec, Metadata):
                    log.metadata[rec.name] = dict(rec.metadata)
                    _check_metadata(log.metadata, p)
                elif isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is not None and ch.topic in topics:
                        _decode(log, ch.topic, rec.data)
                elif isinstance(rec, Footer):
                    log.truncated = False
        except LogError:
            raise
        except (McapError, struct.error, EOFError, ValueError, Exception):  # noqa: B014
            pass  # the first incomplete record: everything before it has been recovered
    return log


def iter_experiences(path: Path | str) -> Iterator[Experience]:
    yield from read_log(path, topics=(TOPIC_EXPERIENCE,)).experiences
