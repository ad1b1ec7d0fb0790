"""The generators of a run, derived from its seed: one per episode layout, one per named stream.

Pure (numpy only), so the library (the evaluation) and the stages share it.
"""

from __future__ import annotations

import numpy as np

#: Stream ids of the generators derived from a run seed (kept stable: changing one changes
#: every result of that stage).
POLICY_STREAM = 2**31 - 1  # the exploration policy of ``afford simulate``
LEARNER_STREAM = 7  # the learner of ``afford train-policy`` (exploration and split search)


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """Independent generator per episode, so episode k's layout depends only on (seed, k)."""
    return np.random.default_rng([seed, episode])


def stream_rng(seed: int, stream: int) -> np.random.Generator:
    """The generator of one named stream of a run (see the ``*_STREAM`` constants)."""
    return np.random.default_rng([seed, stream])
