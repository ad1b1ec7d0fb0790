"""Reading afford logs: one streaming reader that says exactly what it could not read.

:class:`LogReader` streams validated records (experiences decoded with the world's strict
snapshot decoder, trajectories and episode events as checked dicts) in file order, about one
chunk in memory at a time. :func:`read_log` collects them into a :class:`Log`.

Policies (``policy=``):

``strict`` (the default)
    Any loss is a one-line :class:`~afford.errors.LogError` naming the file: a damaged chunk, a
    truncated file, an invalid record, damage outside the chunks.
``salvage``
    Everything intact is read; what was skipped is reported as warnings, one line each, with the
    totals, e.g. ``chunk 3 (experiences 600–799, bytes 51234–63001) damaged: CRC mismatch; 1800
    of 2000 experiences read``.

Either way, a file that is not an afford log (not MCAP, no afford channels, an unknown schema or
schema version, an unknown world kind) is a one-line error, and no byte sequence gives anything
else: every exception inside reading becomes a :class:`LogError`. Experience numbers are
0-based positions among the file's experiences (as on replay's ``experience`` timeline),
counting the ones that could not be read when the message index says how many there were.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from afford.errors import AffordError, LogError
from afford.logs.foxglove import FOXGLOVE_TOPICS
from afford.logs.mcapfile import MAGIC, Damage, McapFile
from afford.logs.records import (
    KNOWN_SCHEMAS,
    NOUNS,
    PLURALS,
    SCHEMA_VERSION,
    SCHEMAS,
    TOPIC_EPISODE,
    TOPIC_EXPERIENCE,
    TOPIC_TRAJECTORY,
    TOPICS,
    RecordError,
    check_episode,
    check_trajectory,
    decode_experience,
    loads,
)
from afford.types import Experience, JSONDict

POLICIES = ("strict", "salvage")
MAX_LISTED = 5  # salvage: problems listed one by one; the rest are counted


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


@dataclass
class Log:
    """Everything read back from one experience log (see :func:`read_log`)."""

    path: Path
    experiences: list[Experience] = field(default_factory=list)
    trajectories: list[JSONDict] = field(default_factory=list)
    episodes: list[JSONDict] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    truncated: bool = False  # the file was not finished (a killed run)
    problems: list[str] = field(default_factory=list)  # what salvage skipped, one line each

    @property
    def world(self) -> str:
        """The world kind that wrote the log (logs from before worlds were named: foraging)."""
        return self.metadata.get("afford", {}).get("world", "foraging")

    @property
    def config(self) -> JSONDict | None:
        return config_of(self.metadata, self.path)


def config_of(metadata: dict[str, dict[str, str]], path: Path) -> JSONDict | None:
    """The resolved config a run logged (metadata ``config``), or None."""
    from afford.config import MAX_BYTES, parse_yaml
    from afford.errors import ConfigError

    text = metadata.get("config", {}).get("yaml")
    if not text:
        return None
    if len(text) > MAX_BYTES:  # a resolved config is a few KiB; parsing 30 MB takes a minute
        raise LogError(f"{path}: metadata 'config' is larger than {MAX_BYTES // (1 << 20)} MiB "
                       f"({len(text)} characters); expected a resolved config of at most "
                       f"{MAX_BYTES} characters")
    try:  # the bounded loader of config files: depth, aliases and duplicate keys limited
        cfg = parse_yaml(text, "metadata 'config'")
    except ConfigError as e:
        raise LogError(f"{path}: {e}") from None
    if cfg is not None and not isinstance(cfg, dict):
        raise LogError(f"{path}: metadata 'config': expected a mapping, got "
                       f"{type(cfg).__name__}")
    return cfg


class LogReader:
    """An open afford log; iterate :meth:`records` or :meth:`experiences` once (see module)."""

    def __init__(self, path: Path | str, policy: str = "strict",
                 topics: tuple[str, ...] = TOPICS) -> None:
        if policy not in POLICIES:
            raise ValueError(f"policy: expected one of {POLICIES}, got {policy!r}")
        self.path = resolve_log_path(path)
        self.policy = policy
        self.topics = tuple(topics)
        self.seen = dict.fromkeys(TOPICS, 0)  # records met per topic (read, invalid or lost)
        self.read = dict.fromkeys(TOPICS, 0)  # records yielded per topic
        self.problems: list[str] = []
        self._decoder: Any = None
        self._checked: set[int] = set()
        self._damage_done = 0
        self._unknown_channel = 0
        try:
            self._f = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        except OSError as e:
            raise LogError(f"{self.path}: cannot open the log ({e.strerror})") from None
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ opening
    def _fail(self, problem: str) -> LogError:
        return LogError(f"{self.path}: {problem}")

    def _open(self) -> None:
        f = self._f
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise self._fail("not an MCAP file (bad magic bytes)")
        size = f.seek(0, 2)
        self.m = McapFile(f, size)
        try:
            self.m.open()
        except Exception as e:  # noqa: BLE001 - any failure here is an unreadable file
            raise self._fail(f"unreadable MCAP file ({type(e).__name__}: {str(e)[:100]})") from None
        self._check_metadata()
        if self.m.indexed:
            self._check_channels()
            if not self._afford_channels():
                raise self._no_afford_channels()

    @property
    def notes(self) -> list[str]:
        """Damage that lost nothing (a damaged summary, ...): warned about in both policies."""
        return self.m.notes

    @property
    def metadata(self) -> dict[str, dict[str, str]]:
        return self.m.metadata

    @property
    def world(self) -> str:
        return self.metadata.get("afford", {}).get("world", "foraging")

    @property
    def config(self) -> JSONDict | None:
        return config_of(self.metadata, self.path)

    @property
    def truncated(self) -> bool:
        return self.m.truncated

    def _check_metadata(self) -> None:
        v = self.metadata.get("afford", {}).get("schema_version")
        if v is not None and v != SCHEMA_VERSION:
            raise self._fail(f"log schema version {v!r} is not supported "
                             f"(expected {SCHEMA_VERSION!r})")

    def _afford_channels(self) -> list[int]:
        return [c.id for c in self.m.channels.values() if c.topic in SCHEMAS]

    def _no_afford_channels(self) -> LogError:
        if self.m.size <= 2 * len(MAGIC) + 9:
            return self._fail("an empty MCAP file (no records): not an afford log")
        topics = sorted({c.topic for c in self.m.channels.values()})
        found = f"channels {', '.join(topics[:5])}" if topics else "no channels"
        return self._fail(f"no afford channels (found {found}; expected "
                          f"{', '.join(SCHEMAS)}): not an afford log")

    def _check_channels(self) -> None:
        for c in self.m.channels.values():
            if c.id in self._checked or c.topic not in SCHEMAS:
                continue
            s = self.m.schemas.get(c.schema_id)
            if s is None or KNOWN_SCHEMAS.get(s.name) != c.topic:
                got = repr(s.name) if s is not None else "no schema"
                raise self._fail(f"channel {c.topic} has unknown schema {got} (expected "
                                 f"{SCHEMAS[c.topic][0]!r}; written by another afford version?)")
            if c.encoding != "json":
                raise self._fail(f"channel {c.topic} has message encoding {c.encoding!r}, "
                                 f"expected 'json'")
            self._checked.add(c.id)

    def _kind(self) -> Any:
        if self._decoder is None:
            from afford.worlds import get_kind

            try:
                self._decoder = get_kind(self.world)
            except AffordError as e:
                raise self._fail(str(e)) from None
        return self._decoder

    # ------------------------------------------------------------------ losses
    def _lose(self, problem: str) -> None:
        if self.policy == "strict":
            total = self._total()
            tail = f" ({total} experiences in the file)" if total is not None else ""
            err = self._fail(problem + tail)
            err.loss = True  # type: ignore[attr-defined]  # salvage would read the rest
            raise err
        self.problems.append(problem)

    @property
    def total(self) -> int | None:
        """Experiences in the file as its index counts them (None: no usable index)."""
        return self._total()

    def _total(self) -> int | None:
        counts = self.m.message_counts
        if counts is None:
            return None
        return sum(counts.get(c.id, 0) for c in self.m.channels.values()
                   if c.topic == TOPIC_EXPERIENCE)

    def _cid_topic(self, cid: int) -> str | None:
        c = self.m.channels.get(cid)
        return c.topic if c is not None else None

    def _take_damage(self) -> None:
        for d in self.m.damage[self._damage_done:]:
            self._damage_done += 1
            self._lose(self._describe(d))

    def _describe(self, d: Damage) -> str:
        where = f" ({d.where})" if d.where else ""
        if d.chunk is None:
            return f"{d.what}{where} damaged: {d.reason}"
        if d.counts is None:
            a = self.seen[TOPIC_EXPERIENCE]
            return (f"{d.what} ({d.where}; how many records it held is unknown: experiences "
                    f"from {a} on are numbered without them) damaged: {d.reason}")
        lost = dict.fromkeys(TOPICS, 0)
        for cid, n in d.counts.items():
            t = self._cid_topic(cid)
            if t in lost:
                lost[t] += n
        a = self.seen[TOPIC_EXPERIENCE]
        n = lost[TOPIC_EXPERIENCE]
        self.seen = {t: self.seen[t] + lost[t] for t in TOPICS}
        parts = [f"experiences {a}–{a + n - 1}" if n > 1 else
                 (f"experience {a}" if n == 1 else "no experiences")]
        parts += [f"{lost[t]} {NOUNS[t] if lost[t] == 1 else PLURALS[t]}"
                  for t in (TOPIC_TRAJECTORY, TOPIC_EPISODE) if t in self.topics and lost[t]]
        fox = sum(n for cid, n in d.counts.items() if self._cid_topic(cid) in FOXGLOVE_TOPICS)
        parts += [f"{fox} Foxglove messages"] if fox else []
        return f"{d.what} ({', '.join(parts)}; {d.where}) damaged: {d.reason}"

    # ------------------------------------------------------------------ records
    def records(self) -> Iterator[tuple[str, Any]]:
        """``(topic, record)`` in file order: :class:`Experience` for experiences, checked
        dicts for trajectories and episode events. Losses per the policy (module docstring)."""
        try:
            yield from self._records()
        except (AffordError, GeneratorExit, KeyboardInterrupt, SystemExit):
            raise
        except Exception as e:  # nothing inside reading may escape as a traceback
            raise self._fail(f"unreadable log ({type(e).__name__}: {str(e)[:100]})") from None

    def experiences(self) -> Iterator[Experience]:
        for _, e in self.records():
            yield e

    def _records(self) -> Iterator[tuple[str, Any]]:
        want = set(self.topics)
        self._take_damage()
        for msgs in self.m.messages():
            self._check_metadata()
            self._take_damage()
            self._check_channels()
            for cid, data in msgs:
                topic = self._cid_topic(cid)
                if topic is None:
                    self._unknown_channel += 1
                    continue
                if topic not in SCHEMAS:
                    continue
                i = self.seen[topic]
                self.seen[topic] = i + 1
                if topic not in want:
                    continue
                try:
                    rec = self._decode(topic, data)
                except RecordError as e:
                    self._lose(f"{NOUNS[topic]} {i}: {e}")
                    continue
                self.read[topic] += 1
                yield topic, rec
        self._check_metadata()
        self._take_damage()
        self._check_channels()
        self._finish()

    def _decode(self, topic: str, data: bytes) -> Any:
        d = loads(data)
        if topic == TOPIC_EXPERIENCE:
            kind = self._kind()
            return decode_experience(d, kind.skills, kind.snapshot_from_dict)
        if topic == TOPIC_TRAJECTORY:
            return check_trajectory(d, self._kind().skills)
        return check_episode(d)

    def _finish(self) -> None:
        m = self.m
        if not self._afford_channels():
            if not (m.truncated and self.profile_is_afford):
                raise self._no_afford_channels()
        if self._unknown_channel:
            self._lose(f"{self._unknown_channel} messages of channels whose definition was "
                       f"lost (a damaged chunk held it)")
        if m.truncated:
            n = self.seen[TOPIC_EXPERIENCE]
            where = f"after experience {n - 1}" if n else "before the first experience"
            self._lose(f"truncated {where} (file not finished)")
        for note in self.m.notes:
            warnings.warn(f"{self.path}: {note}", stacklevel=4)
        if self.problems:
            self._warn()

    @property
    def profile_is_afford(self) -> bool:
        return self.m.profile == "afford"

    def tally(self) -> str:
        """``N of M experiences read`` (``N experiences read`` when M is not known)."""
        n = self.read[TOPIC_EXPERIENCE]
        total = self._total()
        if total is None and self.m.finished:
            total = self.seen[TOPIC_EXPERIENCE]
        return f"{n} of {total} experiences read" if total is not None else \
            f"{n} experiences read"

    def _warn(self) -> None:
        tally = self.tally()
        for p in self.problems[:MAX_LISTED]:
            warnings.warn(f"{self.path}: {p}; {tally}", stacklevel=5)
        if len(self.problems) > MAX_LISTED:
            warnings.warn(f"{self.path}: and {len(self.problems) - MAX_LISTED} more problems "
                          f"(each skipped); {tally}", stacklevel=5)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        f = getattr(self, "_f", None)
        if f is not None:
            f.close()

    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def open_log(path: Path | str, policy: str = "strict",
             topics: tuple[str, ...] = TOPICS) -> LogReader:
    """Open an afford log (or run folder) for streaming; use as a context manager."""
    return LogReader(path, policy, topics)


def read_log(path: Path | str, topics: tuple[str, ...] = TOPICS, warn: bool = True,
             policy: str = "strict") -> Log:
    """Read a whole afford log (or run folder) into memory (policies: module docstring).

    ``warn=False`` keeps salvage quiet; what it skipped is in :attr:`Log.problems` either way.
    """
    with open_log(path, policy, topics) as r:
        log = Log(path=r.path)
        with warnings.catch_warnings():
            if not warn:
                warnings.simplefilter("ignore")
            for topic, rec in r.records():
                if topic == TOPIC_EXPERIENCE:
                    log.experiences.append(rec)
                elif topic == TOPIC_TRAJECTORY:
                    log.trajectories.append(rec)
                else:
                    log.episodes.append(rec)
        log.metadata = r.metadata
        log.truncated = r.truncated
        log.problems = [f"{p}; {r.tally()}" for p in r.problems]
    return log


def iter_experiences(path: Path | str, policy: str = "strict") -> Iterator[Experience]:
    """Stream the experiences of a log (or run folder), one chunk in memory at a time."""
    with open_log(path, policy, (TOPIC_EXPERIENCE,)) as r:
        yield from r.experiences()
