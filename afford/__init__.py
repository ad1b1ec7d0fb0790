"""afford: behaviorally grounded state representations for reinforcement learning agents.

Importing the package registers the Gymnasium environment ``afford/Foraging-v0``.
"""

__version__ = "0.1.0"

from afford.envs import register_envs as _register_envs  # noqa: E402

_register_envs()
