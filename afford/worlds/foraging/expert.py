"""Scripted expert policy: the sanity check of the world.

find until a small object is the closest visible one, goto it, pick it; drop what is held
first (so that it can also run in exploration episodes that start holding).
"""

from __future__ import annotations

from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.types import Snapshot


def expert_action(snap: Snapshot, cfg: ForagingConfig) -> str:
    if snap.holding:
        return "drop"
    x = snap.closest
    if x is None or x.size > cfg.gripper.max_size:
        return "find"
    if x.distance <= min(cfg.gripper.reach, cfg.actions.goto_stop_distance):
        return "pick"
    return "goto"
