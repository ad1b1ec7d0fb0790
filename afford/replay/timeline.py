"""The replay timeline: everything a recording shows, as plain data (pure: no rerun).

:func:`build_timeline` turns a :class:`~afford.logs.Log` (plus, for a train-policy run, its
``state_space.json`` and ``learning_curve.csv`` rows) and the run's world
(:class:`~afford.replay.inputs.ReplayWorld`: validated config, :class:`Drawing`, skill order)
into a :class:`Timeline`. :mod:`afford.replay.senders` then sends it to Rerun unchanged.

Two clocks stamp every row:

- ``exp``: the global index of the experience in the log. At index ``i`` the world shows the
  situation *after* experience ``i`` (end pose, objects, held object).
- ``sim``: simulated seconds with episodes laid end to end (each episode's clock starts at 0 in
  the log; here episode k starts where episode k-1 ended), so scrubbing shows the robot moving
  at the control rate. Rows with ``exp=None`` (episode starts, the control-rate poses) exist on
  this clock only.

What the timeline holds, per replayed episode and experience:

- the static scene (:class:`Scenery`: extent, arena, robot body and sensors) from the first
  episode-start layout;
- the objects lying in the arena (:class:`ShapesRow`: their layout records and outlines in their
  colour) at every episode start and after every experience that changed them (see
  :mod:`afford.replay.scene` for how picks and drops are read from the log);
- the held object, drawn in the robot frame just in front of the robot, whenever it changes;
- the robot's path during each skill, coloured by skill, and its pose at the control rate
  (from the logged trajectory) and at the end of every experience;
- scalar series (reward, episode return, evaluation return and its CI from the learning curve,
  distinct states visited, number of splits), each with a display name and colour;
- text lines: one per experience, one per episode start and end;
- the internal-state graph over time (:mod:`afford.replay.graph`), for train-policy runs.

A world without a drawing (``drawing=None``) gets no scenery and no world rows; the series,
text and graph are world-generic.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.logs import Log
from afford.replay.graph import GraphTimeline, build_graph
from afford.replay.inputs import ReplayWorld
from afford.replay.scene import Scene
from afford.replay.series import Series, scalar_series
from afford.types import Experience, JSONDict
from afford.worlds.drawing import Color, Drawing, Extent, Strip

POSE_KEYS = ("x", "y", "theta")


@dataclass(frozen=True)
class Scenery:
    """The static scene: what the world view shows, and the parts drawn once."""

    extent: Extent
    arena: list[Strip]  # world frame
    robot: list[Strip]  # robot frame
    sensors: list[Strip]  # robot frame


@dataclass
class ShapesRow:
    """One row of a line-strip entity: ``strips`` (each (k, 2)) with one colour each.

    ``items`` are the object records drawn (world frame; empty for trajectory rows)."""

    exp: int | None  # None: on the sim clock only (an episode start)
    sim: float
    strips: list[np.ndarray] = field(default_factory=list)
    colors: list[Color] = field(default_factory=list)
    items: list[JSONDict] = field(default_factory=list)


@dataclass
class Poses:
    """Robot poses (world frame) at times ``sim`` (and experiences ``exp``, if stamped)."""

    sim: np.ndarray
    xy: np.ndarray  # (n, 2)
    theta: np.ndarray
    exp: np.ndarray | None = None


@dataclass
class TextLines:
    """Text log rows at experiences ``exp`` and sim times ``sim``, with a level each."""

    exp: list[int] = field(default_factory=list)
    sim: list[float] = field(default_factory=list)
    text: list[str] = field(default_factory=list)
    level: list[str] = field(default_factory=list)

    def add(self, exp: int, sim: float, text: str, level: str) -> None:
        self.exp.append(exp)
        self.sim.append(sim)
        self.text.append(text)
        self.level.append(level)


@dataclass
class Timeline:
    """Everything a recording shows (see the module docstring)."""

    scenery: Scenery | None = None
    objects: list[ShapesRow] = field(default_factory=list)
    held: list[ShapesRow] = field(default_factory=list)
    trajectory: list[ShapesRow] = field(default_factory=list)
    poses: Poses | None = None  # control rate, sim clock only
    pose_ends: Poses | None = None  # end of every experience, both clocks
    series_paths: list[str] = field(default_factory=list)  # declared, in SERIES order
    series: dict[str, Series] = field(default_factory=dict)  # path -> series with data
    experience_log: TextLines = field(default_factory=TextLines)
    episode_log: TextLines = field(default_factory=TextLines)
    graph: GraphTimeline | None = None
    experiences: int = 0
    episodes: int = 0
    has_curve: bool = False


def episode_times(log: Log) -> tuple[dict[int, float], dict[int, JSONDict], dict[int, JSONDict]]:
    """Sim-time offset of every episode (episodes end to end), and their start / end events."""
    starts: dict[int, JSONDict] = {}
    ends: dict[int, JSONDict] = {}
    for ev in log.episodes:
        (starts if ev.get("event") == "start" else ends)[int(ev["episode"])] = ev
    last_t: dict[int, float] = defaultdict(float)
    for e in log.experiences:
        last_t[e.episode] = max(last_t[e.episode], e.t_end)
    offsets: dict[int, float] = {}
    acc = 0.0
    for k in sorted(set(starts) | set(ends) | set(last_t)):
        offsets[k] = acc
        dur = float(ends[k]["t"]) if k in ends and "t" in ends[k] else last_t.get(k, 0.0)
        acc += max(dur, last_t.get(k, 0.0))
    return offsets, starts, ends


def experience_line(i: int, e: Experience) -> str:
    """``#i ep k step s: action outcome r=...  src -> dest [terminated]``."""
    states = ""
    if e.src_state is not None or e.dest_state is not None:
        states = f"  {e.src_state} -> {e.dest_state}"
    end = " [terminated]" if e.terminated else (" [truncated]" if e.truncated else "")
    return (f"#{i} ep {e.episode} step {e.step}: {e.action} {e.outcome} "
            f"r={e.reward:g}{states}{end}")


def describe(obj: Mapping[str, Any]) -> str:
    """An object's text-valued properties, e.g. ``red circle``."""
    return " ".join(str(v) for k, v in obj.items() if k != "id" and isinstance(v, str))


def first_layout(starts: Mapping[int, JSONDict]) -> JSONDict:
    return next((starts[k]["layout"] for k in sorted(starts) if starts[k].get("layout")), {})


class _WorldRows:
    """Accumulates the world rows of a timeline (objects, held, trajectory, poses)."""

    def __init__(self, drawing: Drawing, config: Any) -> None:
        self.d, self.cfg = drawing, config
        self.robot_r = drawing.robot_radius(config)
        self.cache: dict[Any, tuple[np.ndarray, Color]] = {}
        self.scene = Scene({}, drawing, config)
        self.prev_held: Any = "unset"
        self.objects: list[ShapesRow] = []
        self.held: list[ShapesRow] = []
        self.trajectory: list[ShapesRow] = []
        self.pose_t: list[np.ndarray] = []
        self.pose_xy: list[np.ndarray] = []
        self.pose_th: list[np.ndarray] = []
        self.end_exp: list[int] = []
        self.end_sim: list[float] = []
        self.end_pose: list[tuple[float, float, float]] = []

    def drawn(self, obj: JSONDict) -> tuple[np.ndarray, Color]:
        """Outline and colour of an object (cached within an episode: objects rarely move)."""
        try:
            key: Any = tuple(obj.items())
            hit = self.cache.get(key)
        except TypeError:  # unhashable property values
            key, hit = None, None
        if hit is None:
            hit = (self.d.outline(obj), self.d.color(obj))
            if key is not None:
                self.cache[key] = hit
        return hit

    def add_objects(self, exp: int | None, sim: float, objs: list[JSONDict]) -> None:
        drawn = [self.drawn(o) for o in objs]
        self.objects.append(ShapesRow(exp, sim, [d[0] for d in drawn], [d[1] for d in drawn],
                                      objs))

    def add_held(self, exp: int | None, sim: float, held: JSONDict | None) -> None:
        if not held:
            self.held.append(ShapesRow(exp, sim))
            return
        here = {**held, "x": self.robot_r + self.d.radius(held), "y": 0.0, "angle": 0.0}
        self.held.append(ShapesRow(exp, sim, [self.d.outline(here)], [self.d.color(held)],
                                   [dict(held)]))

    def add_poses(self, t: np.ndarray, xy: np.ndarray, theta: np.ndarray) -> None:
        self.pose_t.append(np.asarray(t, dtype=float))
        self.pose_xy.append(np.asarray(xy, dtype=float).reshape(-1, 2))
        self.pose_th.append(np.asarray(theta, dtype=float))

    def episode_start(self, sim: float, layout: JSONDict) -> None:
        """A new episode from its start ``layout`` (at sim time ``sim``; may be empty)."""
        self.cache.clear()
        self.scene = Scene(layout, self.d, self.cfg)
        self.prev_held = "unset"
        if not layout:
            return
        self.add_objects(None, sim, self.scene.records())
        self.add_held(None, sim, layout.get("held"))
        self.trajectory.append(ShapesRow(None, sim))
        rob = layout.get("robot") or {}
        if all(k in rob for k in POSE_KEYS):
            self.add_poses(np.array([sim]), np.array([[rob["x"], rob["y"]]]),
                           np.array([rob["theta"]]))

    def step(self, i: int, off: float, e: Experience, tr: JSONDict | None, first: bool) -> None:
        """Experience ``i`` of the episode: objects and held object (when changed, and at the
        ``first`` experience), the robot's path and poses."""
        if self.scene.step(e, tr) or first:
            self.add_objects(i, off + e.t_end, self.scene.records())
        held = self.d.held(e.dest)
        if first or held != self.prev_held:
            self.add_held(i, off + e.t_end, held)
        self.prev_held = held
        self.experience(i, off, e, tr)

    def experience(self, i: int, off: float, e: Experience, tr: JSONDict | None) -> None:
        """The robot's path and poses during experience ``i`` (episode offset ``off``)."""
        src, dest = self.d.pose(e.src), self.d.pose(e.dest)
        if tr is not None and len(tr.get("t", ())) > 0:
            tt = np.asarray(tr["t"], dtype=float)
            xy = np.stack([np.asarray(tr["x"], float), np.asarray(tr["y"], float)], axis=1)
            th = np.asarray(tr["theta"], dtype=float)
        elif src is not None and dest is not None:
            tt = np.array([e.t_start, e.t_end])
            xy = np.array([src[:2], dest[:2]], dtype=float)
            th = np.array([src[2], dest[2]])
        else:
            return
        strip = xy if len(xy) > 1 else np.vstack([xy, xy])
        self.trajectory.append(ShapesRow(i, off + e.t_start, [strip],
                                         [self.d.action_color(e.action)]))
        self.add_poses(off + tt, xy, th)
        end = dest if dest is not None else (float(xy[-1, 0]), float(xy[-1, 1]), float(th[-1]))
        self.end_exp.append(i)
        self.end_sim.append(off + e.t_end)
        self.end_pose.append(end)

    def finish(self, tl: Timeline) -> None:
        tl.objects, tl.held, tl.trajectory = self.objects, self.held, self.trajectory
        if self.pose_t:
            tl.poses = Poses(sim=np.concatenate(self.pose_t), xy=np.vstack(self.pose_xy),
                             theta=np.concatenate(self.pose_th))
        if self.end_pose:
            pe = np.asarray(self.end_pose, dtype=float)
            tl.pose_ends = Poses(sim=np.asarray(self.end_sim), xy=pe[:, :2], theta=pe[:, 2],
                                 exp=np.asarray(self.end_exp, dtype=np.int64))


def build_timeline(log: Log, world: ReplayWorld, state_space: JSONDict | None = None,
                   curve: Sequence[Mapping[str, float]] = (), keep: set[int] | None = None,
                   progress: Callable[[int], None] | None = None) -> Timeline:
    """The timeline of ``log`` (only episodes in ``keep``, if given; see the module docstring).

    ``progress`` is called after each episode with its number of replayed experiences."""
    offsets, starts, ends = episode_times(log)
    exps = log.experiences
    sel = [i for i, e in enumerate(exps) if keep is None or e.episode in keep]
    episodes = sorted({exps[i].episode for i in sel}
                      | {k for k in starts if keep is None or k in keep})
    by_episode: dict[int, list[int]] = defaultdict(list)
    for i in sel:
        by_episode[exps[i].episode].append(i)
    tl = Timeline(has_curve=bool(curve))
    d = world.drawing
    rows = _WorldRows(d, world.config) if d is not None else None
    if d is not None:
        layout0 = first_layout(starts)
        tl.scenery = Scenery(extent=d.extent(world.config, layout0),
                             arena=d.scenery(world.config, layout0), robot=d.robot(world.config),
                             sensors=d.sensors(world.config))
    traj = {(int(t["episode"]), int(t["step"])): t for t in log.trajectories}
    returns: list[tuple[int, float, float]] = []  # (exp index, sim time, return)

    for k in episodes:
        off = offsets.get(k, 0.0)
        start = starts.get(k, {})
        layout = start.get("layout") or {}
        t0 = off + float(start.get("t", 0.0))
        if rows is not None:
            rows.episode_start(t0, layout)
        idxs = by_episode.get(k, [])
        if idxs:
            held0 = layout.get("held")
            held_desc = f", holding {describe(held0)}" if held0 else ""
            tl.episode_log.add(idxs[0], t0, f"episode {k} starts: "
                               f"{len(layout.get('objects') or [])} objects{held_desc}", "DEBUG")
        ret = 0.0
        for j, i in enumerate(idxs):
            e = exps[i]
            ret += e.reward
            if rows is not None:
                rows.step(i, off, e, traj.get((e.episode, e.step)), first=j == 0)
        if idxs:
            last = exps[idxs[-1]]
            end = ends.get(k)
            r = float(end["return"]) if end is not None and "return" in end else ret
            returns.append((idxs[-1], off + last.t_end, r))
            if end is not None:
                tl.episode_log.add(idxs[-1], off + last.t_end, f"episode {k} ends: return {r:g}, "
                                   f"{end.get('length', len(idxs))} actions", "DEBUG")
        if progress is not None:
            progress(len(idxs))
    if rows is not None:
        rows.finish(tl)

    sim_end = np.array([offsets.get(exps[i].episode, 0.0) + exps[i].t_end for i in sel],
                       dtype=np.float64)
    for i in sel:
        e = exps[i]
        tl.experience_log.add(i, float(offsets.get(e.episode, 0.0) + e.t_end),
                              experience_line(i, e), "INFO" if e.outcome == "success" else "WARN")
    tl.series_paths, tl.series = scalar_series(log, sel, sim_end, offsets, returns,
                                               state_space, curve)
    if state_space is not None and sel:
        tl.graph = build_graph(state_space, exps, sel, sim_end, world.skills)
    tl.experiences = len(sel)
    tl.episodes = len([k for k in episodes if by_episode.get(k)])
    return tl
