"""The registry of world kinds, and loading a world config file.

A world config file names its kind (``kind: foraging``; a file without the key is a foraging
world). Built-in kinds are imported only when first asked for, so that ``import afford`` stays
light; other packages add kinds through the ``afford.worlds`` entry-point group (value: a
``module:attribute`` holding a :class:`~afford.worlds.base.WorldKind`) or, in-process, with
:func:`register`.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from afford.errors import ConfigError

#: Built-in kinds: name -> "module:attribute" of their WorldKind.
BUILTIN: dict[str, str] = {"foraging": "afford.worlds.foraging:KIND",
                           "minigrid": "afford.worlds.minigrid:KIND"}
DEFAULT_KIND = "foraging"
_registered: dict[str, Any] = {}


def register(kind: Any) -> None:
    """Add (or replace) a world kind in this process."""
    _registered[kind.name] = kind


def _entry_points() -> dict[str, str]:
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group="afford.worlds")}


def kinds() -> list[str]:
    """The names of every known world kind."""
    return sorted(set(BUILTIN) | set(_registered) | set(_entry_points()))


def get_kind(name: str) -> Any:
    """The :class:`~afford.worlds.base.WorldKind` called ``name`` (one-line error otherwise)."""
    if name in _registered:
        return _registered[name]
    target = BUILTIN.get(name) or _entry_points().get(name)
    if target is None:
        raise ConfigError(f"world kind {name!r} is not known; expected one of {kinds()}")
    module, _, attr = target.partition(":")
    kind = getattr(importlib.import_module(module), attr)
    _registered[name] = kind
    return kind


def kind_of(cfg: Any) -> Any:
    """The world kind of a loaded world config (its ``kind`` field)."""
    return get_kind(getattr(cfg, "kind", DEFAULT_KIND))


def validate_world_config(data: Any, source: str) -> Any:
    """Validate plain data as the config of the world kind it names."""
    from afford.config import validate

    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping of keys at the top level, "
                          f"got {type(data).__name__}")
    name = data.get("kind", DEFAULT_KIND)
    if not isinstance(name, str):
        raise ConfigError(f"{source}: key 'kind': expected a world kind name, got {name!r}")
    try:
        kind = get_kind(name)
    except ConfigError as e:
        raise ConfigError(f"{source}: key 'kind': {e}") from None
    if "episode" in data:
        raise ConfigError(f"{source}: key 'episode': episode rules are the task's now "
                          f"(max_actions, start_holding in a task file such as "
                          f"configs/tasks/forage-explore.yaml); remove the key")
    return validate(kind.config, data, source)


def load_world_config(path: Path | str) -> Any:
    """Load a world config YAML (``yaml.safe_load``) and validate it against its kind's model."""
    from afford.config import load_yaml

    return validate_world_config(load_yaml(path), str(path))


def make_world(cfg: Any) -> Any:
    """A running :class:`~afford.worlds.base.World` for a loaded world config."""
    return kind_of(cfg).make(cfg)


__all__ = ["BUILTIN", "get_kind", "kind_of", "kinds", "load_world_config", "make_world",
           "register", "validate_world_config"]
