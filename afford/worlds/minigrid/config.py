"""The Minigrid world's config model (``configs/world/minigrid-*.yaml``).

A world config names a Gymnasium environment id registered by the optional ``minigrid``
package (``pip install 'afford[minigrid]'``), keyword options passed to ``gymnasium.make``
(``size``, ``max_steps``, ``agent_view_size``, ``see_through_walls``, ...) and the skills'
settings. Validation builds the environment once, so an unknown id or a bad option is a
one-line config error before anything runs.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from afford.config import StrictModel, key_error

#: The optional dependency, as pip installs it.
EXTRA_HINT = "pip install 'afford[minigrid]' (or: pip install minigrid)"
#: Largest goto timeout (primitive steps); a 16x16 grid needs well under 100.
MAX_TIMEOUT = 10_000
#: Ranges of the integer options of gymnasium.make that Minigrid itself does not check (a
#: negative ``max_steps`` ran episodes truncated at every step, without a word).
OPTION_RANGES: dict[str, tuple[int, int]] = {
    "max_steps": (1, 100_000), "size": (3, 100), "width": (3, 100), "height": (3, 100),
    "agent_view_size": (3, 99), "numObjs": (1, 100), "num_dists": (0, 100),
}


class SkillsConfig(StrictModel):
    """Settings of the closed-loop skills (afford.worlds.minigrid.skills)."""

    find_turn: Literal["left", "right"] = Field(
        "left", description="find turns in place this way, one primitive turn at a time")
    goto_timeout: int = Field(
        40, ge=1, le=MAX_TIMEOUT,
        description="goto gives up after this many primitive steps; [1, 10000]")
    explore_timeout: int = Field(
        40, ge=1, le=MAX_TIMEOUT,
        description="explore gives up after this many primitive steps; [1, 10000]")


class MinigridConfig(StrictModel):
    """A world over one Minigrid environment."""

    kind: Literal["minigrid"] = "minigrid"
    name: str = "minigrid-doorkey"
    env: str = Field("MiniGrid-DoorKey-8x8-v0", min_length=1, max_length=200,
                     description="Gymnasium id of a Minigrid environment")
    options: dict[str, int | float | bool | str] = Field(
        default_factory=dict, description="keyword options of gymnasium.make(env, ...)")
    skills: SkillsConfig = Field(default_factory=SkillsConfig)

    @model_validator(mode="after")
    def _buildable(self) -> MinigridConfig:
        check_env(self.env, self.options)
        return self


class NotMinigridError(ValueError):
    """The id names a Gymnasium environment that is not a Minigrid one."""


def check_env(env_id: str, options: dict[str, Any]) -> None:
    """A one-line error naming the key (``env`` / ``options``) unless
    ``gymnasium.make(env_id, **options)`` builds a Minigrid environment."""
    try:
        make = import_minigrid()
    except ValueError as e:
        raise key_error("env", str(e)) from None
    import gymnasium

    if env_id not in gymnasium.registry:
        known = sorted(k for k in gymnasium.registry if k.startswith("MiniGrid-"))
        raise key_error("env", f"expected a registered Minigrid environment id such as "
                               f"{', '.join(known[:3])} ({len(known)} known), got {env_id!r}")
    if "render_mode" in options:
        raise key_error("options.render_mode", "the world never renders; remove the key")
    for name, (low, high) in OPTION_RANGES.items():
        v = options.get(name)
        if name in options and (isinstance(v, bool) or not isinstance(v, int)
                                or not low <= v <= high):
            raise key_error(f"options.{name}", f"expected an integer in [{low}, {high}], got "
                                               f"{v!r}")
    try:
        env = make(env_id, options)
    except NotMinigridError as e:
        raise key_error("env", f"{e}, got {env_id!r}") from None
    except Exception as e:  # noqa: BLE001 - any failure of the env's constructor
        msg = " ".join(f"{type(e).__name__}: {e}".split())
        raise key_error("options", f"{env_id} cannot be built with {options} ({msg})") from None
    env.close()


def import_minigrid() -> Any:
    """Import minigrid (registering its environments) and return ``make(env_id, options)``;
    ValueError naming the optional extra when it is not installed."""
    try:
        import gymnasium
        import minigrid  # noqa: F401 - registers the MiniGrid-* ids
        from minigrid.minigrid_env import MiniGridEnv
    except ImportError:
        raise ValueError(f"the minigrid world needs the optional package minigrid: "
                         f"{EXTRA_HINT}") from None

    def make(env_id: str, options: dict[str, Any]) -> Any:
        env = gymnasium.make(env_id, disable_env_checker=True, **options)
        if not isinstance(env.unwrapped, MiniGridEnv):
            env.close()
            raise NotMinigridError("expected a Minigrid environment "
                                   "(minigrid.minigrid_env.MiniGridEnv)")
        return env

    return make
