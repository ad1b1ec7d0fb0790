"""A world over Farama's Minigrid environments (``pip install 'afford[minigrid]'``).

Any Minigrid environment id (``MiniGrid-DoorKey-8x8-v0``, ``MiniGrid-Fetch-8x8-N3-v0``, ...)
with six closed-loop skills built from Minigrid's primitive actions — find, goto, pick, drop,
toggle, explore — that report their outcomes from what the agent observes. docs/minigrid.md describes
it; this module declares it to afford. It imports without minigrid installed (the config
validation and the running world ask for it).

Modules: :mod:`.config` (the YAML model), :mod:`.types` (symbols, snapshot), :mod:`.perception`
(the egocentric image, the map of seen cells), :mod:`.planning` (shortest paths),
:mod:`.skills` (the closed-loop skills), :mod:`.world` (the world interface), :mod:`.language`
(the feature language), :mod:`.representations` (symbolic:N, view), :mod:`.expert` (scripted
expert), :mod:`.drawing` (replay).
"""

from __future__ import annotations

from afford.worlds.base import WorldKind
from afford.worlds.minigrid.config import MinigridConfig
from afford.worlds.minigrid.drawing import DRAWING
from afford.worlds.minigrid.expert import expert_action
from afford.worlds.minigrid.language import LANGUAGE
from afford.worlds.minigrid.representations import REPRESENTATIONS
from afford.worlds.minigrid.types import (
    COLORS,
    OBJECT_TYPES,
    SKILLS,
    SNAPSHOT_SCHEMA,
    STATES,
    Snapshot,
)
from afford.worlds.minigrid.world import MinigridWorld


def default_task(cfg: MinigridConfig) -> str | None:
    """The shipped task of a Minigrid environment family (DoorKey, Fetch), None for others."""
    for family, task in (("-DoorKey-", "tasks/minigrid-doorkey"), ("-Fetch-", "tasks/minigrid-fetch")):
        if family in cfg.env:
            return task
    return None


KIND = WorldKind(
    name="minigrid",
    config=MinigridConfig,
    make=MinigridWorld,
    skills=SKILLS,
    language=LANGUAGE,
    snapshot_from_dict=Snapshot.from_dict,
    snapshot_schema=SNAPSHOT_SCHEMA,
    object_properties={"type": OBJECT_TYPES, "color": COLORS, "state": STATES},
    events=("picked", "dropped", "toggled"),
    world_reward=True,
    expert=expert_action,
    representations=REPRESENTATIONS,
    drawing=DRAWING,
    description="Farama Minigrid environments (find, goto, pick, drop, toggle, explore)",
    exploration_task="tasks/minigrid-explore",
    task=default_task,
)

__all__ = ["KIND", "MinigridConfig", "MinigridWorld"]
