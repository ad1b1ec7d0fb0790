"""Config of the foraging world (``configs/world/*.yaml`` with ``kind: foraging``).

Units: millimetres, radians, seconds (docs/foraging.md). Episode rules (length, start holding,
termination) are not here: they belong to the task (``configs/tasks/*.yaml``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from afford.config import StrictModel
from afford.worlds.foraging.types import COLORS, SHAPES



class PhysicsConfig(StrictModel):
    """Simulation timing."""

    dt: float = Field(0.02, gt=0, le=0.1, description="physics time step, s")
    control_rate: float = Field(10.0, gt=0, le=200, description="controller rate, Hz")

    @model_validator(mode="after")
    def _rate_vs_dt(self) -> PhysicsConfig:
        if self.control_rate * self.dt > 1.0 + 1e-9:
            raise ValueError(
                f"control_rate * dt must be <= 1 (at least one physics step per control tick), "
                f"got {self.control_rate} * {self.dt}"
            )
        return self


class ArenaConfig(StrictModel):
    width: float = Field(3000.0, gt=0, description="mm")
    height: float = Field(3000.0, gt=0, description="mm")


class RobotConfig(StrictModel):
    radius: float = Field(150.0, gt=0)
    max_speed: float = Field(400.0, gt=0, description="mm/s")
    max_turn_rate: float = Field(1.5, gt=0, description="rad/s")


class CameraConfig(StrictModel):
    fov: float = Field(1.0472, gt=0, le=6.2832, description="full field of view, rad")
    range: float = Field(4000.0, gt=0, description="mm, measured from the robot centre to the object centre")
    noise_distance: float = Field(0.0, ge=0, description="std dev of distance noise, mm")
    noise_size: float = Field(0.0, ge=0, description="std dev of size noise, mm")
    noise_bearing: float = Field(0.0, ge=0, description="std dev of bearing noise, rad")


class SonarConfig(StrictModel):
    count: int = Field(8, ge=0, le=64)
    range: float = Field(3000.0, gt=0)


class GripperConfig(StrictModel):
    max_size: float = Field(250.0, gt=0, description="largest graspable object, mm")
    reach: float = Field(500.0, gt=0, description="largest graspable distance, mm")


class ActionsConfig(StrictModel):
    goto_stop_distance: float = Field(250.0, gt=0, description="goto stops within this distance, mm")
    find_timeout: float = Field(8.0, gt=0, description="s")
    goto_timeout: float = Field(15.0, gt=0, description="s")
    pick_duration: float = Field(1.0, gt=0, description="s")
    drop_duration: float = Field(1.0, gt=0, description="s")


class ObjectsConfig(StrictModel):
    count: int = Field(12, ge=0, le=200)
    size_min: float = Field(100.0, gt=0)
    size_max: float = Field(400.0, gt=0)
    colors: list[str] = Field(default_factory=lambda: list(COLORS[:4]), min_length=1)
    shapes: list[str] = Field(default_factory=lambda: list(SHAPES), min_length=1)
    min_gap: float = Field(100.0, ge=0, description="minimum free space between placed bodies, mm")

    @model_validator(mode="after")
    def _check(self) -> ObjectsConfig:
        if self.size_max < self.size_min:
            raise ValueError(f"size_max must be >= size_min, got {self.size_max} < {self.size_min}")
        for c in self.colors:
            if c not in COLORS:
                raise ValueError(f"colors: expected one of {list(COLORS)}, got {c!r}")
        for s in self.shapes:
            if s not in SHAPES:
                raise ValueError(f"shapes: expected one of {list(SHAPES)}, got {s!r}")
        return self


class WorldConfig(StrictModel):
    """A foraging world: arena, robot, sensors, grip limits and objects (episode rules: the task)."""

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


def load_world(path: Path | str) -> WorldConfig:
    """Load a foraging world config (through the registry, so its checks apply)."""
    from afford.errors import ConfigError
    from afford.worlds import load_world_config

    cfg = load_world_config(path)
    if not isinstance(cfg, WorldConfig):
        raise ConfigError(f"{path}: expected a foraging world config, got kind {cfg.kind!r}")
    return cfg
