"""Diagnostic: how much evidence the first split has, and the earliest it could be significant.

Run: python bench/split_evidence.py [--seeds N] [--experiences N] [--labelling 2000|5000]
                                   [--task forage|forage-red|forage-circle] [--action pick]

The conditions are learned exactly as ``afford experiment`` learns them
(:func:`afford.experiment.experiment_conditions`). For each seed the acquired representation is
trained on ``--task`` (default ``forage``; shipped config, test ``paper``), and every look of the
splitter's one-test search at a (state, action, value/reinforcement) candidate is recorded: experiences so far,
episodes begun, the candidate's experiences and units (one per episode and target object,
docs/splitting.md) and how many units are in the smaller block.

With k of n units in the smaller block (block shares 0/1), a threshold on one feature separates
the blocks perfectly in 2 of the C(n, k) equally likely relabellings, so no permutation test over
the features can give p below ``2 / C(n, k)``: the split needs ``C(n, k) >= 2 / alpha`` (200 at
alpha 0.01) whatever the coverage, e.g. 4 of 10 or 5 of 9 units. The table gives, per seed, the
first look at the later-split candidate where that holds ("possible"), the look that split, and
the number of episodes begun by then; the experiences are bounded below by the episodes the
agent needs to meet enough distinct objects of both kinds.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from afford.experiment import experiment_conditions, load_experiment
from afford.policy.splitter import Splitter
from afford.tasks import load_task
from afford.train_policy import run_train_policy
from afford.worlds import load_world_config

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "experiments" / "paper.yaml"
WORLD = ROOT / "configs" / "world" / "foraging.yaml"
TASKS = ROOT / "configs" / "tasks"


def _one(job: tuple[int, str, int, str]
         ) -> tuple[int, list[dict[str, Any]], list[tuple[int, str]]]:
    seed, conditions, n, task = job
    looks: list[dict[str, Any]] = []
    paper = Splitter._paper

    def spy(self: Splitter, idx: list[int], y: np.ndarray, provisional: bool = False
            ) -> Any:  # noqa: ANN401
        _xu, share, _count = self._units(idx, y)
        k1 = float(share.sum())
        agent = self.agent
        looks.append({"experience": len(agent.exps), "episodes": agent.exps[-1].episode + 1,
                      "state": agent.src_labels[idx[0]], "action": agent.exps[idx[0]].action,
                      "n": len(idx), "units": len(share),
                      "minority": int(round(min(k1, len(share) - k1)))})
        got = paper(self, idx, y, provisional)
        looks[-1]["split"] = got is not None
        return got

    Splitter._paper = spy  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as d:
            res = run_train_policy(load_world_config(WORLD), load_task(TASKS / f"{task}.yaml"),
                                   Path(d) / "r", representation="acquired", conditions=Path(conditions),
                                   experiences=n, seed=seed, progress=False,
                                   log_experiences=False)
    finally:
        Splitter._paper = paper  # type: ignore[method-assign]
    return seed, looks, [(s.experience, f"{s.state} by {s.action}") for s in res.splits]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--experiences", type=int, default=300)
    ap.add_argument("--labelling", type=int, default=2000, choices=(2000, 5000))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--task", default="forage", choices=("forage", "forage-red", "forage-circle"))
    ap.add_argument("--action", default=None,
                    help="the first split by this action (default: the first split)")
    args = ap.parse_args()
    alpha = load_task(TASKS / f"{args.task}.yaml").learning.split.alpha
    exp = load_experiment(PAPER)
    with tempfile.TemporaryDirectory() as tmp:
        conds = experiment_conditions(exp, Path(tmp), experiences=args.labelling)
        jobs = [(s, str(conds), args.experiences, args.task) for s in range(args.seeds)]
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            results = list(ex.map(_one, jobs))
    print(f"{args.task}, acquired, {args.labelling}-experience labelling, {args.seeds} seeds x "
          f"{args.experiences}; alpha {alpha}: a split needs C(units, minority) >= "
          f"{2 / alpha:.0f}")
    print(f"{'seed':>4} {'first split':>24} {'possible at':>11} {'split at':>8} "
          f"{'episodes':>8} {'units':>5} {'minority':>8}")
    possible, made, episodes = [], [], []
    for seed, looks, splits in results:
        splits = [x for x in splits if args.action is None or x[1].endswith(f" by {args.action}")]
        if not splits:
            print(f"{seed:>4} {'none':>24}")
            continue
        at, name = splits[0]
        state, action = name.split(" by ")
        mine = [x for x in looks if x["state"] == state and x["action"] == action
                and x["experience"] <= at]
        first = next((x for x in mine
                      if math.comb(x["units"], x["minority"]) >= 2 / alpha), None)
        hit = next((x for x in mine if x["split"]), mine[-1] if mine else None)
        if first is None or hit is None:
            print(f"{seed:>4} {name:>24} {'-':>11} {at:>8}")
            continue
        possible.append(first["experience"])
        made.append(at)
        episodes.append(hit["episodes"])
        print(f"{seed:>4} {name:>24} {first['experience']:>11} {at:>8} {hit['episodes']:>8} "
              f"{hit['units']:>5} {hit['minority']:>8}")
    if made:
        print(f"median: significance first possible at {np.median(possible):.0f} experiences, "
              f"split at {np.median(made):.0f}, after {np.median(episodes):.0f} episodes")


if __name__ == "__main__":
    main()
