"""Registration of the Gymnasium environment ``afford/Foraging-v0``, without importing the world.

``gymnasium.register`` takes the entry point as a string, so registering costs nothing until
``gymnasium.make("afford/Foraging-v0")`` imports :mod:`afford.envs`.

Gymnasium 1.x has no plugin entry points any more (the ``gymnasium.envs`` entry-point group of
gym 0.22 - gymnasium 0.29 was removed in 1.0), so ``import afford`` arranges the registration
itself: right away if gymnasium is already imported, otherwise as soon as it is (a one-shot
import hook). ``import afford`` therefore never imports gymnasium, and both orders work::

    import gymnasium, afford;  gymnasium.make("afford/Foraging-v0")
    import afford, gymnasium;  gymnasium.make("afford/Foraging-v0")

``gymnasium.make("afford:afford/Foraging-v0")`` also works without importing afford first.
"""

from __future__ import annotations

import sys
import warnings
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Any

ENV_ID = "afford/Foraging-v0"
ENTRY_POINT = "afford.envs:ForagingEnv"


def register_envs() -> None:
    """Register ``afford/Foraging-v0`` with Gymnasium (imports gymnasium, not the world)."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)


class _AfterGymnasiumImport:
    """A meta path finder that only wraps the loader of ``gymnasium``: once gymnasium's
    ``__init__`` has run, :func:`register_envs` is called. It removes itself on first use."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        _remove_hook()
        from importlib.util import find_spec

        spec = find_spec(fullname)  # the ordinary finders (this one is gone from sys.meta_path)
        loader = spec.loader if spec is not None else None
        exec_module = getattr(loader, "exec_module", None)
        if exec_module is None:
            return spec

        def exec_and_register(module: ModuleType) -> None:
            exec_module(module)
            try:
                register_envs()
            except Exception as e:  # never break `import gymnasium` because of afford
                warnings.warn(f"afford: could not register {ENV_ID} with gymnasium: {e}",
                              stacklevel=2)

        loader.exec_module = exec_and_register  # type: ignore[union-attr]
        return spec


def _remove_hook() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _AfterGymnasiumImport)]


def register_lazily() -> None:
    """Register now if gymnasium is imported, else as soon as it is imported (``import afford``)."""
    gym = sys.modules.get("gymnasium")
    if gym is not None:
        if hasattr(gym, "register"):  # not in the middle of gymnasium's own import
            register_envs()
        return
    if not any(isinstance(f, _AfterGymnasiumImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasiumImport())
