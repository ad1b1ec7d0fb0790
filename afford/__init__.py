"""afford: behaviorally grounded state representations for reinforcement learning agents.

Importing the package is light (no gymnasium, pymunk, numpy or pydantic). It registers the
Gymnasium environment ``afford/Foraging-v0`` right away if gymnasium is already imported, and
otherwise as soon as gymnasium is imported (see :mod:`afford.registration`).
"""

__version__ = "0.1.0"

from afford.registration import register_lazily as _register_lazily  # noqa: E402

_register_lazily()
