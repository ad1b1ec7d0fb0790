"""What a run's log shows the skills do, over the vocabulary's atoms.

:func:`read_rows` reads every experience of a RUN's log once into feature rows (source and
destination) with its position (episode, step), skill, outcome and reward; :class:`Observed`
counts, per skill and source atoms, the destination atoms seen and their rewards. The
determinization used for PDDL is :meth:`Observed.most_likely_change` (docs/planning.md).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afford.errors import AffordError
from afford.planning.symbols import Vocabulary
from afford.worlds.base import target_of


@dataclass
class Rows:
    """Every experience of a log as arrays (one row per experience, log order)."""

    episode: np.ndarray  # int
    step: np.ndarray  # int
    action: np.ndarray  # str
    outcome: np.ndarray  # str: success | failure
    reward: np.ndarray  # float
    X_src: np.ndarray  # feature rows of the source snapshots
    X_dest: np.ndarray
    target: list[Any]  # the source snapshot's target object id (None: none or not declared)

    @property
    def n(self) -> int:
        return int(self.episode.size)


def read_rows(log: Path, vocabulary: Vocabulary) -> Rows:
    """The experiences of ``log`` (strict reading: any damage is a one-line error)."""
    from afford.logs import TOPIC_EXPERIENCE, open_log

    featurize = vocabulary.conditions.language.featurize
    ep: list[int] = []
    st: list[int] = []
    act: list[str] = []
    out: list[str] = []
    rew: list[float] = []
    src: list[Any] = []
    dest: list[Any] = []
    target: list[Any] = []
    with open_log(log, topics=(TOPIC_EXPERIENCE,)) as reader:
        if reader.world != vocabulary.conditions.world:
            raise AffordError(f"{log}: a log of world {reader.world!r}, but its conditions "
                              f"are of world {vocabulary.conditions.world!r}")
        for e in reader.experiences():
            ep.append(e.episode)
            st.append(e.step)
            act.append(e.action)
            out.append(e.outcome)
            rew.append(e.reward)
            src.append(e.src)
            dest.append(e.dest)
            target.append(target_of(e.src))
    if not ep:
        raise AffordError(f"{log}: no experiences")
    dim = vocabulary.conditions.language.space.dim
    return Rows(np.array(ep, dtype=np.int64), np.array(st, dtype=np.int64),
                np.array(act, dtype=object), np.array(out, dtype=object),
                np.array(rew, dtype=np.float64),
                featurize(src).reshape(-1, dim), featurize(dest).reshape(-1, dim), target)


@dataclass
class Outcome:
    """One destination seen from one (skill, source atoms): how often, its reward sum."""

    count: int = 0
    reward: float = 0.0

    @property
    def mean_reward(self) -> float:
        return self.reward / self.count if self.count else 0.0


@dataclass
class Observed:
    """Counts of (skill, source atoms) -> destination atoms, and the episodes' start atoms."""

    skills: tuple[str, ...]
    table: dict[tuple[str, str], dict[str, Outcome]] = field(default_factory=dict)
    starts: Counter[str] = field(default_factory=Counter)
    n: int = 0

    @staticmethod
    def of(rows: Rows, vocabulary: Vocabulary) -> Observed:
        obs = Observed(tuple(vocabulary.conditions.skills))
        a_src = vocabulary.atoms_of_features(rows.X_src)
        a_dest = vocabulary.atoms_of_features(rows.X_dest)
        for i in range(rows.n):
            key = (str(rows.action[i]), a_src[i])
            o = obs.table.setdefault(key, {}).setdefault(a_dest[i], Outcome())
            o.count += 1
            o.reward += float(rows.reward[i])
            if int(rows.step[i]) == 0:
                obs.starts[a_src[i]] += 1
        obs.n = rows.n
        return obs

    def sources(self, skill: str) -> list[str]:
        return sorted(s for a, s in self.table if a == skill)

    def outcomes(self, skill: str, src: str) -> list[tuple[str, Outcome]]:
        """Destinations seen, most frequent first (ties: in atom-string order)."""
        return sorted(self.table.get((skill, src), {}).items(), key=lambda kv: (-kv[1].count, kv[0]))

    def count(self, skill: str, src: str) -> int:
        return sum(o.count for o in self.table.get((skill, src), {}).values())

    def most_likely_change(self, skill: str, src: str) -> tuple[str, Outcome] | None:
        """The most frequent destination that changes some symbol or was rewarded (None when
        every outcome seen left the state as it was, unrewarded)."""
        for dest, o in self.outcomes(skill, src):
            if dest != src or o.mean_reward > 0:
                return dest, o
        return None
