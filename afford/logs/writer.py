"""Writing afford logs: only what a reader accepts, and a clean finish whatever happens.

- Every record passes the reader's checks before it is written (:mod:`afford.logs.records`;
  snapshots are checked for plain, finite JSON), and payloads are strict JSON
  (``allow_nan=False``). A config value of ``.inf`` that ends up in a snapshot is a one-line
  :class:`~afford.errors.LogError` naming the experience and key, not an ``Infinity`` in the file.
- A trajectory is held back until its experience comes, and both are written together, so a
  file never holds a trajectory without its experience. Chunks end only after an experience
  (this writer decides chunk boundaries: every ``flush_every`` experiences or ``chunk_bytes``,
  and, only if asked, every ``flush_seconds`` of wall time), so a killed run loses at most the
  last unflushed chunk and never splits a pair. The default cuts by count and size only, so
  the same seed gives the same file bytes (a wall-clock cut made chunking depend on the
  machine's load).
- SIGINT / SIGTERM only set a flag (no work in signal context, whatever the physics engine is
  doing). The next call of :meth:`~LogWriter.experience`, :meth:`~LogWriter.trajectory` or
  :meth:`~LogWriter.episode` (or :meth:`~LogWriter.check_interrupt`, or ``close``) raises
  ``KeyboardInterrupt`` (SIGINT) or ``SystemExit(128 + signum)`` (SIGTERM) before writing
  anything, and the ``with`` block finishes the file.
- The data section carries its CRC (``DataEnd``), so readers notice damage outside the chunks.
- With ``foxglove`` (:class:`~afford.logs.foxglove.FoxgloveChannels`), the same records also go
  out as Foxglove messages on ``/foxglove/*`` channels (protobuf), each step's in the chunk of
  its experience, so crash recovery covers them as it covers the JSON ones.
- Every message is stamped on the run's simulated clock
  (:class:`~afford.logs.foxglove.RunClock`: episodes continued end to start, nanoseconds).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from itertools import repeat
from pathlib import Path
from types import FrameType
from typing import Any, BinaryIO

from mcap.writer import CompressionType

from afford.errors import LogError
from afford.logs.foxglove import (
    FOXGLOVE_SCHEMAS,
    FoxgloveChannels,
    Message,
    RunClock,
    schema_data,
)
from afford.logs.mcapbatch import BatchWriter
from afford.logs.records import (
    PROFILE,
    TOPIC_EPISODE,
    TOPIC_EXPERIENCE,
    TOPIC_TRAJECTORY,
    RecordError,
    check_episode,
    check_experience,
    check_trajectory,
    dumps,
    dumps_plain,
    schemas_for,
)
from afford.types import Experience, JSONDict


class LogWriter:
    """Append-only, crash-safe MCAP writer of experiences, trajectories and episode events.

    Use as a context manager. Log times are the run's simulated clock (:class:`RunClock`),
    the same for every channel; files from different runs compare byte-for-byte when the
    content (and the chunking) is the same. ``foxglove``: also write the Foxglove channels.
    """

    def __init__(self, path: Path | str, metadata: dict[str, dict[str, str]] | None = None,
                 flush_every: int = 200, flush_seconds: float | None = None,
                 handle_signals: bool = True, snapshot_schema: JSONDict | None = None,
                 skills: tuple[str, ...] | None = None, chunk_bytes: int = 1 << 20,
                 foxglove: FoxgloveChannels | None = None) -> None:
        self.path = Path(path)
        self.skills = tuple(skills) if skills is not None else None
        md = {str(name): {str(k): _text(v) for k, v in data.items()}
              for name, data in (metadata or {}).items()}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f: BinaryIO = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        # chunk_size far above chunk_bytes: chunks end where flush() says, after an experience
        self._w = BatchWriter(self._f, chunk_size=1 << 40, compression=CompressionType.ZSTD,
                              enable_data_crcs=True)
        self._w.start(profile=PROFILE, library="afford")
        self._channels: dict[str, int] = {}
        for topic, (name, schema) in schemas_for(snapshot_schema, skills).items():
            sid = self._w.register_schema(name=name, encoding="jsonschema", data=dumps(schema))
            self._channels[topic] = self._w.register_channel(topic=topic, message_encoding="json",
                                                             schema_id=sid)
        self.foxglove = foxglove
        for topic in foxglove.topics if foxglove is not None else ():
            sid = self._w.register_schema(name=FOXGLOVE_SCHEMAS[topic],
                                          encoding="protobuf", data=schema_data(topic))
            self._channels[topic] = self._w.register_channel(
                topic=topic, message_encoding="protobuf", schema_id=sid)
        for name, data in md.items():
            self._w.add_metadata(name, data)
        self.flush_every = flush_every
        self.flush_seconds = flush_seconds
        self.chunk_bytes = chunk_bytes
        self._pending_bytes = 0
        self._since_flush = 0
        self._last_flush = time.monotonic()
        self._seq = 0
        self._queue: list[tuple[int, int, int, int, bytes]] = []  # messages of one record
        self.clock = RunClock()
        self._trajectory: tuple[int, int, bytes, JSONDict] | None = None
        self._last_snapshot: tuple[Any, bytes] | None = None  # the last one encoded
        self.n_experiences = 0
        self.closed = False
        self._signal = 0
        self._old_handlers: dict[int, Any] = {}
        if handle_signals:
            self._install_signal_handlers()
        self.flush()

    # ------------------------------------------------------------------ signals
    def _install_signal_handlers(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                if signal.getsignal(sig) == signal.SIG_IGN:
                    continue  # ignored by whoever started us (nohup, a background job): keep so
                self._old_handlers[sig] = signal.signal(sig, self._on_signal)
            except (ValueError, OSError):
                pass

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self._signal = signum  # only this: the next safe point raises

    def check_interrupt(self) -> None:
        """Raise the interrupt a signal asked for (a safe point: nothing half-written)."""
        sig, self._signal = self._signal, 0
        if sig == signal.SIGINT:
            raise KeyboardInterrupt
        if sig:
            raise SystemExit(128 + sig)

    def _restore_handlers(self) -> None:
        for sig, h in self._old_handlers.items():
            try:
                signal.signal(sig, h)
            except (ValueError, OSError, TypeError):
                pass
        self._old_handlers = {}

    # ------------------------------------------------------------------ writing
    def _add(self, topic: str, payload: bytes, t: float) -> None:
        """Queue a message (stamped now, on the run clock) for the next :meth:`_write`."""
        ns = self.clock.ns(t)
        self._queue.append((self._channels[topic], ns, ns, self._seq, payload))
        self._seq += 1
        self._pending_bytes += len(payload) + 31

    def _add_all(self, messages: list[Message]) -> None:
        for topic, t, payload in messages:
            self._add(topic, payload, t)

    def _write(self) -> None:
        """Hand the queued messages to the MCAP writer in one call (one record's worth)."""
        self._w.add_messages(self._queue)
        self._queue = []

    def _open_for(self, what: str) -> None:
        if self.closed:
            raise ValueError(f"{self.path}: log is closed ({what} not written)")
        self.check_interrupt()

    def _bad(self, what: str, e: RecordError) -> LogError:
        hint = ""
        if any(t in e.problem for t in ("NaN", "Infinity")):
            hint = " (logs hold finite numbers only: is a config value .inf or .nan?)"
        return LogError(f"{self.path}: {what}: {e}{hint}")

    def _snapshot_json(self, snap: Any, key: str) -> bytes:
        """``snap`` checked (finite numbers in range: :func:`dumps_plain`; its keys and types
        are its type's own ``to_dict``) and encoded; the destination of one experience is the
        source of the next (the engine's episodes), so each snapshot is done once."""
        last = self._last_snapshot
        if last is not None and last[0] is snap:
            return last[1]
        payload = dumps_plain(snap.to_dict(), key)
        self._last_snapshot = (snap, payload)
        return payload

    def _what(self, exp: Experience) -> str:
        return f"experience {self.n_experiences} (episode {exp.episode}, step {exp.step})"

    def experience(self, exp: Experience) -> None:
        """Write ``exp`` (after the trajectory of the same step, if one is waiting)."""
        self._open_for("experience")
        # the experience's own fields; the snapshots are encoded on their own and spliced in
        # where the placeholders are, byte for byte what dumps(exp.to_dict()) writes
        d = exp.to_dict(snapshots=False)
        try:
            check_experience(d, self.skills)
            src = self._snapshot_json(exp.src, "src")
            dest = self._snapshot_json(exp.dest, "dest")
            # strings are escaped in JSON ("\""): the placeholder's text occurs only as itself
            head, tail = dumps(d).split(_PLACEHOLDERS, 1)
            payload = b"".join((head, b'"src":', src, b',"dest":', dest, tail))
        except RecordError as e:
            self._trajectory = None
            raise self._bad(self._what(exp), e) from None
        traj, self._trajectory = self._trajectory, None
        if traj is not None and (traj[0], traj[1]) != (exp.episode, exp.step):
            raise ValueError(f"{self.path}: the trajectory waiting is of episode {traj[0]} "
                             f"step {traj[1]}, not of {self._what(exp)}")
        before: list[Message] = []
        after: list[Message] = []
        if self.foxglove is not None:
            before, after = self.foxglove.step(traj[3] if traj else None, d, self.clock)
        if traj is not None:
            self._add(TOPIC_TRAJECTORY, traj[2], traj[3]["t"][0] if traj[3]["t"] else exp.t_start)
        self._add_all(before)
        self._add(TOPIC_EXPERIENCE, payload, exp.t_end)
        self._add_all(after)
        self._write()
        self.n_experiences += 1
        self._since_flush += 1
        if (self._since_flush >= self.flush_every or self._pending_bytes >= self.chunk_bytes
                or (self.flush_seconds is not None
                    and time.monotonic() - self._last_flush >= self.flush_seconds)):
            self.flush()

    def trajectory(self, episode: int, step: int, action: str,
                   trace: list[tuple[float, float, float, float]],
                   events: list[JSONDict] | None = None) -> None:
        """The pose trace of one step; written with that step's :meth:`experience`."""
        self._open_for("trajectory")
        cols = tuple(zip(*trace, strict=True)) if trace else ((), (), (), ())
        n = len(trace)
        data: JSONDict = {  # the samples rounded to what the log keeps (map: no Python loop)
            "episode": episode, "step": step, "action": action,
            "t": list(map(round, cols[0], repeat(6, n))), "x": list(map(round, cols[1], repeat(2, n))),
            "y": list(map(round, cols[2], repeat(2, n))),
            "theta": list(map(round, cols[3], repeat(5, n)))}
        if events is not None:
            data["events"] = events
        try:
            check_trajectory(data, self.skills)
            payload = dumps(data)
        except RecordError as e:
            raise self._bad(f"trajectory (episode {episode}, step {step})", e) from None
        self._trajectory = (episode, step, payload, data)

    def episode(self, data: JSONDict) -> None:
        """An episode event (start with its layout, or end)."""
        self._open_for("episode event")
        try:
            check_episode(data)
            payload = dumps(data)
        except RecordError as e:
            raise self._bad(f"episode event (episode {data.get('episode')!r})", e) from None
        t = data["t"]
        if data["event"] == "start":
            self.clock.start_episode(t)
        self._add(TOPIC_EPISODE, payload, t)
        self._write()
        fox = self.foxglove
        if fox is not None:
            if data["event"] == "start":
                self._add_all(fox.episode_start(data.get("layout") or {}, t, self.clock.ns(t)))
            else:
                self._add_all(fox.episode_end(data, self.clock.ns(t)))
        self._write()

    def flush(self) -> None:
        """Finish the current chunk and push it to the OS (survives kill -9 of this process)."""
        if self.closed:
            return
        self._w.flush()
        self._since_flush = 0
        self._pending_bytes = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finish the file (index, summary, CRCs); a waiting trajectory without its experience
        is dropped. Raises a signal's interrupt that came after the last write."""
        if self.closed:
            return
        self.closed = True
        self._trajectory = None
        try:
            self._w.finish()
            self._f.flush()
            os.fsync(self._f.fileno())
        finally:
            self._f.close()
            self._restore_handlers()
        self.check_interrupt()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_PLACEHOLDERS = b'"src":{},"dest":{}'


def _text(v: object) -> str:
    """A metadata value as text (numbers as JSON would spell them; inf/nan as 'inf'/'nan')."""
    return v if isinstance(v, str) else str(v)
