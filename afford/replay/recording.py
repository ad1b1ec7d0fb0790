"""``afford replay`` end to end: read a run, build its timeline, send it, write the ``.rrd``.

:func:`run_replay` reads the run (:func:`~afford.replay.inputs.load_run`), builds the pure
timeline (:func:`~afford.replay.timeline.build_timeline`), and sends it with the blueprint to a
:class:`rerun.RecordingStream` whose sinks are a temporary file next to the output (renamed to
the output at the end, so a failed replay never leaves a half-written ``replay.rrd``) and, with
``--connect``, a running viewer. A progress bar (rich, transient; off with ``progress=False``)
shows the log being read, the timeline being built episode by episode (first half of the bar),
then the parts being sent (second half).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

from afford.errors import AffordError
from afford.replay.inputs import RunInputs, default_out, load_run, parse_episodes
from afford.replay.timeline import Timeline, build_timeline
from afford.replay.viewer import normalize_url, port_open, spawn_viewer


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


def _progress(console: Console, enabled: bool) -> Progress:
    return Progress(TextColumn("replay"), BarColumn(), TaskProgressColumn(),
                    TextColumn("{task.fields[stage]}"), TimeElapsedColumn(), console=console,
                    disable=not enabled, transient=True)


def _sinks(tmp: Path, url: str | None, host: str | None, port: int) -> tuple[list[Any], list[str]]:
    """The file sink, plus the viewer's when one is listening; and the viewer report."""
    import rerun as rr

    sinks: list[Any] = [rr.FileSink(str(tmp))]
    msgs: list[str] = []
    if url is not None and host is not None:
        if port_open(host, port, timeout=1.0):
            sinks.append(rr.GrpcSink(url))
            msgs.append(f"streamed to viewer at {url}")
        else:
            msgs.append(f"no Rerun viewer listening at {url} (start one with `rerun`); "
                        f"wrote the file only")
    return sinks, msgs


def _send(tl: Timeline, inp: RunInputs, sinks: list[Any], tmp: Path,
          advance: Callable[[str], None]) -> None:
    """Send the blueprint and ``tl`` to the sinks; the temporary file is gone on failure."""
    import rerun as rr

    from afford.replay.senders import build_blueprint, send_timeline

    rec = rr.RecordingStream("afford", recording_id=f"afford-replay-{inp.run_dir.name}")
    try:
        rec.set_sinks(*sinks)
        rec.send_recording_name(inp.run_dir.name)
        rec.send_blueprint(build_blueprint(inp.state_space is not None, tl.has_curve,
                                           tl.scenery.extent if tl.scenery else None))
        send_timeline(rec, tl, progress=advance)
        rec.flush(timeout_sec=10.0)
        rec.disconnect()
    except BaseException:
        del rec
        tmp.unlink(missing_ok=True)
        raise
    del rec


def run_replay(run: Path | str, out: Path | None = None, spawn: bool = False,
               connect: str | None = None, episodes: str | None = None,
               console: Console | None = None, progress: bool = True) -> ReplaySummary:
    """Write a Rerun recording of ``run`` (and stream it to / open it in a viewer on request)."""
    from afford.replay.senders import SENDERS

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
    with _progress(console, progress) as prog:
        bar = prog.add_task("replay", total=None, stage="reading the log")
        inp = load_run(run)
        n = max(1, sum(1 for e in inp.log.experiences if keep is None or e.episode in keep))
        prog.update(bar, total=2 * n, completed=0, stage="building the timeline")
        t_build = time.perf_counter()
        tl = build_timeline(inp.log, inp.world, inp.state_space, inp.curve, keep,
                            progress=lambda k: prog.advance(bar, k))
        t_build = time.perf_counter() - t_build
        if keep is not None and tl.experiences == 0:
            raise AffordError(f"--episodes: no experiences in episodes {episodes!r} of "
                              f"{inp.log.path}")
        prog.update(bar, completed=n, stage="sending")
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
        sinks, viewer_msgs = _sinks(tmp, url, host, port)
        _send(tl, inp, sinks, tmp, lambda name: prog.update(bar, advance=n / len(SENDERS),
                                                             stage=f"sent the {name}"))
    os.replace(tmp, out)
    summary = ReplaySummary(path=out, experiences=tl.experiences, episodes=tl.episodes,
                            timeline_seconds=t_build, size_bytes=out.stat().st_size,
                            graph_states=tl.graph.states if tl.graph is not None else 0,
                            truncated=inp.log.truncated)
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
