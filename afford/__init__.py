"""afford: behaviorally grounded state representations for reinforcement learning agents.

Importing the package is light (no gymnasium, pymunk, numpy or pydantic). It registers the
Gymnasium environment ``afford/Foraging-v0`` right away if gymnasium is already imported, and
otherwise as soon as gymnasium is imported (see :mod:`afford.registration`).
"""

__version__ = "0.1.0"

from afford.registration import register_lazily as _register_lazily  # noqa: E402

_register_lazily()


def __getattr__(name: str) -> object:
    """``afford.check_world`` (:func:`afford.worlds.check.check_world`), imported when used."""
    if name == "check_world":
        from afford.worlds.check import check_world

        return check_world
    raise AttributeError(f"module 'afford' has no attribute {name!r}")
