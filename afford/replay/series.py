"""The scalar series of a replay (pure: no rerun).

Every series is stamped with both clocks (``experience`` and ``sim_time``, see
:mod:`afford.replay.timeline`):

- ``metrics/rewards/reward``: the reward of every replayed experience;
- ``metrics/rewards/episode_return``: the return of every replayed episode (the logged one,
  else the sum of its rewards), at its last experience;
- ``metrics/learning/{eval_return,eval_ci_low,eval_ci_high}``: the rows of
  ``learning_curve.csv``, whose ``experiences`` column counts experiences seen (row n is drawn
  at experience n - 1);
- ``metrics/states/states_visited``: distinct internal states seen so far (from the logged
  labels, else from the learning curve);
- ``metrics/states/splits``: splits of ``state_space.json`` made so far.

A series group (``rewards``, ``learning``, ``states``) is declared (name and colour, listed in
the time-series views) only when the run has that kind of data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from afford.logs import Log
from afford.types import JSONDict
from afford.worlds.drawing import Color

#: Scalar series: entity path -> (display name, colour).
SERIES: dict[str, tuple[str, Color]] = {
    "metrics/rewards/reward": ("reward", (255, 150, 40)),
    "metrics/rewards/episode_return": ("episode return", (90, 160, 255)),
    "metrics/learning/eval_return": ("evaluation return", (80, 200, 120)),
    "metrics/learning/eval_ci_low": ("95% CI low", (140, 140, 140)),
    "metrics/learning/eval_ci_high": ("95% CI high", (140, 140, 140)),
    "metrics/states/states_visited": ("distinct states visited", (90, 160, 255)),
    "metrics/states/splits": ("splits", (230, 40, 40)),
}


@dataclass
class Series:
    """A scalar series: values at experiences ``exp`` and sim times ``sim``."""

    name: str
    color: Color
    exp: np.ndarray  # int64
    sim: np.ndarray  # float64
    values: np.ndarray  # float64


def scalar_series(log: Log, sel: Sequence[int], sim_end: np.ndarray,
                  offsets: Mapping[int, float], returns: Sequence[tuple[int, float, float]],
                  state_space: JSONDict | None, curve_rows: Sequence[Mapping[str, float]]
                  ) -> tuple[list[str], dict[str, Series]]:
    """(declared series paths, series with data by path) of the replayed experiences ``sel``
    (sim times ``sim_end``; ``offsets``: sim-time offset of each episode; ``returns``: (last
    experience, sim time, return) of each replayed episode)."""
    exps = log.experiences
    has_labels = any(e.src_state is not None for e in exps)
    groups = {"rewards"} | ({"learning"} if curve_rows else set()) | (
        {"states"} if curve_rows or state_space is not None or has_labels else set())
    paths = [p for p in SERIES if p.split("/")[1] in groups]
    out: dict[str, Series] = {}

    def put(path: str, idx: Sequence[int] | np.ndarray, sim: Sequence[float] | np.ndarray,
            values: Sequence[float] | np.ndarray) -> None:
        if len(idx):
            name, color = SERIES[path]
            out[path] = Series(name, color, np.asarray(idx, dtype=np.int64),
                               np.asarray(sim, dtype=np.float64),
                               np.asarray(values, dtype=np.float64))

    exp_idx = np.asarray(sel, dtype=np.int64)
    put("metrics/rewards/reward", exp_idx, sim_end, [exps[i].reward for i in sel])
    put("metrics/rewards/episode_return", [r[0] for r in returns], [r[1] for r in returns],
        [r[2] for r in returns])

    # learning curve: its experiences column = number of experiences seen -> index n - 1
    n_all = len(exps)
    all_sim = np.array([offsets.get(e.episode, 0.0) + e.t_end for e in exps])

    def at(n: float) -> tuple[int, float]:
        i = int(min(max(n - 1, 0), max(n_all - 1, 0)))
        return i, float(all_sim[i]) if n_all else 0.0

    curve = [r for r in curve_rows if "experiences" in r]
    if curve:
        idx_sim = [at(r["experiences"]) for r in curve]
        ci = np.array([p[0] for p in idx_sim], dtype=np.int64)
        cs = np.array([p[1] for p in idx_sim])
        for col in ("eval_return", "eval_ci_low", "eval_ci_high"):
            m = [j for j, r in enumerate(curve) if col in r and math.isfinite(r[col])]
            if m:
                put(f"metrics/learning/{col}", ci[m], cs[m], [curve[j][col] for j in m])
    if has_labels:
        seen: set[str] = set()
        visited: list[int] = []
        for e in exps:
            for s in (e.src_state, e.dest_state):
                if s is not None:
                    seen.add(s)
            visited.append(len(seen))
        put("metrics/states/states_visited", exp_idx, sim_end,
            np.asarray(visited)[exp_idx] if len(sel) else [])
    elif curve and any("states_visited" in r for r in curve):
        m = [j for j, r in enumerate(curve) if "states_visited" in r]
        put("metrics/states/states_visited", [at(curve[j]["experiences"])[0] for j in m],
            [at(curve[j]["experiences"])[1] for j in m], [curve[j]["states_visited"] for j in m])
    if state_space is not None and sel:
        split_at = np.sort(np.array([int(s.get("experience", 0))
                                     for s in state_space.get("splits", [])], dtype=np.int64))
        put("metrics/states/splits", exp_idx, sim_end,
            np.searchsorted(split_at, exp_idx, side="right").astype(float))
    return paths, out
