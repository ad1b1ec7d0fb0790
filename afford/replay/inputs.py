"""What replay reads: a run folder's log, its world, state space and learning curve.

:func:`load_run` reads ``RUN/experiences.mcap`` (or a bare log file) and, next to it, the
optional ``state_space.json`` and ``learning_curve.csv`` of a train-policy run. The world is
looked up in the registry (:func:`afford.worlds.get_kind`) under the name in the log's ``afford``
metadata record (key ``world``; logs written before worlds had names are ``foraging``), and the
``world`` section of the resolved config the run logged is validated with the world's own config
model, so every value the recording needs (arena, robot, camera) comes with the model's defaults.
Keys of old logs that the model no longer has (moved elsewhere by a refactor) are dropped first;
a section that still does not validate is replaced by the model's defaults, with a warning.

Also here: the output path (:func:`default_out`) and the ``--episodes`` option
(:func:`parse_episodes`).
"""

from __future__ import annotations

import csv
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afford.errors import AffordError, ConfigError
from afford.logs import Log, read_log, resolve_log_path
from afford.types import JSONDict
from afford.worlds.drawing import Drawing


@dataclass(frozen=True)
class ReplayWorld:
    """The world of a run, as replay needs it: validated config, drawing and skill order."""

    name: str
    config: Any  # the world kind's config model, validated
    drawing: Drawing | None
    skills: tuple[str, ...]


@dataclass
class RunInputs:
    """Everything replay reads from a run folder."""

    log: Log
    run_dir: Path
    world: ReplayWorld
    config: JSONDict = field(default_factory=dict)  # the resolved config, as logged
    state_space: JSONDict | None = None
    curve: list[dict[str, float]] = field(default_factory=list)


def world_section(config: JSONDict | None) -> JSONDict:
    """The ``world`` section of a resolved run config (very old logs: the config itself)."""
    cfg = config or {}
    w = cfg.get("world")
    return w if isinstance(w, dict) else cfg


def validate_world(model: Any, data: JSONDict, source: str) -> Any:
    """``data`` validated with ``model`` (unknown top-level keys dropped; defaults on failure)."""
    from afford.config import validate

    fields = getattr(model, "model_fields", None)
    known = {k: v for k, v in data.items() if fields is None or k in fields}
    try:
        return validate(model, known, source)
    except ConfigError as e:
        warnings.warn(f"{e}; drawing the world with the config's defaults", stacklevel=2)
        return model()


def resolve_world(log: Log, config: JSONDict | None = None) -> ReplayWorld:
    """The registered world kind of ``log`` with its validated config."""
    from afford.worlds import get_kind

    kind = get_kind(log.world)
    cfg = validate_world(kind.config, world_section(config if config is not None else log.config),
                         f"{log.path}: world config")
    return ReplayWorld(name=kind.name, config=cfg, drawing=kind.drawing,
                       skills=tuple(kind.skills))


def load_run(run: Path | str) -> RunInputs:
    """Read a run folder (or a bare log) and its train-policy outputs, if any."""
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
    return RunInputs(log=log, run_dir=run_dir, world=resolve_world(log, cfg), config=cfg,
                     state_space=ss, curve=curve)


def default_out(run: Path | str) -> Path:
    """``RUN/replay.rrd`` for a run folder; ``NAME.rrd`` next to a bare log."""
    p = Path(run)
    if p.is_dir():
        return p / "replay.rrd"
    return p.with_name("replay.rrd") if p.name == "experiences.mcap" else p.with_suffix(".rrd")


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
