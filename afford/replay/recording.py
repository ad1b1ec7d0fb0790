"""``afford replay`` end to end: stream a run's log into a Rerun recording, episode by episode.

:func:`run_replay` opens the run (:func:`~afford.replay.inputs.open_run`, the log read with the
``salvage`` policy) and streams its records: each episode becomes a small log of its own, whose
pure timeline (:func:`~afford.replay.timeline.build_timeline`) is shifted to the run's clocks
(global experience index, episodes laid end to end on the sim clock) and sent in batches of a
few thousand experiences. So memory does not grow with the log: at most a batch of timeline rows
and one episode's records are held, plus, for a train-policy run (state space, learning curve
or state labels), a few small fields per experience for the series and the state graph, which
need the whole run and are sent at the end. The rows are the ones the whole-log timeline has.

The sinks are a temporary file next to the output (renamed to the output at the end, so a failed
replay never leaves a half-written ``replay.rrd``; written through a pipe, :mod:`.rrdpipe`, so a
full disk is one line naming the output) and, with ``--connect``, a running viewer. A progress
bar (rich, transient; off with ``progress=False``) counts the experiences replayed; the
recording's id and name are :mod:`.ids`'s (one recording per run)."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import Progress

from afford.errors import AffordError, LogError
from afford.logs import TOPIC_EPISODE, TOPIC_EXPERIENCE, Log
from afford.progress import progress_bar
from afford.replay.ids import recording_id, recording_name
from afford.replay.inputs import RunInputs, default_out, open_run, parse_episodes
from afford.replay.provenance import Provenance, send_provenance
from afford.replay.rrdpipe import RrdPipe
from afford.replay.timeline import (
    Poses,
    Scenery,
    ShapesRow,
    TextLines,
    Timeline,
    build_timeline,
    experience_line,
)
from afford.replay.viewer import normalize_url, port_open, spawn_viewer
from afford.types import Experience, JSONDict

BATCH = 2000  # experiences per send
_REWARDS = ("metrics/rewards/reward", "metrics/rewards/episode_return")


@dataclass
class ReplaySummary:
    """What :func:`run_replay` wrote (and how long it took)."""

    path: Path
    experiences: int = 0
    episodes: int = 0
    seconds: float = 0.0
    timeline_seconds: float = 0.0  # of which building the timeline
    size_bytes: int = 0
    graph_states: int = 0
    viewer: str = ""
    truncated: bool = False


class _Lite:
    """The fields of an experience the run-wide series and state graph use."""

    __slots__ = ("episode", "t_end", "reward", "action", "outcome", "src_state", "dest_state")

    def __init__(self, e: Experience) -> None:
        self.episode, self.t_end, self.reward = e.episode, e.t_end, e.reward
        self.action, self.outcome = e.action, e.outcome
        self.src_state, self.dest_state = e.src_state, e.dest_state


@dataclass
class _Episode:
    """The records of one episode, in log order; ``base``: global index of its first experience."""

    index: int
    base: int
    experiences: list[Experience] = field(default_factory=list)
    trajectories: list[JSONDict] = field(default_factory=list)
    events: list[JSONDict] = field(default_factory=list)

    def duration(self) -> float:
        """Its share of the sim clock (as :func:`~afford.replay.timeline.episode_times`)."""
        last = max([0.0, *(e.t_end for e in self.experiences)])
        end = next((ev for ev in reversed(self.events) if ev.get("event") != "start"), None)
        dur = float(end["t"]) if end is not None and "t" in end else last
        return max(dur, last)


def _episodes(inp: RunInputs) -> Iterator[_Episode]:
    assert inp.reader is not None
    cur: _Episode | None = None
    n = 0
    for topic, rec in inp.reader.records():
        k = rec.episode if topic == TOPIC_EXPERIENCE else int(rec["episode"])
        if cur is None or k != cur.index:
            if cur is not None:
                yield cur
            cur = _Episode(k, n)
        if topic == TOPIC_EXPERIENCE:
            cur.experiences.append(rec)
            n += 1
        elif topic == TOPIC_EPISODE:
            cur.events.append(rec)
        else:
            cur.trajectories.append(rec)
    if cur is not None:
        yield cur


@dataclass
class _Batch:
    """Shifted timeline rows of a few episodes, waiting to be sent."""

    objects: list[ShapesRow] = field(default_factory=list)
    held: list[ShapesRow] = field(default_factory=list)
    trajectory: list[ShapesRow] = field(default_factory=list)
    poses: list[Poses] = field(default_factory=list)
    pose_ends: list[Poses] = field(default_factory=list)
    experience_log: TextLines = field(default_factory=TextLines)
    episode_log: TextLines = field(default_factory=TextLines)
    series: dict[str, list[Any]] = field(default_factory=dict)
    experiences: int = 0

    def add(self, tl: Timeline, ep: _Episode, off: float, series: bool) -> None:
        base = ep.base
        for rows, into in ((tl.objects, self.objects), (tl.held, self.held),
                           (tl.trajectory, self.trajectory)):
            for r in rows:
                r.exp = None if r.exp is None else r.exp + base
                r.sim += off
            into.extend(rows)
        for p, into in ((tl.poses, self.poses), (tl.pose_ends, self.pose_ends)):
            if p is not None:
                into.append(Poses(sim=p.sim + off, xy=p.xy, theta=p.theta,
                                  exp=None if p.exp is None else p.exp + base))
        x = tl.experience_log
        for j, (i, sim, level) in enumerate(zip(x.exp, x.sim, x.level, strict=True)):
            self.experience_log.add(i + base, sim + off, experience_line(i + base,
                                                                         ep.experiences[j]), level)
        y = tl.episode_log
        for i, sim, text, level in zip(y.exp, y.sim, y.text, y.level, strict=True):
            self.episode_log.add(i + base, sim + off, text, level)
        if series:
            for path in _REWARDS:
                s = tl.series.get(path)
                if s is not None:
                    self.series.setdefault(path, []).append((s.exp + base, s.sim + off, s.values))
        self.experiences += tl.experiences

    def send(self, rec: Any) -> None:
        import rerun as rr

        from afford.replay import senders as sd

        sd.send_shapes(rec, "world/objects", self.objects)
        sd.send_shapes(rec, "world/robot/held", self.held)
        sd.send_shapes(rec, "world/trajectory", self.trajectory, radius=sd.TRAJECTORY_RADIUS)
        for parts in (self.poses, self.pose_ends):
            if parts:
                sd.send_poses(rec, "world/robot", Poses(
                    sim=np.concatenate([p.sim for p in parts]),
                    xy=np.vstack([p.xy for p in parts]),
                    theta=np.concatenate([p.theta for p in parts]),
                    exp=None if parts[0].exp is None else np.concatenate([p.exp for p in parts])))
        sd.send_text(rec, "log/experiences", self.experience_log)
        sd.send_text(rec, "log/episodes", self.episode_log)
        for path, chunks in self.series.items():
            rec.send_columns(path, indexes=sd.indexes(np.concatenate([c[0] for c in chunks]),
                                                   np.concatenate([c[1] for c in chunks])),
                             columns=rr.Scalars.columns(
                                 scalars=np.concatenate([c[2] for c in chunks])))


def _progress(console: Console, enabled: bool) -> Progress:
    return progress_bar("replay", console, enabled, field="stage", percent=True)


def _sinks(file_sink: Any, url: str | None, host: str | None,
           port: int) -> tuple[list[Any], list[str]]:
    """The file's sink, plus the viewer's when one is listening; and the viewer report."""
    import rerun as rr

    sinks: list[Any] = [file_sink]
    msgs: list[str] = []
    if url is not None and host is not None:
        if port_open(host, port, timeout=1.0):
            sinks.append(rr.GrpcSink(url))
            msgs.append(f"streamed to viewer at {url}")
        else:
            msgs.append(f"no Rerun viewer listening at {url} (start one with `rerun`); "
                        f"wrote the file only")
    return sinks, msgs


class _Replay:
    """One replay in progress: the stream, the clocks and what the run-wide parts need."""

    def __init__(self, inp: RunInputs, rec: Any, keep: set[int] | None, prog: Progress,
                 bar: Any, check: Callable[[], None] = lambda: None) -> None:
        self.inp, self.rec, self.keep, self.prog, self.bar = inp, rec, keep, prog, bar
        self.check = check  # raises when writing the file failed (a full disk)
        self.offsets: dict[int, float] = {}
        self.acc = 0.0
        self.lite: list[_Lite] | None = None
        self.sel: list[int] = []
        self.returns: list[tuple[int, float, float]] = []
        self.scenery: Scenery | None = None
        self.experiences = self.episodes = 0
        self.t_build = 0.0
        self.first = True
        self.static_sent = False
        self.prov = Provenance.for_run(inp.run_dir, inp.state_space)  # docs/explain.md

    def run(self) -> Timeline:
        inp = self.inp
        batch = _Batch()
        for ep in _episodes(inp):
            if self.first and ep.experiences:
                e0 = ep.experiences[0]
                if inp.state_space is not None or inp.curve or e0.src_state is not None:
                    self.lite = []
                self.first = False
            off = self.offsets.setdefault(ep.index, self.acc)
            self.acc += ep.duration()
            if self.lite is not None:
                self.lite.extend(_Lite(e) for e in ep.experiences)
            if self.prov is not None:
                self.prov.add(ep.experiences)
            if not self.static_sent:
                layout = next((ev["layout"] for ev in ep.events
                               if ev.get("event") == "start" and ev.get("layout")), None)
                if layout is not None:
                    self._send_static(layout)
            if self.keep is not None and ep.index not in self.keep:
                continue
            tl = self._timeline(ep)
            batch.add(tl, ep, off, series=self.lite is None)
            if self.lite is not None:
                self.sel.extend(range(ep.base, ep.base + len(ep.experiences)))
                ret = tl.series.get("metrics/rewards/episode_return")
                if ret is not None:
                    self.returns += [(int(i) + ep.base, float(s) + off, float(v))
                                     for i, s, v in zip(ret.exp, ret.sim, ret.values, strict=True)]
            self.experiences += tl.experiences
            self.episodes += tl.episodes
            self.prog.advance(self.bar, tl.experiences)
            if batch.experiences >= BATCH:
                batch.send(self.rec)
                self.check()
                batch = _Batch()
        batch.send(self.rec)
        return self._finish()

    def _timeline(self, ep: _Episode) -> Timeline:
        inp = self.inp
        log = Log(path=inp.log.path, experiences=ep.experiences, trajectories=ep.trajectories,
                  episodes=ep.events, metadata=inp.log.metadata)
        t0 = time.perf_counter()
        try:
            tl = build_timeline(log, inp.world)
        except AffordError:
            raise
        except Exception as e:  # records the reader accepted but the world cannot draw
            raise LogError(f"{inp.log.path}: episode {ep.index}: cannot replay its records "
                           f"({type(e).__name__}: {str(e)[:100]})") from None
        self.t_build += time.perf_counter() - t0
        return tl

    def _send_static(self, layout: JSONDict) -> None:
        """The blueprint and the static scene, from the run's first episode-start layout."""
        import rerun as rr

        from afford.replay.senders import build_blueprint, log_strips

        inp, d = self.inp, self.inp.world.drawing
        if d is not None:
            cfg = inp.world.config
            try:
                self.scenery = Scenery(extent=d.extent(cfg, layout), arena=d.scenery(cfg, layout),
                                       robot=d.robot(cfg), sensors=d.sensors(cfg))
            except Exception as e:  # a layout the reader accepted but the world cannot draw
                raise LogError(f"{inp.log.path}: cannot draw the first episode-start layout "
                               f"({type(e).__name__}: {str(e)[:100]})") from None
        self.static_sent = True
        sc = self.scenery
        self.rec.send_blueprint(build_blueprint(inp.state_space is not None, bool(inp.curve),
                                                sc.extent if sc else None))
        if sc is not None:
            self.rec.log("world", rr.Transform3D(mat3x3=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]),
                         static=True)
            log_strips(self.rec, "world/arena", sc.arena)
            log_strips(self.rec, "world/robot/body", sc.robot)
            log_strips(self.rec, "world/robot/camera", sc.sensors)

    def _finish(self) -> Timeline:
        """The run-wide parts: scenery (if no episode had a layout), series, state graph."""
        import rerun as rr

        from afford.replay.graph import build_graph
        from afford.replay.senders import SERIES, indexes, send_graph
        from afford.replay.series import scalar_series

        inp = self.inp
        if not self.static_sent:
            self._send_static({})
        tl = Timeline(has_curve=bool(inp.curve), experiences=self.experiences,
                      episodes=self.episodes)
        if self.lite is None:
            tl.series_paths = list(_REWARDS)
        else:
            lite = Log(path=inp.log.path, experiences=self.lite)  # type: ignore[arg-type]
            sim_end = np.array([self.offsets.get(self.lite[i].episode, 0.0) + self.lite[i].t_end
                                for i in self.sel], dtype=np.float64)
            tl.series_paths, tl.series = scalar_series(lite, self.sel, sim_end, self.offsets,
                                                       self.returns, inp.state_space, inp.curve)
            for path, s in tl.series.items():
                self.rec.send_columns(path, indexes=indexes(s.exp, s.sim),
                                      columns=rr.Scalars.columns(scalars=s.values))
            if inp.state_space is not None and self.sel:
                lite_exps: Any = self.lite
                tl.graph = build_graph(inp.state_space, lite_exps, self.sel, sim_end,
                                       inp.world.skills)
                send_graph(self.rec, tl.graph)
                send_provenance(self.rec, self.prov, self.sel, sim_end)
        for path in tl.series_paths:
            name, color = SERIES[path]
            self.rec.log(path, rr.SeriesLines(names=name, colors=[color]), static=True)
        return tl


def run_replay(run: Path | str, out: Path | None = None, spawn: bool = False,
               connect: str | None = None, episodes: str | None = None,
               console: Console | None = None, progress: bool = True,
               force: bool = True) -> ReplaySummary:
    """Write a Rerun recording of ``run`` (and stream it to / open it in a viewer on request).

    The ``.rrd`` is written in a temporary folder next to ``out`` and moved in at the end
    (:func:`afford.runs.staged_files`). An existing ``out`` is replaced only with ``force``:
    the default here, since a recording is a view of the run, remade at will (``afford
    replay`` replaces one only with ``--force``)."""
    import rerun as rr

    from afford.runs import check_new_files, staged_files

    console = console or Console()
    t0 = time.perf_counter()
    keep = parse_episodes(episodes)
    url = host = None
    port = 0
    if connect is not None:
        url, host, port = normalize_url(connect)
    out = Path(out) if out is not None else default_out(run)
    if out.suffix != ".rrd":
        raise AffordError(f"--out: expected a .rrd file name, got {out}")
    check_new_files(out, force=force)
    inp = open_run(run)
    assert inp.reader is not None
    try:
        with staged_files(out, force=force) as staging, _progress(console, progress) as prog:
            tmp = staging / out.name
            total = inp.reader.total if keep is None else None
            bar = prog.add_task("replay", total=total, stage="replaying the log")
            pump = RrdPipe(tmp, out)
            sinks, viewer_msgs = _sinks(pump.sink, url, host, port)
            rec = rr.RecordingStream("afford", recording_id=recording_id(inp.log.path))
            try:
                rec.set_sinks(*sinks)
                rec.send_recording_name(recording_name(inp.log.path))
                replay = _Replay(inp, rec, keep, prog, bar, pump.check)
                with warnings.catch_warnings(record=True) as said:  # the reader's, shown below
                    warnings.simplefilter("always")
                    tl = replay.run()
                if keep is not None and tl.experiences == 0:
                    raise AffordError(f"--episodes: no experiences in episodes {episodes!r} of "
                                      f"{inp.log.path}")
                if tl.experiences == 0:  # no recording; what the reader said, in the one line
                    prefix = f"{inp.log.path}: "
                    why = "; ".join(str(w.message).removeprefix(prefix) for w in said)
                    raise LogError(f"{prefix}no readable experiences to replay"
                                   + (f" ({why})" if why else ""))
                for w in said:
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno)
                pump.check()
                rec.flush(timeout_sec=10.0)
                rec.disconnect()
                pump.close()
            except BaseException:
                rec.disconnect()
                del rec
                pump.cleanup()
                tmp.unlink(missing_ok=True)
                raise
            del rec
        truncated = inp.reader.truncated
    finally:
        inp.reader.close()
    summary = ReplaySummary(path=out, experiences=tl.experiences, episodes=tl.episodes,
                            timeline_seconds=replay.t_build, size_bytes=out.stat().st_size,
                            graph_states=tl.graph.states if tl.graph is not None else 0,
                            truncated=truncated)
    if spawn:
        viewer_msgs.append(spawn_viewer(out))
    summary.seconds = time.perf_counter() - t0
    summary.viewer = "; ".join(viewer_msgs)
    graph = f", {summary.graph_states} internal states" if inp.state_space is not None else ""
    console.print(f"replay: {tl.experiences} experiences in {tl.episodes} episodes{graph} -> "
                  f"{out} ({summary.size_bytes / 1024:.0f} KiB, {summary.seconds:.1f} s)",
                  highlight=False, soft_wrap=True)
    for m in viewer_msgs:
        console.print(f"viewer: {m}", highlight=False, soft_wrap=True)
    return summary
