"""Config of the foraging world (``configs/world/*.yaml`` with ``kind: foraging``).

Units: millimetres, radians, seconds (docs/foraging.md). Episode rules (length, start holding,
termination) are not here: they belong to the task (``configs/tasks/*.yaml``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from afford.config import StrictModel, key_error
from afford.worlds.foraging.types import COLORS, SHAPES

#: Largest arena side and sensor / noise distance, mm (100 m: 33x the shipped 3000 mm arena).
MAX_DISTANCE = 100_000.0
#: Largest object size and gap, mm (10 m).
MAX_SIZE = 10_000.0
#: Longest skill timeout, s (shipped: 8 s and 15 s) and longest pick / drop, s (shipped: 1 s).
MAX_TIMEOUT = 600.0
MAX_DURATION = 60.0
#: Radius of the bounding disc of an object of size 1, by shape (as WorldObject.radius).
BOUNDING_RADIUS = {"circle": 0.5, "square": 1.0 / math.sqrt(2.0), "triangle": 1.0 / math.sqrt(3.0)}
#: Largest crowding (:meth:`ForagingConfig.crowding`) of a world whose objects the arena's random
#: placement (200 tries per object, else the object is skipped) places reliably. Measured with
#: a copy of the placement code on ~700 random worlds x 100 layouts: no world below 0.33
#: dropped an object (worlds too small for one object or the robot are rejected before); near
#: 0.28-0.30 about 1 layout in 1000 drops one. The shipped foraging world is at 0.283 and
#: drops one in ~20 000 layouts (the real code, seed 0); its 13-object variant (0.305) is
#: rejected. The check is conservative for many small objects: 120 objects of 50-150 mm with
#: min_gap 50 (0.376) are rejected although they usually place.
MAX_CROWDING = 0.30


class PhysicsConfig(StrictModel):
    """Simulation timing."""

    dt: float = Field(0.02, ge=1e-4, le=0.1, allow_inf_nan=False,
                      description="physics time step, s; [0.0001, 0.1]: below 0.1 ms a simulated "
                                  "second costs > 10 000 pymunk steps")
    control_rate: float = Field(10.0, ge=1, le=200, allow_inf_nan=False,
                                description="controller rate, Hz; [1, 200] (and rate * dt <= 1)")

    @model_validator(mode="after")
    def _rate_vs_dt(self) -> PhysicsConfig:
        if self.control_rate * self.dt > 1.0 + 1e-9:
            raise key_error(
                "control_rate",
                f"control_rate * dt must be <= 1 (at least one physics step per control tick), "
                f"got {self.control_rate} * {self.dt}")
        return self


class ArenaConfig(StrictModel):
    width: float = Field(3000.0, ge=100, le=MAX_DISTANCE, allow_inf_nan=False,
                         description="mm; [100, 100000] (and the robot and objects must fit)")
    height: float = Field(3000.0, ge=100, le=MAX_DISTANCE, allow_inf_nan=False,
                          description="mm; [100, 100000]")


class RobotConfig(StrictModel):
    radius: float = Field(150.0, ge=10, le=5000, allow_inf_nan=False,
                          description="mm; [10, 5000] (and the robot must fit the arena)")
    max_speed: float = Field(400.0, ge=1, le=10_000, allow_inf_nan=False,
                             description="mm/s; [1, 10000] (10 m/s)")
    max_turn_rate: float = Field(1.5, ge=0.01, le=50, allow_inf_nan=False,
                                 description="rad/s; [0.01, 50]")


class CameraConfig(StrictModel):
    fov: float = Field(1.0472, ge=0.01, le=6.2832, allow_inf_nan=False,
                       description="full field of view, rad; [0.01, 2 pi]")
    range: float = Field(4000.0, ge=1, le=1e6, allow_inf_nan=False,
                         description="mm, measured from the robot centre to the object centre; "
                                     "[1, 1000000]")
    noise_distance: float = Field(0.0, ge=0, le=MAX_DISTANCE, allow_inf_nan=False,
                                  description="std dev of distance noise, mm; [0, 100000]")
    noise_size: float = Field(0.0, ge=0, le=MAX_DISTANCE, allow_inf_nan=False,
                              description="std dev of size noise, mm; [0, 100000]")
    noise_bearing: float = Field(0.0, ge=0, le=6.2832, allow_inf_nan=False,
                                 description="std dev of bearing noise, rad; [0, 2 pi]")


class SonarConfig(StrictModel):
    count: int = Field(8, ge=0, le=64, description="beams; [0, 64]")
    range: float = Field(3000.0, ge=1, le=1e6, allow_inf_nan=False,
                         description="mm from the robot's surface; [1, 1000000]")


class GripperConfig(StrictModel):
    max_size: float = Field(250.0, ge=1, le=MAX_DISTANCE, allow_inf_nan=False,
                            description="largest graspable object, mm; [1, 100000]")
    reach: float = Field(500.0, ge=1, le=MAX_DISTANCE, allow_inf_nan=False,
                         description="largest graspable distance, mm; [1, 100000]")


class ActionsConfig(StrictModel):
    drive: Literal["tick", "per_step"] = Field(
        "tick", description="how the robot is driven: tick = pymunk's driven body, the command "
                            "set once per control tick (~1.8x faster simulate; goto detours "
                            "when its progress stalls, since the body cannot squeeze through "
                            "gaps narrower than itself); per_step = the velocity set every "
                            "physics step minus the contact normals (the earlier drive, kept to "
                            "reproduce earlier runs byte for byte); docs/foraging.md")
    goto_stop_distance: float = Field(250.0, ge=1, le=MAX_DISTANCE, allow_inf_nan=False,
                                      description="goto stops within this distance, mm; "
                                                  "[1, 100000] and <= gripper.reach")
    find_timeout: float = Field(8.0, ge=0.1, le=MAX_TIMEOUT, allow_inf_nan=False,
                                description="s; [0.1, 600]")
    find_sweep: Literal["ccw", "random"] = Field(
        "ccw", description="find's turn direction: ccw = always counter-clockwise (each find "
                           "continues the sweep where the last one stopped); random = drawn per "
                           "call from the world's generator. ccw measured better for expert and "
                           "acquired alike (bench/find_sweep.py)")
    goto_timeout: float = Field(15.0, ge=0.1, le=MAX_TIMEOUT, allow_inf_nan=False,
                                description="s; [0.1, 600]")
    pick_duration: float = Field(1.0, ge=0.01, le=MAX_DURATION, allow_inf_nan=False,
                                 description="s; [0.01, 60] (at least one control tick)")
    drop_duration: float = Field(1.0, ge=0.01, le=MAX_DURATION, allow_inf_nan=False,
                                 description="s; [0.01, 60] (at least one control tick)")


class ObjectsConfig(StrictModel):
    count: int = Field(12, ge=0, le=200, description="objects per episode; [0, 200] (and they "
                                                     "must fit the arena)")
    size_min: float = Field(100.0, ge=1, le=MAX_SIZE, allow_inf_nan=False,
                            description="mm; [1, 10000]")
    size_max: float = Field(400.0, ge=1, le=MAX_SIZE, allow_inf_nan=False,
                            description="mm; [1, 10000] and >= size_min")
    colors: list[str] = Field(default_factory=lambda: list(COLORS[:4]), min_length=1,
                              max_length=100, description="drawn uniformly (repeat to weight)")
    shapes: list[str] = Field(default_factory=lambda: list(SHAPES), min_length=1,
                              max_length=100, description="drawn uniformly (repeat to weight)")
    min_gap: float = Field(100.0, ge=0, le=MAX_SIZE, allow_inf_nan=False,
                           description="minimum free space between placed bodies, mm; [0, 10000]")

    @model_validator(mode="after")
    def _check(self) -> ObjectsConfig:
        if self.size_max < self.size_min:
            raise key_error("size_max", f"size_max must be >= size_min ({_n(self.size_min)}), "
                                        f"got {_n(self.size_max)}")
        for c in self.colors:
            if c not in COLORS:
                raise key_error("colors", f"expected one of {list(COLORS)}, got {c!r}")
        for s in self.shapes:
            if s not in SHAPES:
                raise key_error("shapes", f"expected one of {list(SHAPES)}, got {s!r}")
        return self


def _n(x: float) -> str:
    """A number as it reads in a message (3000.0 -> 3000)."""
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


class ForagingConfig(StrictModel):
    """A foraging world: arena, robot, sensors, grip limits and objects (episode rules: the task).

    Cross-key checks (one-line errors before anything runs): goto stops within reach; the robot
    fits the arena; a single object of ``size_max`` fits the arena; and ``count`` objects are not
    so crowded that the arena's random placement would drop some (:data:`MAX_CROWDING`).
    """

    kind: Literal["foraging"] = Field("foraging", description="world kind (afford.worlds registry)")
    name: str = "foraging"
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    arena: ArenaConfig = Field(default_factory=ArenaConfig)
    robot: RobotConfig = Field(default_factory=RobotConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    sonar: SonarConfig = Field(default_factory=SonarConfig)
    gripper: GripperConfig = Field(default_factory=GripperConfig)
    actions: ActionsConfig = Field(default_factory=ActionsConfig)
    objects: ObjectsConfig = Field(default_factory=ObjectsConfig)

    @model_validator(mode="after")
    def _cross_checks(self) -> ForagingConfig:
        a, g = self.actions, self.gripper
        if a.goto_stop_distance > g.reach:
            raise key_error("actions.goto_stop_distance",
                            f"expected <= gripper.reach ({_n(g.reach)}) so that pick can follow "
                            f"goto, got {_n(a.goto_stop_distance)}")
        w, h = self.arena.width, self.arena.height
        r, gap = self.robot.radius, self.objects.min_gap
        need = 2.0 * (r + gap)
        if min(w, h) <= need:
            raise key_error("robot.radius",
                            f"the robot does not fit the {_n(w)} x {_n(h)} mm arena: width and "
                            f"height must exceed 2 * (robot.radius + objects.min_gap) = "
                            f"{_n(need)} mm, got radius {_n(r)}")
        if self.objects.count:
            self._objects_fit()
        return self

    def crowding(self) -> float:
        """How crowded a layout is: the expected area of the bounding discs of the robot and of
        ``count`` random objects (uniform sizes and shapes, as the arena draws them), each grown
        by ``min_gap / 2``, over the arena area shrunk in each dimension by ``min_gap`` and 1.5
        largest bounding radii (large objects relative to the arena are harder to place).
        Deterministic: computed from the config alone."""
        oc = self.objects
        half = oc.min_gap / 2.0
        lo, hi = oc.size_min, oc.size_max
        mean_s, mean_s2 = (lo + hi) / 2.0, (lo * lo + lo * hi + hi * hi) / 3.0  # uniform sizes
        c = [BOUNDING_RADIUS[s] for s in oc.shapes]  # shapes drawn uniformly
        disc = sum(k * k * mean_s2 + 2.0 * k * half * mean_s + half * half for k in c) / len(c)
        area = math.pi * (oc.count * disc + (self.robot.radius + half) ** 2)
        r_max = hi * max(c)
        shrink = oc.min_gap + 1.5 * r_max
        free = (self.arena.width - shrink) * (self.arena.height - shrink)
        return area / free if free > 0 else math.inf

    def _objects_fit(self) -> None:
        oc = self.objects
        w, h = self.arena.width, self.arena.height
        r_max = oc.size_max * max(BOUNDING_RADIUS[s] for s in oc.shapes)
        need = 2.0 * (r_max + oc.min_gap)
        if min(w, h) <= need:
            raise key_error("objects.size_max",
                            f"an object of size {_n(oc.size_max)} mm does not fit the {_n(w)} x "
                            f"{_n(h)} mm arena: width and height must exceed 2 * (bounding radius "
                            f"{_n(round(r_max, 1))} + objects.min_gap) = {_n(round(need, 1))} mm")
        crowd = self.crowding()
        if crowd > MAX_CROWDING:
            raise key_error("objects.count",
                            f"{oc.count} objects of {_n(oc.size_min)}-{_n(oc.size_max)} mm "
                            f"(min_gap {_n(oc.min_gap)}) and the robot do not fit the {_n(w)} x "
                            f"{_n(h)} mm arena reliably: crowding {crowd:.3f}, at most "
                            f"{MAX_CROWDING:.3f} (fewer or smaller objects, a smaller min_gap or a "
                            f"larger arena)")


def load_world(path: Path | str) -> ForagingConfig:
    """Load a foraging world config (through the registry, so its checks apply)."""
    from afford.errors import ConfigError
    from afford.worlds import load_world_config

    cfg = load_world_config(path)
    if not isinstance(cfg, ForagingConfig):
        raise ConfigError(f"{path}: expected a foraging world config, got kind {cfg.kind!r}")
    return cfg
