"""The configs shipped with afford.

The checkout's top-level ``configs/`` folder (``world/``, ``tasks/``, ``experiments/``,
``conditions.yaml``) is installed as the package data ``afford._configs`` (see pyproject.toml),
so the same files are found in an editable install, a wheel and a site-packages copy. They are
read through :mod:`importlib.resources`; configs refer to each other by paths relative to the
referring file, which hold wherever the folder lives.

A config is named by its path inside that folder, with or without ``.yaml``:
``world/foraging``, ``tasks/forage.yaml``, ``conditions``. ``afford config list`` lists them.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from afford.errors import ConfigError

PACKAGE = "afford._configs"
SUFFIX = ".yaml"


@cache
def config_dir() -> Path:
    """The folder of the shipped configs (a real directory on disk)."""
    try:
        root = resources.files(PACKAGE)
    except ModuleNotFoundError:
        # An editable install (pip install -e .): setuptools' editable finder maps
        # afford._configs to the checkout's configs/ but cannot import a mapped sub-package
        # without __init__.py, so use the checkout's folder directly.
        checkout = _checkout_configs()
        if checkout is not None:
            return checkout
        raise ConfigError(f"the shipped configs ({PACKAGE}) are not installed: reinstall afford "
                          "(pip install -e . or the wheel)") from None
    if isinstance(root, Path):
        return root
    # A namespace package (no __init__.py) gives a MultiplexedPath; its children are real paths.
    for child in root.iterdir():
        return Path(str(child)).parent
    raise ConfigError(f"the shipped configs ({PACKAGE}) are empty: reinstall afford")


def _checkout_configs() -> Path | None:
    """``configs/`` of the source checkout this afford is imported from, if it is one."""
    top = Path(__file__).resolve().parent.parent
    d = top / "configs"
    return d if d.is_dir() and (top / "pyproject.toml").is_file() else None


def shipped_configs() -> list[str]:
    """Names of every shipped config, e.g. ``['conditions.yaml', 'experiments/paper.yaml', ...]``."""
    root = config_dir()
    return sorted(p.relative_to(root).as_posix() for p in root.rglob(f"*{SUFFIX}") if p.is_file())


def _key(name: str) -> str:
    key = str(name).strip().replace("\\", "/").lstrip("/")
    key = key.removeprefix("./").removeprefix("configs/")  # the checkout's folder name
    return key if key.endswith(SUFFIX) else key + SUFFIX


def is_shipped(name: str) -> bool:
    """Whether ``name`` names a shipped config."""
    return _key(name) in shipped_configs()


def config_path(name: str) -> Path:
    """The file of the shipped config ``name`` (``world/foraging`` or ``world/foraging.yaml``).

    Raises a one-line :class:`ConfigError` listing the available names when there is none.
    """
    key = _key(name)
    names = shipped_configs()
    if key not in names:
        raise ConfigError(f"no shipped config {name!r}: expected one of "
                          f"{[n.removesuffix(SUFFIX) for n in names]}")
    return config_dir() / key
