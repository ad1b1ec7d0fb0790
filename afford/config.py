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

M = TypeVar("M", bound=BaseModel)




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
