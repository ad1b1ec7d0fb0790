"""Shared type aliases and the plain-data records that cross module boundaries.

Nothing here knows a particular world: a world's snapshot is any object with ``to_dict()``
(see :class:`afford.worlds.base.Snapshot`); :class:`Experience` carries two of them. Every record
is JSON-serialisable so that it can be logged to MCAP and read back by any tool.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

#: Outcome of a skill as reported by the skill itself.
Outcome = Literal["success", "failure"]
#: Output of a learned outcome condition (paper 2.2: triple-valued).
ConditionValue = Literal["success", "failure", "undetermined"]
#: Characters of the internal-state string for each condition value (docs/architecture.md).
CONDITION_CHARS: dict[str, str] = {"success": "1", "failure": "0", "undetermined": "u"}

JSONDict = dict[str, Any]
FloatArray = np.ndarray  # 1-D or 2-D float64 arrays
Rng = np.random.Generator
#: A world's decoder of logged snapshots (``Snapshot.to_dict`` inverted).
SnapshotDecoder = Callable[[JSONDict], Any]
#: What an evaluation episode saw in a state: one (skill, L) per time it left the state with
#: skill and came back L skills later with nothing gained, and one (skill, 0) per skill that came
#: back at once to the observation the episode is in now, unchanged (greedy.unchanged), sorted
#: (afford.policy.greedy).
Context = tuple[tuple[str, int], ...]
#: One greedy decision of an evaluation episode: (internal state, its Context, the action taken)
#: (afford.policy.greedy.GreedyPolicy).
GreedyChoice = tuple[str, Context, str]


@dataclass(frozen=True)
class Experience:
    """One execution of one skill (paper 3.1): source/destination snapshots, outcome, reward.

    ``src_state`` / ``dest_state`` are internal-state labels, filled in by train-policy runs.
    """

    episode: int
    step: int
    action: str
    outcome: str  # "success" | "failure"
    degree: float  # in [0, 1]
    reward: float
    src: Any  # the world's snapshot (has to_dict())
    dest: Any
    t_start: float
    t_end: float
    terminated: bool
    truncated: bool
    src_state: str | None = None
    dest_state: str | None = None

    def to_dict(self, snapshots: bool = True) -> JSONDict:
        """The JSON record; ``snapshots=False`` puts empty objects where ``src`` and ``dest``
        go (the log writer encodes each snapshot once and splices it in)."""
        return {
            "episode": self.episode, "step": self.step, "action": self.action,
            "outcome": self.outcome, "degree": self.degree, "reward": self.reward,
            "src": self.src.to_dict() if snapshots else {},
            "dest": self.dest.to_dict() if snapshots else {}, "t_start": self.t_start,
            "t_end": self.t_end, "terminated": self.terminated, "truncated": self.truncated,
            "src_state": self.src_state, "dest_state": self.dest_state,
        }

    @staticmethod
    def from_dict(d: JSONDict, snapshot: SnapshotDecoder) -> Experience:
        """Inverse of :meth:`to_dict`; ``snapshot`` is the world's snapshot decoder."""
        return Experience(
            episode=int(d["episode"]),
            step=int(d["step"]),
            action=str(d["action"]),
            outcome=str(d["outcome"]),
            degree=float(d["degree"]),
            reward=float(d["reward"]),
            src=snapshot(d["src"]),
            dest=snapshot(d["dest"]),
            t_start=float(d["t_start"]),
            t_end=float(d["t_end"]),
            terminated=bool(d["terminated"]),
            truncated=bool(d["truncated"]),
            src_state=d.get("src_state"),
            dest_state=d.get("dest_state"),
        )
