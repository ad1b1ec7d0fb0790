"""``afford replay``: turn a run folder (or a bare experience log) into a Rerun recording.

The recording is written to ``RUN/replay.rrd`` by default (atomically: a temporary name, then a
rename), so it works on a headless machine; ``--connect URL`` also streams it to a running viewer
and ``--spawn`` opens the written file in a new native viewer. Unreachable viewers are reported
in one line and never block the file.

Entity layout (every path is listed in :data:`ENTITY_PATHS`)::

    world                      y-up mirror transform (Rerun's 2D views are y-down)
    world/arena                arena walls (static)
    world/objects              outlines of the objects lying in the arena, in their colour
    world/trajectory           robot path of the current action, coloured by action
    world/robot                robot pose (translation + rotation about z) at the control rate
    world/robot/body           robot circle and heading line (static, robot frame)
    world/robot/camera         camera view cone, fov and range from the run's config (static)
    world/robot/held           the held object, drawn in front of the robot
    graph/states               internal-state graph (train-policy runs): state nodes, small
                               transition nodes labelled ``action p=...``, directed edges
    metrics/rewards/{reward,episode_return}
    metrics/learning/{eval_return,eval_ci_low,eval_ci_high}     (learning_curve.csv)
    metrics/states/{states_visited,splits}
    log/experiences            one text line per experience
    log/episodes               one text line per episode start / end

Timelines
    ``experience``  global index of the experience in the log; at index ``i`` the world shows
                    the situation *after* experience ``i`` (end pose, objects, held object).
    ``sim_time``    simulated seconds, episodes laid end to end (each episode's clock starts at
                    0 in the log; here episode k starts where episode k-1 ended), so scrubbing
                    shows the robot moving at the control rate.

Objects are tracked from the episode-start layout and the experiences: a successful ``pick``
from an empty gripper removes ``dest.held.id``; a ``drop`` from a holding gripper puts
``src.held`` back into the arena. The log does not store where a dropped object lands, so the
position is re-derived with the world's own placement rule (``World.release``): the first free
spot at distance robot radius + object bounding radius + 30 mm from the robot's end pose, at
heading offsets 0, +-0.5, +-1.0, +-1.6, +-2.3, pi rad, inside the arena and clear of the other
objects; the object's angle becomes the robot heading. With the same inputs this reproduces the
simulator exactly.

The state graph over time: the graph is re-logged at experience 0, at every split (the
``experience`` of a ``state_space.json`` split) and at about 20 regular checkpoints. At a time
``i`` states created by later splits are folded back into their parent, and states already split
are gone (experiences logged with their label before the split are stale and no longer counted);
transition probabilities are the count ratios of ``(src_state, action, dest_state)`` over the
experiences up to ``i``. At the last experience of the run (and whenever the log carries no
labels) the ``state_space.json`` transitions are used instead, folded the same way. Node
labels show the state, its greedy action and value (final values from ``state_space.json``; a
folded parent shows the visit-weighted mean of its children, marked ``~``). The source state,
the transition taken and the destination state of the current experience are highlighted. Nodes
have fixed positions (states on a circle, transition nodes beside their edge, shifted by action)
so the layout stays put while scrubbing.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import numpy as np
from rich.console import Console

from afford.errors import AffordError
from afford.logs import Log, read_log, resolve_log_path
from afford.types import ACTIONS, Experience, JSONDict
from afford.world.objects import triangle_vertices

ENTITY_PATHS: tuple[str, ...] = (
    "world", "world/arena", "world/objects", "world/trajectory", "world/robot", "world/robot/body",
    "world/robot/camera", "world/robot/held", "metrics/rewards/reward",
    "metrics/rewards/episode_return", "log/experiences", "log/episodes",
)
GRAPH_PATHS: tuple[str, ...] = ("graph/states",)
TL_EXP = "experience"
TL_SIM = "sim_time"

COLORS: dict[str, tuple[int, int, int]] = {
    "red": (220, 50, 47), "green": (60, 170, 60), "blue": (38, 110, 220),
    "yellow": (230, 200, 20), "purple": (150, 80, 200), "orange": (240, 140, 20),
}
ACTION_COLORS: dict[str, tuple[int, int, int]] = {
    "find": (90, 160, 255), "goto": (80, 200, 120), "pick": (255, 150, 40),
    "drop": (200, 110, 230),
}
DEFAULT_OBJECT_COLOR = (160, 160, 160)
NODE_COLOR = (110, 130, 160)
EDGE_NODE_COLOR = (150, 150, 150)
SRC_COLOR = (255, 170, 0)
DEST_COLOR = (230, 40, 40)
TAKEN_COLOR = (230, 40, 40)
GRAPH_CHECKPOINTS = 20
ACTION_ORDER = {a: j for j, a in enumerate(ACTIONS)}
DROP_OFFSETS = (0.0, 0.5, -0.5, 1.0, -1.0, 1.6, -1.6, 2.3, -2.3, math.pi)
LINE_RADIUS = 8.0  # mm, thickness of outlines in the world view


# ---------------------------------------------------------------------------- options
def parse_episodes(spec: str | None) -> set[int] | None:
    """``'0-4,7'`` -> {0, 1, 2, 3, 4, 7}; None/empty -> None (all episodes)."""
    if spec is None or not spec.strip():
        return None
    out: set[int] = set()
    for part in spec.split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if lo < 0 or hi < lo:
                    raise ValueError
                out.update(range(lo, hi + 1))
            else:
                k = int(part)
                if k < 0:
                    raise ValueError
                out.add(k)
        except ValueError:
            raise AffordError(f"--episodes: expected a list of episode numbers and ranges like "
                              f"'0-4,7', got {spec!r}") from None
    return out


def normalize_url(url: str) -> tuple[str, str, int]:
    """A viewer URL (``rerun+http://host:port/proxy``, ``host:port`` or a port).

    Returns (normalised url, host, port)."""
    u = url.strip()
    if u.isdigit():
        u = f"127.0.0.1:{u}"
    if "://" not in u:
        u = f"rerun+http://{u}"
    p = urlparse(u)
    if p.scheme not in ("rerun", "rerun+http", "rerun+https", "http", "https"):
        raise AffordError(f"--connect: expected a URL like rerun+http://127.0.0.1:9876/proxy, "
                          f"got {url!r}")
    if p.scheme in ("http", "https"):
        p = p._replace(scheme=f"rerun+{p.scheme}")
    host = p.hostname or "127.0.0.1"
    try:
        port = p.port or (443 if p.scheme.endswith("https") else 9876)
    except ValueError:
        raise AffordError(f"--connect: bad port in {url!r}") from None
    path = p.path if p.path not in ("", "/") else "/proxy"
    netloc = f"{host}:{port}" if ":" not in host else f"[{host}]:{port}"
    return f"{p.scheme}://{netloc}{path}", host, port


def port_open(host: str, port: int, timeout: float = 1.0) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def rerun_executable() -> str | None:
    cand = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if cand.exists():
        return str(cand)
    return shutil.which("rerun")


# ---------------------------------------------------------------------------- run inputs
@dataclass
class RunInputs:
    """Everything replay reads from a run folder."""

    log: Log
    run_dir: Path
    config: JSONDict
    state_space: JSONDict | None = None
    curve: list[dict[str, float]] = field(default_factory=list)


def load_run(run: Path | str) -> RunInputs:
    log_path = resolve_log_path(run)
    log = read_log(log_path)
    run_dir = log_path.parent
    cfg = log.config or {}
    ss: JSONDict | None = None
    ss_path = run_dir / "state_space.json"
    if ss_path.exists():
        try:
            ss = json.loads(ss_path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise AffordError(f"{ss_path}: not valid JSON ({e})") from None
        if not isinstance(ss, dict):
            raise AffordError(f"{ss_path}: expected a JSON object")
    curve: list[dict[str, float]] = []
    lc_path = run_dir / "learning_curve.csv"
    if lc_path.exists():
        with open(lc_path, newline="") as f:
            for row in csv.DictReader(f):
                try:
                    curve.append({k: float(v) for k, v in row.items() if v not in (None, "")})
                except ValueError:
                    raise AffordError(f"{lc_path}: non-numeric value in row {row}") from None
    return RunInputs(log=log, run_dir=run_dir, config=cfg, state_space=ss, curve=curve)


def default_out(run: Path | str) -> Path:
    p = Path(run)
    if p.is_dir():
        return p / "replay.rrd"
    return p.with_name("replay.rrd") if p.name == "experiences.mcap" else p.with_suffix(".rrd")


# ---------------------------------------------------------------------------- geometry
def bounding_radius(shape: str, size: float) -> float:
    if shape == "circle":
        return size / 2.0
    if shape == "square":
        return size / math.sqrt(2.0)
    return size / math.sqrt(3.0)


def outline(shape: str, size: float, x: float, y: float, angle: float) -> np.ndarray:
    """Closed outline polygon (k+1, 2) of an object in the world frame."""
    if shape == "circle":
        a = np.linspace(0.0, 2.0 * math.pi, 25)
        return np.stack([x + size / 2.0 * np.cos(a), y + size / 2.0 * np.sin(a)], axis=1)
    if shape == "square":
        h = size / 2.0
        local = np.array([(-h, -h), (h, -h), (h, h), (-h, h)])
    else:
        local = np.array(triangle_vertices(size))
    c, s = math.cos(angle), math.sin(angle)
    pts = np.stack([x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]],
                   axis=1)
    return np.vstack([pts, pts[:1]])


def drop_position(obj: JSONDict, x: float, y: float, theta: float, robot_radius: float,
                  width: float, height: float, others: Iterable[JSONDict]) -> tuple[float, float]:
    """Where ``World.release`` puts ``obj`` down (same rule, see the module docstring)."""
    r_o = bounding_radius(obj["shape"], obj["size"])
    others = list(others)
    d = robot_radius + r_o + 30.0
    for da in DROP_OFFSETS:
        px, py = x + d * math.cos(theta + da), y + d * math.sin(theta + da)
        if not (r_o < px < width - r_o and r_o < py < height - r_o):
            continue
        if all((px - o["x"]) ** 2 + (py - o["y"]) ** 2
               > (r_o + bounding_radius(o["shape"], o["size"]) + 5.0) ** 2 for o in others):
            return px, py
    return x + robot_radius * math.cos(theta), y + robot_radius * math.sin(theta)  # gripper point


def _rgb(name: str) -> tuple[int, int, int]:
    return COLORS.get(name, DEFAULT_OBJECT_COLOR)


# ---------------------------------------------------------------------------- columns helpers
class Rows:
    """Accumulates rows of one entity for one ``send_columns`` call (one or two timelines)."""

    def __init__(self, with_experience: bool = True) -> None:
        self.with_experience = with_experience
        self.exp: list[int] = []
        self.sim: list[float] = []

    def add(self, exp: int | None, sim: float) -> None:
        if self.with_experience:
            assert exp is not None
            self.exp.append(exp)
        self.sim.append(sim)

    def __len__(self) -> int:
        return len(self.sim)

    def indexes(self) -> list[Any]:
        import rerun as rr

        idx = [rr.TimeColumn(TL_SIM, duration=np.asarray(self.sim, dtype=np.float64))]
        if self.with_experience:
            idx.insert(0, rr.TimeColumn(TL_EXP, sequence=np.asarray(self.exp, dtype=np.int64)))
        return idx


class StripRows(Rows):
    """Rows of a LineStrips2D entity: a variable number of strips per row."""

    def __init__(self, with_experience: bool = True) -> None:
        super().__init__(with_experience)
        self.strips: list[np.ndarray] = []
        self.colors: list[tuple[int, ...]] = []
        self.lengths: list[int] = []

    def add_row(self, exp: int | None, sim: float, strips: Sequence[np.ndarray],
                colors: Sequence[tuple[int, ...]]) -> None:
        self.add(exp, sim)
        self.strips.extend(strips)
        self.colors.extend(colors)
        self.lengths.append(len(strips))

    def send(self, rec: Any, path: str, radius: float = LINE_RADIUS) -> None:
        import rerun as rr

        if not len(self):
            return
        n = len(self.strips)
        colors = np.asarray(self.colors, dtype=np.uint8).reshape(n, 3)
        cols = rr.LineStrips2D.columns(strips=self.strips, colors=colors,
                                       radii=np.full(n, radius, dtype=np.float32)
                                       ).partition(self.lengths)
        rec.send_columns(path, indexes=self.indexes(), columns=cols)


# ---------------------------------------------------------------------------- recording
@dataclass
class ReplaySummary:
    path: Path
    experiences: int = 0
    episodes: int = 0
    seconds: float = 0.0
    size_bytes: int = 0
    graph_states: int = 0
    viewer: str = ""
    truncated: bool = False


def _episode_times(log: Log) -> tuple[dict[int, float], dict[int, JSONDict], dict[int, JSONDict]]:
    """Sim-time offset of every episode (episodes end to end), and their start / end events."""
    starts: dict[int, JSONDict] = {}
    ends: dict[int, JSONDict] = {}
    for ev in log.episodes:
        (starts if ev.get("event") == "start" else ends)[int(ev["episode"])] = ev
    last_t: dict[int, float] = defaultdict(float)
    for e in log.experiences:
        last_t[e.episode] = max(last_t[e.episode], e.t_end)
    eps = sorted(set(starts) | set(ends) | set(last_t))
    offsets: dict[int, float] = {}
    acc = 0.0
    for k in eps:
        offsets[k] = acc
        dur = float(ends[k]["t"]) if k in ends and "t" in ends[k] else last_t.get(k, 0.0)
        acc += max(dur, last_t.get(k, 0.0))
    return offsets, starts, ends


def _cfg_get(cfg: JSONDict, *keys: str, default: float) -> float:
    cur: Any = cfg
    for k in keys:
        if not isinstance(cur, dict) or k not in cur:
            return default
        cur = cur[k]
    try:
        return float(cur)
    except (TypeError, ValueError):
        return default


def _world_cfg(cfg: JSONDict) -> JSONDict:
    w = cfg.get("world")
    return w if isinstance(w, dict) else cfg


def build_blueprint(has_graph: bool, has_curve: bool, width: float, height: float) -> Any:
    import rerun.blueprint as rrb

    pad = 0.05 * max(width, height)
    world_view = rrb.Spatial2DView(
        name="world", origin="/", contents=["+ /world/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=[-pad, width + pad], y_range=[-height - pad, pad]))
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
    right.append(rrb.TextLogView(name="experiences", origin="/log"))
    shares.append(1.2)
    return rrb.Blueprint(
        rrb.Horizontal(world_view, rrb.Vertical(*right, row_shares=shares), column_shares=[3, 2]),
        rrb.TimePanel(timeline=TL_EXP),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


def record(rec: Any, inp: RunInputs, keep: set[int] | None) -> tuple[int, int, int]:
    """Log everything to ``rec``. Returns (experiences, episodes, graph states) replayed."""
    import rerun as rr

    log = inp.log
    wcfg = _world_cfg(inp.config)
    offsets, starts, ends = _episode_times(log)
    exps_all = log.experiences
    sel = [i for i, e in enumerate(exps_all) if keep is None or e.episode in keep]
    episodes = sorted({exps_all[i].episode for i in sel} | {k for k in starts
                                                            if keep is None or k in keep})
    first_layout = next((starts[k]["layout"] for k in sorted(starts) if "layout" in starts[k]), {})
    arena = first_layout.get("arena", {})
    width = float(arena.get("width", _cfg_get(wcfg, "arena", "width", default=3000.0)))
    height = float(arena.get("height", _cfg_get(wcfg, "arena", "height", default=3000.0)))
    robot_r = float(first_layout.get("robot", {}).get(
        "radius", _cfg_get(wcfg, "robot", "radius", default=150.0)))
    fov = _cfg_get(wcfg, "camera", "fov", default=math.radians(60.0))
    cam_range = _cfg_get(wcfg, "camera", "range", default=3000.0)

    # ---------------------------------------------------------------- static parts
    rec.log("world", rr.Transform3D(mat3x3=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]), static=True)
    walls = np.array([(0, 0), (width, 0), (width, height), (0, height), (0, 0)], dtype=float)
    rec.log("world/arena", rr.LineStrips2D([walls], colors=[(200, 200, 200)], radii=[12.0]),
            static=True)
    a = np.linspace(0.0, 2.0 * math.pi, 33)
    body = np.stack([robot_r * np.cos(a), robot_r * np.sin(a)], axis=1)
    heading = np.array([(0.0, 0.0), (robot_r * 1.3, 0.0)])
    rec.log("world/robot/body", rr.LineStrips2D([body, heading], colors=[(240, 240, 240)] * 2,
                                                radii=[10.0, 10.0]), static=True)
    # drawn no longer than the arena diagonal: walls block the view beyond it anyway
    cam_range = min(cam_range, math.hypot(width, height))
    arc = np.linspace(-fov / 2.0, fov / 2.0, 17)
    cone = np.vstack([[0.0, 0.0], np.stack([cam_range * np.cos(arc), cam_range * np.sin(arc)], 1),
                      [0.0, 0.0]])
    rec.log("world/robot/camera", rr.LineStrips2D([cone], colors=[(255, 255, 120, 90)],
                                                  radii=[4.0]), static=True)
    has_labels = any(e.src_state is not None for e in log.experiences)
    wanted_series = {"rewards"} | ({"learning"} if inp.curve else set()) | (
        {"states"} if inp.curve or inp.state_space is not None or has_labels else set())
    for path, names, colors in (
            ("metrics/rewards/reward", "reward", (255, 150, 40)),
            ("metrics/rewards/episode_return", "episode return", (90, 160, 255)),
            ("metrics/learning/eval_return", "evaluation return", (80, 200, 120)),
            ("metrics/learning/eval_ci_low", "95% CI low", (140, 140, 140)),
            ("metrics/learning/eval_ci_high", "95% CI high", (140, 140, 140)),
            ("metrics/states/states_visited", "distinct states visited", (90, 160, 255)),
            ("metrics/states/splits", "splits", (230, 40, 40))):
        if path.split("/")[1] not in wanted_series:
            continue
        rec.log(path, rr.SeriesLines(names=names, colors=[colors]), static=True)

    # ---------------------------------------------------------------- world over time
    objects_ep = StripRows(with_experience=False)  # episode starts: sim_time only
    objects_x = StripRows()
    held_ep = StripRows(with_experience=False)
    held_x = StripRows()
    traj_ep = StripRows(with_experience=False)
    traj_x = StripRows()
    pose_t: list[float] = []
    pose_xyz: list[np.ndarray] = []
    pose_th: list[np.ndarray] = []
    pose_end_exp: list[int] = []
    pose_end_sim: list[float] = []
    pose_end: list[tuple[float, float, float]] = []
    ep_text_sim: list[float] = []
    ep_text_exp: list[int] = []
    ep_text: list[str] = []
    traj_by_key = {(int(t["episode"]), int(t["step"])): t for t in log.trajectories}

    def held_strips(h: JSONDict | None) -> tuple[list[np.ndarray], list[tuple[int, int, int]]]:
        if not h:
            return [], []
        r_o = bounding_radius(h["shape"], float(h["size"]))
        return [outline(h["shape"], float(h["size"]), robot_r + r_o, 0.0, 0.0)], [_rgb(h["color"])]

    def obj_strips(objs: dict[int, JSONDict]) -> tuple[list[np.ndarray],
                                                        list[tuple[int, int, int]]]:
        s = [outline(o["shape"], float(o["size"]), float(o["x"]), float(o["y"]),
                     float(o.get("angle", 0.0))) for o in objs.values()]
        return s, [_rgb(o["color"]) for o in objs.values()]

    by_episode: dict[int, list[int]] = defaultdict(list)
    for i in sel:
        by_episode[exps_all[i].episode].append(i)
    ep_returns: list[tuple[int, float, float]] = []  # (exp index, sim time, return)

    for k in episodes:
        off = offsets.get(k, 0.0)
        start = starts.get(k, {})
        layout = start.get("layout") or {}
        objs: dict[int, JSONDict] = {int(o["id"]): dict(o) for o in layout.get("objects", [])}
        t0 = off + float(start.get("t", 0.0))
        if layout:
            s, c = obj_strips(objs)
            objects_ep.add_row(None, t0, s, c)
            s, c = held_strips(layout.get("held"))
            held_ep.add_row(None, t0, s, c)
            traj_ep.add_row(None, t0, [], [])
            rob = layout.get("robot", {})
            if rob:
                pose_t.append(t0)
                pose_xyz.append(np.array([[rob["x"], rob["y"], 0.0]]))
                pose_th.append(np.array([rob["theta"]]))
        idxs = by_episode.get(k, [])
        n_obj = len(objs)
        held_desc = (f", holding {layout['held']['color']} {layout['held']['shape']}"
                     if layout.get("held") else "")
        if idxs:
            ep_text_exp.append(idxs[0])
            ep_text_sim.append(t0)
            ep_text.append(f"episode {k} starts: {n_obj} objects{held_desc}")
        ret = 0.0
        prev_held: Any = "unset"
        for j, i in enumerate(idxs):
            e = exps_all[i]
            ret += e.reward
            changed = j == 0
            if e.action == "pick" and e.outcome == "success" and not e.src.holding \
                    and e.dest.holding and e.dest.held is not None:
                changed = objs.pop(e.dest.held.id, None) is not None or changed
            elif e.action == "drop" and e.src.holding and e.src.held is not None \
                    and not e.dest.holding:
                h = e.src.held
                o: JSONDict = {"id": h.id, "color": h.color, "shape": h.shape, "size": h.size}
                o["x"], o["y"] = drop_position(o, e.dest.pose.x, e.dest.pose.y, e.dest.pose.theta,
                                               robot_r, width, height, objs.values())
                o["angle"] = e.dest.pose.theta
                objs[h.id] = o
                changed = True
            t_end = off + e.t_end
            if changed:
                s, c = obj_strips(objs)
                objects_x.add_row(i, t_end, s, c)
            held_now = (e.dest.held.id, e.dest.held.size) if e.dest.held is not None else None
            if j == 0 or held_now != prev_held:
                hd = None
                if e.dest.held is not None:
                    hd = {"shape": e.dest.held.shape, "size": e.dest.held.size,
                          "color": e.dest.held.color}
                s, c = held_strips(hd)
                held_x.add_row(i, t_end, s, c)
            prev_held = held_now
            tr = traj_by_key.get((e.episode, e.step))
            if tr is not None and len(tr["t"]) > 0:
                tt = np.asarray(tr["t"], dtype=float)
                xy = np.stack([np.asarray(tr["x"], float), np.asarray(tr["y"], float)], axis=1)
                th = np.asarray(tr["theta"], dtype=float)
            else:
                tt = np.array([e.t_start, e.t_end])
                xy = np.array([[e.src.pose.x, e.src.pose.y], [e.dest.pose.x, e.dest.pose.y]])
                th = np.array([e.src.pose.theta, e.dest.pose.theta])
            strip = xy if len(xy) > 1 else np.vstack([xy, xy])
            traj_x.add_row(i, off + e.t_start, [strip],
                           [ACTION_COLORS.get(e.action, (255, 255, 255))])
            pose_t.extend((off + tt).tolist())
            pose_xyz.append(np.column_stack([xy, np.zeros(len(xy))]))
            pose_th.append(th)
            pose_end_exp.append(i)
            pose_end_sim.append(t_end)
            pose_end.append((e.dest.pose.x, e.dest.pose.y, e.dest.pose.theta))
        if idxs:
            last = exps_all[idxs[-1]]
            end = ends.get(k)
            r = float(end["return"]) if end is not None and "return" in end else ret
            ep_returns.append((idxs[-1], off + last.t_end, r))
            if end is not None:
                ep_text_exp.append(idxs[-1])
                ep_text_sim.append(off + last.t_end)
                ep_text.append(f"episode {k} ends: return {r:g}, {end.get('length', len(idxs))} "
                               f"actions")

    objects_ep.send(rec, "world/objects")
    objects_x.send(rec, "world/objects")
    held_ep.send(rec, "world/robot/held")
    held_x.send(rec, "world/robot/held")
    traj_ep.send(rec, "world/trajectory", radius=6.0)
    traj_x.send(rec, "world/trajectory", radius=6.0)

    if pose_t:
        xyz = np.vstack(pose_xyz)
        th = np.concatenate(pose_th)
        rec.send_columns("world/robot",
                         indexes=[rr.TimeColumn(TL_SIM, duration=np.asarray(pose_t))],
                         columns=rr.Transform3D.columns(translation=xyz, quaternion=_quat(th)))
    if pose_end:
        pe = np.asarray(pose_end)
        rec.send_columns(
            "world/robot",
            indexes=[rr.TimeColumn(TL_EXP, sequence=np.asarray(pose_end_exp)),
                     rr.TimeColumn(TL_SIM, duration=np.asarray(pose_end_sim))],
            columns=rr.Transform3D.columns(
                translation=np.column_stack([pe[:, :2], np.zeros(len(pe))]),
                quaternion=_quat(pe[:, 2])))

    # ---------------------------------------------------------------- scalars and text
    sim_end = np.array([offsets.get(exps_all[i].episode, 0.0) + exps_all[i].t_end for i in sel])
    exp_idx = np.asarray(sel, dtype=np.int64)

    def scalars(path: str, idx: np.ndarray, sim: np.ndarray, values: Sequence[float]) -> None:
        if len(idx):
            rec.send_columns(path, indexes=[rr.TimeColumn(TL_EXP, sequence=idx),
                                            rr.TimeColumn(TL_SIM, duration=sim)],
                             columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))

    scalars("metrics/rewards/reward", exp_idx, sim_end, [exps_all[i].reward for i in sel])
    if ep_returns:
        scalars("metrics/rewards/episode_return", np.array([r[0] for r in ep_returns]),
                np.array([r[1] for r in ep_returns]), [r[2] for r in ep_returns])
    if sel:
        lines = [_exp_line(i, exps_all[i]) for i in sel]
        levels = ["INFO" if exps_all[i].outcome == "success" else "WARN" for i in sel]
        rec.send_columns("log/experiences", indexes=[rr.TimeColumn(TL_EXP, sequence=exp_idx),
                                                     rr.TimeColumn(TL_SIM, duration=sim_end)],
                         columns=rr.TextLog.columns(text=lines, level=levels))
    if ep_text:
        rec.send_columns("log/episodes",
                         indexes=[rr.TimeColumn(TL_EXP, sequence=np.asarray(ep_text_exp)),
                                  rr.TimeColumn(TL_SIM, duration=np.asarray(ep_text_sim))],
                         columns=rr.TextLog.columns(text=ep_text, level=["DEBUG"] * len(ep_text)))

    # learning curve: experiences column = number of experiences seen -> index n - 1
    n_all = len(exps_all)
    all_sim = np.array([offsets.get(e.episode, 0.0) + e.t_end for e in exps_all])

    def at(n: float) -> tuple[int, float]:
        i = int(min(max(n - 1, 0), max(n_all - 1, 0)))
        return i, float(all_sim[i]) if n_all else 0.0

    curve = [r for r in inp.curve if "experiences" in r]
    if curve:
        idx_sim = [at(r["experiences"]) for r in curve]
        ci = np.array([p[0] for p in idx_sim], dtype=np.int64)
        cs = np.array([p[1] for p in idx_sim])
        for col, path in (("eval_return", "metrics/learning/eval_return"),
                          ("eval_ci_low", "metrics/learning/eval_ci_low"),
                          ("eval_ci_high", "metrics/learning/eval_ci_high")):
            m = [j for j, r in enumerate(curve) if col in r and math.isfinite(r[col])]
            if m:
                scalars(path, ci[m], cs[m], [curve[j][col] for j in m])

    splits = list((inp.state_space or {}).get("splits", []))
    if has_labels:
        seen: set[str] = set()
        visited: list[int] = []
        for e in exps_all:
            for s in (e.src_state, e.dest_state):
                if s is not None:
                    seen.add(s)
            visited.append(len(seen))
        v = np.asarray(visited)
        scalars("metrics/states/states_visited", exp_idx, sim_end, v[exp_idx] if len(sel) else [])
    elif curve and any("states_visited" in r for r in curve):
        m = [j for j, r in enumerate(curve) if "states_visited" in r]
        scalars("metrics/states/states_visited",
                np.array([at(curve[j]["experiences"])[0] for j in m]),
                np.array([at(curve[j]["experiences"])[1] for j in m]),
                [curve[j]["states_visited"] for j in m])
    if inp.state_space is not None and sel:
        split_at = np.sort(np.array([int(s.get("experience", 0)) for s in splits], dtype=np.int64))
        counts = np.searchsorted(split_at, exp_idx, side="right")
        scalars("metrics/states/splits", exp_idx, sim_end, counts.astype(float))

    n_graph = 0
    if inp.state_space is not None and sel:
        n_graph = _record_graph(rec, inp.state_space, exps_all, sel, sim_end, has_labels)
    return len(sel), len([k for k in episodes if by_episode.get(k)]), n_graph


def _quat(theta: np.ndarray) -> np.ndarray:
    h = np.asarray(theta, dtype=float) / 2.0
    z = np.zeros_like(h)
    return np.column_stack([z, z, np.sin(h), np.cos(h)]).astype(np.float32)


def _exp_line(i: int, e: Experience) -> str:
    states = ""
    if e.src_state is not None or e.dest_state is not None:
        states = f"  {e.src_state} -> {e.dest_state}"
    end = " [terminated]" if e.terminated else (" [truncated]" if e.truncated else "")
    return (f"#{i} ep {e.episode} step {e.step}: {e.action} {e.outcome} "
            f"r={e.reward:g}{states}{end}")


# ---------------------------------------------------------------------------- state graph
class Folding:
    """Maps final state labels to the label they had at an earlier time (before later splits)."""

    def __init__(self, splits: Sequence[JSONDict]) -> None:
        self.parent: dict[str, tuple[str, int]] = {}
        self.split_at: dict[str, int] = {str(s["state"]): int(s.get("experience", 0))
                                         for s in splits if "state" in s}
        for s in splits:
            for c in s.get("children", []):
                self.parent[str(c)] = (str(s["state"]), int(s.get("experience", 0)))

    def obsolete(self, label: str, i: int) -> bool:
        """True when ``label`` had been split by time ``i`` (its experiences are stale)."""
        return label in self.split_at and self.split_at[label] <= i

    def at(self, label: str, i: int) -> str:
        seen = 0
        while label in self.parent and self.parent[label][1] > i and seen < 10_000:
            label = self.parent[label][0]
            seen += 1
        return label


def _record_graph(rec: Any, ss: JSONDict, exps: list[Experience], sel: list[int],
                  sim_end: np.ndarray, has_labels: bool) -> int:
    import rerun as rr

    states = {str(s["label"]): s for s in ss.get("states", []) if "label" in s}
    splits = list(ss.get("splits", []))
    fold = Folding(splits)
    n = len(exps)
    # snapshot times (global experience indices, restricted to the replayed ones)
    sel_arr = np.asarray(sel, dtype=np.int64)
    wanted = {sel[0], sel[-1]}
    wanted.update(int(s.get("experience", 0)) for s in splits)
    step = max(1, len(sel) // GRAPH_CHECKPOINTS)
    wanted.update(sel[::step])
    snap_times = sorted({int(sel_arr[min(np.searchsorted(sel_arr, t), len(sel_arr) - 1)])
                         for t in wanted})

    # cumulative transition counts at the snapshot times
    counts: Counter[tuple[str, str, str]] = Counter()
    seen_labels: set[str] = set()
    # (time, node ids, labels, radii, edges, index of node ids, number of state nodes first)
    snaps: list[tuple[int, list[str], list[str], list[float], list[tuple[str, str]],
                      dict[str, int], int]] = []
    positions: list[np.ndarray] = []
    ptr = 0
    for t in snap_times:
        while has_labels and ptr <= t and ptr < n:
            e = exps[ptr]
            if e.src_state is not None and e.dest_state is not None:
                counts[(e.src_state, e.action, e.dest_state)] += 1
                seen_labels.update((e.src_state, e.dest_state))
            ptr += 1
        trans: Counter[tuple[str, str, str]] = Counter()
        if has_labels and not (t == n - 1 and ss.get("transitions")):
            for (s, a, d), c in counts.items():
                if not (fold.obsolete(s, t) or fold.obsolete(d, t)):
                    trans[(fold.at(s, t), a, fold.at(d, t))] += c
        else:  # no labels, or the end of the run: the final (recomputed) transitions
            for tr in ss.get("transitions", []):
                key = (fold.at(str(tr["src"]), t), str(tr["action"]), fold.at(str(tr["dest"]), t))
                trans[key] += int(tr.get("count", 1))
        labels_now = sorted({fold.at(s, t) for s in states if not fold.obsolete(s, t)}
                            | {fold.at(s, t) for s in seen_labels if not fold.obsolete(s, t)}
                            | {x for k in trans for x in (k[0], k[2])})
        totals: Counter[tuple[str, str]] = Counter()
        for (s, a, _d), c in trans.items():
            totals[(s, a)] += c
        node_ids: list[str] = []
        node_labels: list[str] = []
        radii: list[float] = []
        edges: list[tuple[str, str]] = []
        for lab in labels_now:
            node_ids.append(lab)
            node_labels.append(_state_label(lab, t, states, fold))
            radii.append(14.0)
        for (s, a, d), c in sorted(trans.items()):
            eid = _edge_id(s, a, d)
            node_ids.append(eid)
            node_labels.append(f"{a} p={c / totals[(s, a)]:.2f}")
            radii.append(4.0)
            edges.extend([(s, eid), (eid, d)])
        index = {nid: j for j, nid in enumerate(node_ids)}
        pos = _graph_positions(labels_now, sorted(trans))
        positions.append(np.array([pos[nid] for nid in node_ids], dtype=np.float32))
        snaps.append((t, node_ids, node_labels, radii, edges, index, len(labels_now)))

    path = "graph/states"
    snap_sim = np.array([sim_end[int(np.searchsorted(sel_arr, t))] for t, *_ in snaps])
    idx = [rr.TimeColumn(TL_EXP, sequence=np.array([s[0] for s in snaps], dtype=np.int64)),
           rr.TimeColumn(TL_SIM, duration=snap_sim)]
    lengths = [len(s[1]) for s in snaps]
    cols = rr.GraphNodes.columns(
        node_ids=[x for s in snaps for x in s[1]], labels=[x for s in snaps for x in s[2]],
        radii=np.array([x for s in snaps for x in s[3]], dtype=np.float32),
        positions=np.vstack(positions),
        show_labels=np.ones(sum(lengths), dtype=bool)).partition(lengths)
    rec.send_columns(path, indexes=idx, columns=cols)
    edge_lengths = [len(s[4]) for s in snaps]
    ecols = rr.GraphEdges.columns(edges=[x for s in snaps for x in s[4]] or np.zeros((0, 2), str),
                                  graph_type=["directed"] * sum(edge_lengths)
                                  ).partition(edge_lengths)
    rec.send_columns(path, indexes=idx, columns=ecols)

    # per-experience highlight: colours of the current snapshot's nodes
    colors: list[np.ndarray] = []
    clens: list[int] = []
    si = 0
    for i in sel:
        while si + 1 < len(snaps) and snaps[si + 1][0] <= i:
            si += 1
        t, node_ids, _l, _r, _e, index, n_states = snaps[si]
        c = np.empty((len(node_ids), 3), dtype=np.uint8)
        c[:n_states] = NODE_COLOR
        c[n_states:] = EDGE_NODE_COLOR
        e = exps[i]
        if e.src_state is not None and e.dest_state is not None:
            s, d = fold.at(e.src_state, t), fold.at(e.dest_state, t)
            for nid, col in ((s, SRC_COLOR), (_edge_id(s, e.action, d), TAKEN_COLOR),
                             (d, DEST_COLOR)):
                if nid in index:
                    c[index[nid]] = col
        colors.append(c)
        clens.append(len(c))
    rec.send_columns(path, indexes=[rr.TimeColumn(TL_EXP, sequence=sel_arr),
                                    rr.TimeColumn(TL_SIM, duration=sim_end)],
                     columns=rr.GraphNodes.columns(colors=np.vstack(colors)).partition(clens))
    return snaps[-1][6]


def _edge_id(src: str, action: str, dest: str) -> str:
    """Node id of the transition node of (src, action, dest); state labels may contain '|'."""
    return f"{src} --{action}--> {dest}"


def _graph_positions(states: Sequence[str], trans: Sequence[tuple[str, str, str]]
                     ) -> dict[str, tuple[float, float]]:
    """Fixed layout: states on a circle; a transition node near the middle of its edge, shifted
    sideways by action (so the four actions between two states do not overlap, and the two
    directions fall on opposite sides); self-loops stacked outwards from their state."""
    n = max(len(states), 1)
    radius = max(220.0, 110.0 * n / math.pi)
    pos: dict[str, tuple[float, float]] = {}
    for j, lab in enumerate(states):
        a = math.pi / 2 - 2 * math.pi * j / n
        pos[lab] = (radius * math.cos(a), -radius * math.sin(a)) if n > 1 else (0.0, 0.0)
    for s, a_name, d in trans:
        k = ACTION_ORDER.get(a_name, len(ACTION_ORDER)) + 1
        (x0, y0), (x1, y1) = pos[s], pos[d]
        if s == d:
            ux, uy = (x0, y0)
            norm = math.hypot(ux, uy) or 1.0
            ux, uy = (ux / norm, uy / norm) if math.hypot(x0, y0) > 0 else (0.0, -1.0)
            r = 55.0 + 30.0 * k
            pos[_edge_id(s, a_name, d)] = (x0 + r * ux, y0 + r * uy)
        else:
            dx, dy = x1 - x0, y1 - y0
            norm = math.hypot(dx, dy) or 1.0
            px, py = -dy / norm, dx / norm
            off = 26.0 * k
            pos[_edge_id(s, a_name, d)] = ((x0 + x1) / 2 + off * px, (y0 + y1) / 2 + off * py)
    return pos


def _state_label(label: str, t: int, states: dict[str, JSONDict], fold: Folding) -> str:
    """``label  greedy V=...``; a folded parent shows its descendants' visit-weighted mean."""
    s = states.get(label)
    if s is not None:
        return f"{label}  {s.get('greedy', '?')} V={float(s.get('V', 0.0)):.2f}"
    kids = [st for lab, st in states.items() if lab != label and fold.at(lab, t) == label]
    if not kids:
        return label
    w = np.array([max(float(k.get("visits", 1)), 1e-9) for k in kids])
    v = float(np.dot(w, [float(k.get("V", 0.0)) for k in kids]) / w.sum())
    greedy = max(kids, key=lambda k: float(k.get("visits", 0))).get("greedy", "?")
    return f"{label}  ~{greedy} V~{v:.2f}"


# ---------------------------------------------------------------------------- entry point
def run_replay(run: Path | str, out: Path | None = None, spawn: bool = False,
               connect: str | None = None, episodes: str | None = None,
               console: Console | None = None) -> ReplaySummary:
    """Write a Rerun recording of ``run`` (and stream it to / open it in a viewer on request)."""
    import rerun as rr

    console = console or Console()
    t0 = time.perf_counter()
    keep = parse_episodes(episodes)
    url = host = None
    port = 0
    if connect is not None:
        url, host, port = normalize_url(connect)
    inp = load_run(run)
    out = Path(out) if out is not None else default_out(run)
    if out.suffix != ".rrd":
        raise AffordError(f"--out: expected a .rrd file name, got {out}")
    out.parent.mkdir(parents=True, exist_ok=True)
    viewer_msgs: list[str] = []
    sinks: list[Any] = []
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    sinks.append(rr.FileSink(str(tmp)))
    if url is not None and host is not None:
        if port_open(host, port, timeout=1.0):
            sinks.append(rr.GrpcSink(url))
            viewer_msgs.append(f"streamed to viewer at {url}")
        else:
            viewer_msgs.append(f"no Rerun viewer listening at {url} (start one with `rerun`); "
                               f"wrote the file only")
    summary = ReplaySummary(path=out, truncated=inp.log.truncated)
    rec = rr.RecordingStream("afford", recording_id=f"afford-replay-{inp.run_dir.name}")
    try:
        rec.set_sinks(*sinks)
        rec.send_recording_name(inp.run_dir.name)
        has_graph = inp.state_space is not None
        layout = next((ev.get("layout") for ev in inp.log.episodes if ev.get("layout")), None) or {}
        arena = layout.get("arena", {})
        wcfg = _world_cfg(inp.config)
        width = float(arena.get("width", _cfg_get(wcfg, "arena", "width", default=3000.0)))
        height = float(arena.get("height", _cfg_get(wcfg, "arena", "height", default=3000.0)))
        rec.send_blueprint(build_blueprint(has_graph, bool(inp.curve), width, height))
        n_exp, n_ep, n_states = record(rec, inp, keep)
        rec.flush(timeout_sec=10.0)
        rec.disconnect()
    except BaseException:
        del rec
        tmp.unlink(missing_ok=True)
        raise
    del rec
    if keep is not None and n_exp == 0:
        tmp.unlink(missing_ok=True)
        raise AffordError(f"--episodes: no experiences in episodes {episodes!r} of {inp.log.path}")
    os.replace(tmp, out)
    summary.experiences, summary.episodes, summary.graph_states = n_exp, n_ep, n_states
    summary.size_bytes = out.stat().st_size
    if spawn:
        viewer_msgs.append(_spawn_viewer(out))
    summary.seconds = time.perf_counter() - t0
    summary.viewer = "; ".join(viewer_msgs)
    graph = f", {n_states} internal states" if has_graph else ""
    console.print(f"replay: {n_exp} experiences in {n_ep} episodes{graph} -> {out} "
                  f"({summary.size_bytes / 1024:.0f} KiB, {summary.seconds:.1f} s)",
                  highlight=False, soft_wrap=True)
    for m in viewer_msgs:
        console.print(f"viewer: {m}", highlight=False, soft_wrap=True)
    return summary


def _spawn_viewer(path: Path) -> str:
    exe = rerun_executable()
    if exe is None:
        return f"no `rerun` executable found; open {path} with the Rerun viewer"
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return f"no display (headless machine); open {path} later with `rerun {path}`"
    try:
        proc = subprocess.Popen([exe, str(path)], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
    except OSError as e:
        return f"could not start the viewer ({e}); open {path} with `rerun {path}`"
    try:
        code = proc.wait(timeout=1.5)
    except subprocess.TimeoutExpired:
        return f"opened {path} in a new Rerun viewer (pid {proc.pid})"
    return f"the viewer exited at once (status {code}); open {path} with `rerun {path}`"
