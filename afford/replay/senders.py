"""Send a :class:`~afford.replay.timeline.Timeline` to a Rerun recording stream.

Each sender writes one part of the timeline, with one ``send_columns`` call per entity and clock
set (rows stamped on the sim clock only and rows stamped on both clocks go separately), so a
10,000-experience replay takes a few calls per entity rather than one ``log`` per row. The
entity paths and the timelines ``experience`` (sequence) and ``sim_time`` (duration, seconds)
are listed in :mod:`afford.replay`. :func:`build_blueprint` lays the views out: the world on the
left (y-up: the ``world`` entity mirrors y, since Rerun's 2D views are y-down), and on the right
the state graph, the time series (tabs) and the text log.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from afford.replay.graph import GraphTimeline
from afford.replay.series import SERIES
from afford.replay.timeline import Poses, ShapesRow, TextLines, Timeline
from afford.worlds.drawing import Color, Extent, Strip

TL_EXP = "experience"
TL_SIM = "sim_time"
LINE_RADIUS = 8.0  # world units, thickness of object outlines
TRAJECTORY_RADIUS = 6.0


def _rgba(c: Color) -> tuple[int, int, int, int]:
    return (c[0], c[1], c[2], c[3] if len(c) > 3 else 255)


def indexes(exp: Sequence[int] | np.ndarray | None, sim: Sequence[float] | np.ndarray
            ) -> list[Any]:
    """Time columns: ``experience`` (if given) and ``sim_time``."""
    idx: list[Any] = [rr.TimeColumn(TL_SIM, duration=np.asarray(sim, dtype=np.float64))]
    if exp is not None:
        idx.insert(0, rr.TimeColumn(TL_EXP, sequence=np.asarray(exp, dtype=np.int64)))
    return idx


def log_strips(rec: rr.RecordingStream, path: str, strips: Sequence[Strip]) -> None:
    """Static line strips (scenery, robot body, sensors)."""
    if strips:
        rec.log(path, rr.LineStrips2D([s.points for s in strips], colors=[s.color for s in strips],
                                      radii=[s.radius for s in strips]), static=True)


def send_shapes(rec: rr.RecordingStream, path: str, rows: Sequence[ShapesRow],
                radius: float = LINE_RADIUS) -> None:
    """Rows of line strips: the sim-clock-only rows first, then the rows on both clocks."""
    for group in ([r for r in rows if r.exp is None], [r for r in rows if r.exp is not None]):
        if not group:
            continue
        strips = [s for r in group for s in r.strips]
        n = len(strips)
        colors = np.asarray([_rgba(c) for r in group for c in r.colors],
                            dtype=np.uint8).reshape(n, 4)
        cols = rr.LineStrips2D.columns(strips=strips, colors=colors,
                                       radii=np.full(n, radius, dtype=np.float32)
                                       ).partition([len(r.strips) for r in group])
        exp = None if group[0].exp is None else [int(r.exp or 0) for r in group]
        rec.send_columns(path, indexes=indexes(exp, [r.sim for r in group]), columns=cols)


def _quat(theta: np.ndarray) -> np.ndarray:
    h = np.asarray(theta, dtype=float) / 2.0
    z = np.zeros_like(h)
    return np.column_stack([z, z, np.sin(h), np.cos(h)]).astype(np.float32)


def send_poses(rec: rr.RecordingStream, path: str, poses: Poses | None) -> None:
    if poses is None or not len(poses.sim):
        return
    xyz = np.column_stack([poses.xy, np.zeros(len(poses.xy))])
    rec.send_columns(path, indexes=indexes(poses.exp, poses.sim),
                     columns=rr.Transform3D.columns(translation=xyz, quaternion=_quat(poses.theta)))


def send_text(rec: rr.RecordingStream, path: str, lines: TextLines) -> None:
    if lines.text:
        rec.send_columns(path, indexes=indexes(lines.exp, lines.sim),
                         columns=rr.TextLog.columns(text=lines.text, level=lines.level))


def send_world(rec: rr.RecordingStream, tl: Timeline) -> None:
    """The world: static scenery, then objects, held object, trajectory and robot poses."""
    if tl.scenery is None:
        return
    rec.log("world", rr.Transform3D(mat3x3=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]), static=True)
    log_strips(rec, "world/arena", tl.scenery.arena)
    log_strips(rec, "world/robot/body", tl.scenery.robot)
    log_strips(rec, "world/robot/camera", tl.scenery.sensors)
    send_shapes(rec, "world/objects", tl.objects)
    send_shapes(rec, "world/robot/held", tl.held)
    send_shapes(rec, "world/trajectory", tl.trajectory, radius=TRAJECTORY_RADIUS)
    send_poses(rec, "world/robot", tl.poses)
    send_poses(rec, "world/robot", tl.pose_ends)


def send_series(rec: rr.RecordingStream, tl: Timeline) -> None:
    """Scalar series: their names and colours (static), then their values."""
    for path in tl.series_paths:
        name, color = SERIES[path]
        rec.log(path, rr.SeriesLines(names=name, colors=[color]), static=True)
    for path, s in tl.series.items():
        rec.send_columns(path, indexes=indexes(s.exp, s.sim),
                         columns=rr.Scalars.columns(scalars=s.values))


def send_log(rec: rr.RecordingStream, tl: Timeline) -> None:
    send_text(rec, "log/experiences", tl.experience_log)
    send_text(rec, "log/episodes", tl.episode_log)


def send_graph(rec: rr.RecordingStream, g: GraphTimeline | None) -> None:
    """The state graph: nodes and edges at every snapshot, then the per-experience highlight."""
    if g is None or not g.snapshots:
        return
    path = "graph/states"
    snaps = g.snapshots
    idx = indexes([s.exp for s in snaps], [s.sim for s in snaps])
    lengths = [len(s.node_ids) for s in snaps]
    cols = rr.GraphNodes.columns(
        node_ids=[x for s in snaps for x in s.node_ids], labels=[x for s in snaps for x in s.labels],
        radii=np.array([x for s in snaps for x in s.radii], dtype=np.float32),
        positions=np.vstack([s.positions for s in snaps]),
        show_labels=[True] * sum(lengths)).partition(lengths)
    rec.send_columns(path, indexes=idx, columns=cols)
    edge_lengths = [len(s.edges) for s in snaps]
    ecols = rr.GraphEdges.columns(edges=[x for s in snaps for x in s.edges] or np.zeros((0, 2), str),
                                  graph_type=["directed"] * sum(edge_lengths)
                                  ).partition(edge_lengths)
    rec.send_columns(path, indexes=idx, columns=ecols)
    rec.send_columns(path, indexes=indexes(g.exp, g.sim),
                     columns=rr.GraphNodes.columns(colors=np.vstack(g.highlight)
                                                   ).partition([len(c) for c in g.highlight]))


#: The senders in the order they run (name shown by the progress bar, function).
SENDERS: tuple[tuple[str, Callable[[rr.RecordingStream, Timeline], None]], ...] = (
    ("world", send_world),
    ("series", send_series),
    ("text log", send_log),
    ("state graph", lambda rec, tl: send_graph(rec, tl.graph)),
)


def send_timeline(rec: rr.RecordingStream, tl: Timeline,
                  progress: Callable[[str], None] | None = None) -> None:
    """Send every part of ``tl``; ``progress(name)`` after each part."""
    for name, send in SENDERS:
        send(rec, tl)
        if progress is not None:
            progress(name)


def build_blueprint(has_graph: bool, has_curve: bool, extent: Extent | None) -> Any:
    """World view (if drawn) | state graph, time series (tabs) and text log."""
    series = [rrb.TimeSeriesView(name="reward / return", origin="/metrics/rewards")]
    if has_curve:
        series.insert(0, rrb.TimeSeriesView(name="evaluation return", origin="/metrics/learning"))
    if has_graph or has_curve:
        series.append(rrb.TimeSeriesView(name="states / splits", origin="/metrics/states"))
    right: list[Any] = []
    shares: list[float] = []
    if has_graph:
        right.append(rrb.GraphView(name="internal states", origin="/graph"))
        shares.append(2.0)
    right.append(rrb.Tabs(*series) if len(series) > 1 else series[0])
    shares.append(1.5)
    log_view = rrb.TextLogView(name="experiences", origin="/log")
    # provenance (afford/replay/provenance.py): the rows of every state and split entity
    right.append(rrb.Tabs(log_view, rrb.TextLogView(name="provenance", origin="/provenance"))
                 if has_graph else log_view)
    shares.append(1.2)
    panel = rrb.Vertical(*right, row_shares=shares)
    if extent is not None:
        x0, y0, x1, y1 = extent
        pad = 0.05 * max(x1 - x0, y1 - y0)
        world_view = rrb.Spatial2DView(
            name="world", origin="/", contents=["+ /world/**"],
            visual_bounds=rrb.VisualBounds2D(x_range=[x0 - pad, x1 + pad],
                                             y_range=[-y1 - pad, -y0 + pad]))
        layout: Any = rrb.Horizontal(world_view, panel, column_shares=[3, 2])
    else:
        layout = panel
    return rrb.Blueprint(
        layout,
        rrb.TimePanel(timeline=TL_EXP),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )
