"""Gymnasium environments over afford worlds: one step = one whole skill (a discrete event).

:class:`SkillEnv` wraps any world kind that declares a Gymnasium observation encoder
(``WorldKind.observation``) and runs its episodes through the episode engine
(:class:`afford.episode.Episode`), so rewards, termination and truncation are the task's, exactly
as in ``simulate`` and ``train-policy``.

``afford/Foraging-v0`` (:class:`ForagingEnv`) is the paper's foraging task:

Actions
    ``Discrete(4)``: 0 find, 1 goto, 2 pick, 3 drop (the world's skills, in order).
Observations
    ``Box(float32)`` encoding the snapshot (``afford/worlds/foraging/observation.py``); the full
    snapshot is in ``info["snapshot"]``.
Rewards
    The task's reward rules (default forage: 1 when an object is picked up).
Episode end
    ``terminated`` when an object matching the task's ``terminate_when`` is held (or the world
    ends the episode); ``truncated`` after ``max_actions`` skills.

``world`` and ``task`` are config models, or a file or shipped name as the CLI takes them
(``gymnasium.make("afford/Foraging-v0", world="world/sparse", task="tasks/forage-red")``).
An env pickles and deep-copies (vector envs with the ``spawn`` start method need it): it is
rebuilt from its configs and, mid-episode, replays the episode's actions from the random state
of its reset (the world is deterministic), so the copy continues exactly as the original.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from afford.episode import Episode
from afford.tasks import TaskConfig, check_task, load_task, world_task
from afford.worlds import kind_of, load_world_config

ENV_ID = "afford/Foraging-v0"


class SkillEnv(gym.Env[np.ndarray, int]):
    """A world and a task as a Gymnasium env whose actions are the world's skills."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, world: Any, task: TaskConfig | str | os.PathLike[str] | None = None,
                 render_mode: str | None = None) -> None:
        if isinstance(world, str | os.PathLike):
            world = load_world_config(_config_file(world))
        kind = kind_of(world)
        if task is None:
            own = world_task(world)
            if own is None:
                raise ValueError(f"task: the {kind.name} world ships no task of its own "
                                 f"(WorldKind.task); pass task=")
            task = load_task(own, kind)
        if isinstance(task, str | os.PathLike):
            task = load_task(_config_file(task), kind)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        if render_mode is not None and kind.drawing is None:
            raise ValueError(f"render_mode: the {kind.name} world declares no drawing "
                             f"(WorldKind.drawing)")
        self.cfg = world
        self.kind = kind
        self.task = task
        self.render_mode = render_mode
        check_task(self.task, kind)
        self.world = kind.make(world)
        if kind.observation is not None:
            obs = kind.observation
            self._encode = obs.encode
            high = np.full(obs.size(world), obs.high(world), dtype=np.float32)
            self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        else:
            self.observation_space, self._encode = feature_observation(kind.language)
        self.action_space = spaces.Discrete(len(kind.skills))
        self._episode: Episode | None = None
        self._reset_state: dict[str, Any] | None = None  # np_random's state at the last reset
        self._actions: list[int] = []  # the actions of the running episode
        self._layout: Any = None  # the episode-start layout and the objects now (rgb_array)
        self._scene: Any = None
        self._snapshot: Any = None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_state = self.np_random.bit_generator.state
        self._actions = []
        self._episode = Episode(self.world, self.task, self.np_random)
        snap = self._episode.snapshot
        self._snapshot = snap
        if self.render_mode is not None:
            from afford.replay.scene import Scene

            self._layout = self.world.layout()
            self._scene = Scene(self._layout, self.kind.drawing, self.cfg)
        return self._encode(snap, self.cfg), {"snapshot": snap}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._episode is None:
            raise RuntimeError("step() called before reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action: expected an int in [0, {self.action_space.n}), "
                             f"got {action!r}")
        step = self._episode.step(self.kind.skills[int(action)])
        self._actions.append(int(action))
        e = step.experience
        self._snapshot = e.dest
        if self._scene is not None:
            self._scene.apply_events([ev.to_dict() for ev in step.result.events])
        info = {"snapshot": e.dest, "outcome": e.outcome, "action": e.action}
        if e.terminated or e.truncated:
            self._episode = None
        return self._encode(e.dest, self.cfg), float(e.reward), e.terminated, e.truncated, info

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        """The current scene as an RGB array (``render_mode="rgb_array"``; before the first
        reset a blank frame of the background colour), else None."""
        if self.render_mode is None:
            return None
        if self._scene is None:
            return np.full((480, 480, 3), BACKGROUND, dtype=np.uint8)
        return draw_rgb(self.kind.drawing, self.cfg, self._layout, self._scene.records(),
                        self._snapshot)


    # ------------------------------------------------------------------ pickle and copy
    def __getstate__(self) -> dict[str, Any]:
        """The configs, the random state and the running episode's actions (the world itself,
        pymunk and cffi objects, is rebuilt: see the module docstring)."""
        rng = self._np_random
        return {"world": self.cfg, "task": self.task, "spec": self.spec,
                "render_mode": self.render_mode,
                "np_random": None if rng is None else rng.bit_generator.state,
                "np_random_seed": self._np_random_seed, "reset_state": self._reset_state,
                "actions": list(self._actions) if self._episode is not None else None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        SkillEnv.__init__(self, state["world"], state["task"], state.get("render_mode"))
        self.spec = state["spec"]
        self._np_random_seed = state["np_random_seed"]
        self._reset_state = state["reset_state"]
        if state["np_random"] is not None:
            self._np_random = _generator(state["np_random"])
        if state["actions"] is not None and self._reset_state is not None:
            rng = self._np_random = _generator(self._reset_state)
            self._episode = Episode(self.world, self.task, rng)
            if self.render_mode is not None:
                from afford.replay.scene import Scene

                self._layout = self.world.layout()
                self._scene = Scene(self._layout, self.kind.drawing, self.cfg)
            self._snapshot = self._episode.snapshot
            for a in state["actions"]:
                st = self._episode.step(self.kind.skills[a])
                self._snapshot = st.experience.dest
                if self._scene is not None:
                    self._scene.apply_events([ev.to_dict() for ev in st.result.events])
            self._actions = list(state["actions"])
            rng.bit_generator.state = state["np_random"]  # where the replay left it, exactly


def feature_observation(language: Any) -> tuple[spaces.Box, Any]:
    """(Box space, encoder) of the observation made from a feature language's row.

    The vector is the language's feature row (base features, then relations: the matrix rows
    the rule learner sees) with NaN (absent) as 0, followed by one 0/1 flag per numeric or
    categorical feature saying whether it is present. Bounds: booleans and flags [0, 1],
    categories [0, n - 1], numbers unbounded.
    """
    feats = language.space.features
    nullable = [i for i, f in enumerate(feats) if f.kind != "bool"]
    low = [0.0 if f.kind != "num" else -np.inf for f in feats] + [0.0] * len(nullable)
    high = [1.0 if f.kind == "bool" else float(len(f.categories) - 1)
            if f.kind == "cat" and f.categories else np.inf for f in feats] + [1.0] * len(nullable)
    space = spaces.Box(np.asarray(low, np.float32), np.asarray(high, np.float32),
                       dtype=np.float32)

    def encode(snapshot: Any, config: Any) -> np.ndarray:
        row = language.featurize([snapshot])[0]
        present = ~np.isnan(row[nullable])
        return np.concatenate([np.nan_to_num(row, nan=0.0),
                               present.astype(np.float64)]).astype(np.float32)

    return space, encode


#: The background of :func:`draw_rgb` (dark, as in the Rerun viewer ``afford replay`` opens:
#: the worlds' drawings pick their colours for it).
BACKGROUND = (24, 24, 28)


def _rgb(color: Any) -> tuple[float, ...]:
    return tuple(c / 255.0 for c in color)


def draw_rgb(drawing: Any, config: Any, layout: Any, objects: list[Any], snapshot: Any,
             width: int = 480) -> np.ndarray:
    """The scene drawn with a world's Drawing as an (h, width, 3) uint8 array: the scenery of
    the episode-start ``layout``, the ``objects`` lying in the world now, the robot and its
    sensors at the snapshot's pose and the object it holds at its gripper point (as
    ``afford replay`` places them; matplotlib's Agg renderer, on :data:`BACKGROUND`)."""
    import math

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x0, y0, x1, y1 = drawing.extent(config, layout)
    pad = 0.04 * max(x1 - x0, y1 - y0, 1e-9)
    x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
    height = max(1, round(width * (y1 - y0) / (x1 - x0)))
    fig = Figure(figsize=(width / 100, height / 100), dpi=100, facecolor=_rgb(BACKGROUND))
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.axis("off")
    points_per_unit = width / (x1 - x0) * 72 / 100

    def strip(pts: np.ndarray, color: Any, radius: float) -> None:
        ax.plot(pts[:, 0], pts[:, 1], color=_rgb(color),
                lw=max(0.5, 2 * radius * points_per_unit), solid_capstyle="round")

    def place(pts: np.ndarray, x: float, y: float, theta: float) -> np.ndarray:
        c, s = math.cos(theta), math.sin(theta)
        return np.asarray(pts, float) @ np.array([[c, s], [-s, c]]) + (x, y)

    for st in drawing.scenery(config, layout):
        strip(np.asarray(st.points, float), st.color, st.radius)
    for obj in objects:
        out = np.asarray(drawing.outline(obj), float)
        ax.fill(out[:, 0], out[:, 1], color=_rgb(drawing.color(obj)))
    pose = drawing.pose(snapshot)
    if pose is not None:
        x, y, theta = pose
        for st in [*drawing.sensors(config), *drawing.robot(config)]:
            strip(place(st.points, x, y, theta), st.color, st.radius)
        held = drawing.held(snapshot)
        if held is not None:
            r = drawing.robot_radius(config)
            obj = {**held, "x": x + r * math.cos(theta), "y": y + r * math.sin(theta),
                   "angle": theta}
            out = np.asarray(drawing.outline(obj), float)
            ax.fill(out[:, 0], out[:, 1], color=_rgb(drawing.color(obj)))
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _generator(state: dict[str, Any]) -> np.random.Generator:
    """A numpy Generator with the bit generator and state ``state``."""
    bits = getattr(np.random, str(state["bit_generator"]))()
    bits.state = state
    return np.random.Generator(bits)


def _config_file(name: str | os.PathLike[str]) -> Path:
    """A config given as a file or a shipped name (as the CLI's options take them)."""
    from afford.resources import config_path, is_shipped

    path = Path(name)
    if not path.exists() and is_shipped(str(name)):
        return config_path(str(name))
    return path


class ForagingEnv(SkillEnv):
    """``afford/Foraging-v0``: the foraging world (default config) and the forage task."""

    def __init__(self, world: Any = None,
                 task: TaskConfig | str | os.PathLike[str] | None = None,
                 render_mode: str | None = None) -> None:
        if world is None:
            from afford.worlds.foraging import ForagingConfig

            world = ForagingConfig()
        super().__init__(world, task, render_mode)


def register_envs() -> None:
    """Register ``afford/Foraging-v0`` (also done lazily on ``import afford``)."""
    from afford.registration import register_envs as register

    register()
