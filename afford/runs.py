"""Run folders, seeds and run metadata: the helpers every stage shares.

A *run folder* holds one stage's outputs and the resolved ``config.yaml`` it ran with. Seeds are
never global: every stochastic part gets its own :class:`numpy.random.Generator` derived from
the run seed (``episode_rng`` for layouts, ``stream_rng`` for a named stream such as a policy).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from afford.errors import AffordError

#: Stream ids of the generators derived from a run seed (kept stable: changing one changes
#: every result of that stage).
POLICY_STREAM = 2**31 - 1  # the exploration policy of ``afford simulate``
LEARNER_STREAM = 7  # the learner of ``afford train-policy`` (exploration and split search)


def new_run_dir(prefix: str, root: Path | str = "runs") -> Path:
    """A fresh folder ``runs/<prefix>-<timestamp>[-k]`` (created)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    root = Path(root)
    for k in range(1000):
        d = root / (f"{prefix}-{stamp}" + (f"-{k}" if k else ""))
        if not d.exists():
            try:
                d.mkdir(parents=True)
            except OSError as e:
                raise AffordError(f"{d}: cannot create the run folder ({e.strerror})") from None
            return d
    raise AffordError(f"{root}: could not create a new run folder")


def episode_rng(seed: int, episode: int) -> np.random.Generator:
    """Independent generator per episode, so episode k's layout depends only on (seed, k)."""
    return np.random.default_rng([seed, episode])


def stream_rng(seed: int, stream: int) -> np.random.Generator:
    """The generator of one named stream of a run (see the ``*_STREAM`` constants)."""
    return np.random.default_rng([seed, stream])


def run_metadata(kind: str, seed: int, world: str, resolved_yaml: str,
                 **extra: str) -> dict[str, dict[str, str]]:
    """MCAP metadata records of a run: ``afford`` (versions, kind, seed, world) and ``config``."""
    from afford import __version__
    from afford.logs import SCHEMA_VERSION

    info: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "afford_version": __version__,
                            "kind": kind, "seed": str(seed), "world": world, **extra}
    return {"afford": {k: str(v) for k, v in info.items()}, "config": {"yaml": resolved_yaml}}
