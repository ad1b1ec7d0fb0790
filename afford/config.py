"""Typed config models, YAML loading and one-line validation errors.

Every config file in ``configs/`` mirrors one of the models here (or a model of a later stage
that derives from :class:`StrictModel`), and every key is commented in the YAML file.
Loading uses ``yaml.safe_load`` only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from afford.errors import ConfigError
from afford.types import COLORS, SHAPES

M = TypeVar("M", bound=BaseModel)

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors, values are validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)


def _describe(err: dict[str, Any]) -> str:
    key = ".".join(str(p) for p in err["loc"]) or "<top level>"
    typ = err["type"]
    if typ == "extra_forbidden":
        return f"unknown key '{key}'"
    if typ == "missing":
        return f"missing key '{key}'"
    msg = err["msg"]
    got = err.get("input")
    got_s = repr(got) if not isinstance(got, dict | list) else type(got).__name__
    if len(got_s) > 60:
        got_s = got_s[:57] + "..."
    return f"key '{key}': {msg[0].lower() + msg[1:]}, got {got_s}"


def validate(model: type[M], data: Any, source: str) -> M:
    """Validate ``data`` against ``model``; raise a one-line :class:`ConfigError` naming source and key."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of keys at the top level, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as e:
        errs = e.errors()
        first = _describe(errs[0])
        more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
        raise ConfigError(f"{source}: {first}{more}") from None


def load_yaml(path: Path | str) -> Any:
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: config file not found")
    if path.is_dir():
        raise ConfigError(f"{path}: expected a YAML file, got a directory")
    try:
        with path.open(encoding="utf-8") as f:
            return yaml.safe_load(f)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{path}: not valid YAML{where}: {problem}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text (UTF-8) YAML file") from None


def load_config(model: type[M], path: Path | str) -> M:
    """Load a YAML file with ``yaml.safe_load`` and validate it against ``model``."""
    return validate(model, load_yaml(path), str(path))


def dump_config(cfg: BaseModel) -> dict[str, Any]:
    """The resolved config as plain data (for ``config.yaml`` in run folders and MCAP metadata)."""
    return cfg.model_dump(mode="json")


# ---------------------------------------------------------------------------------------------
# World config (configs/world/*.yaml)
# ---------------------------------------------------------------------------------------------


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


class EpisodeConfig(StrictModel):
    max_actions: int = Field(30, ge=1, description="actions per episode before truncation")
    start_holding_prob: float = Field(0.2, ge=0, le=1)
    terminate_when_holding: bool = Field(False, description="end the episode when an object is held")


class WorldConfig(StrictModel):
    """A foraging world: arena, robot, sensors, grip limits, objects and episode rules."""

    name: str = "foraging"
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    arena: ArenaConfig = Field(default_factory=ArenaConfig)
    robot: RobotConfig = Field(default_factory=RobotConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    sonar: SonarConfig = Field(default_factory=SonarConfig)
    gripper: GripperConfig = Field(default_factory=GripperConfig)
    actions: ActionsConfig = Field(default_factory=ActionsConfig)
    objects: ObjectsConfig = Field(default_factory=ObjectsConfig)
    episode: EpisodeConfig = Field(default_factory=EpisodeConfig)


def load_world(path: Path | str) -> WorldConfig:
    return load_config(WorldConfig, path)
