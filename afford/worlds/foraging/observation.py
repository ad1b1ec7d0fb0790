"""The foraging world's Gymnasium observation: a float32 vector encoding one snapshot.

pose (x, y scaled by the arena, cos theta, sin theta), sonar ranges (scaled by the sonar range),
holding flag, held size (m), held colour one-hot, held shape one-hot, closest-object visible
flag, size (m), distance (m), bearing (/pi), colour one-hot, shape one-hot, and the number of
visible objects. Absent values are 0.
"""

from __future__ import annotations

import math

import numpy as np

from afford.worlds.base import Observation
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.types import COLORS, SHAPES, Snapshot


def encode(snap: Snapshot, cfg: ForagingConfig) -> np.ndarray:
    nc, ns = len(COLORS), len(SHAPES)
    v: list[float] = [snap.pose.x / cfg.arena.width, snap.pose.y / cfg.arena.height,
                      math.cos(snap.pose.theta), math.sin(snap.pose.theta)]
    v += [s / cfg.sonar.range for s in snap.sonar]
    held = [0.0] * (2 + nc + ns)
    if snap.held is not None:
        held[0] = 1.0
        held[1] = snap.held.size / 1000.0
        held[2 + COLORS.index(snap.held.color)] = 1.0
        held[2 + nc + SHAPES.index(snap.held.shape)] = 1.0
    v += held
    x = [0.0] * (4 + nc + ns)
    c = snap.closest
    if c is not None:
        x[0] = 1.0
        x[1] = c.size / 1000.0
        x[2] = c.distance / 1000.0
        x[3] = c.bearing / math.pi
        x[4 + COLORS.index(c.color)] = 1.0
        x[4 + nc + SHAPES.index(c.shape)] = 1.0
    v += x
    v.append(float(len(snap.visible)))
    return np.asarray(v, dtype=np.float32)


def size(cfg: ForagingConfig) -> int:
    return 4 + cfg.sonar.count + (2 + len(COLORS) + len(SHAPES)) + (4 + len(COLORS) + len(SHAPES)) + 1


def high(cfg: ForagingConfig) -> float:
    diag = math.hypot(cfg.arena.width, cfg.arena.height)
    return max(10.0, diag / 1000.0, float(cfg.objects.count + 1))


OBSERVATION = Observation(size=size, high=high, encode=encode)
