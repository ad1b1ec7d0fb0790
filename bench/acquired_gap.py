"""Diagnostic: why acquired can sit at ~92% of expert after the size split has been found.

Run: python bench/acquired_gap.py [--conditions FILE | --labelling 2000|5000] [--seeds 0,1,...]
                                  [--experiences N]

The conditions are learned exactly as ``afford experiment`` learns them
(:func:`afford.experiment.experiment_conditions` on ``configs/experiments/paper.yaml``; from a
2000- or a 5000-experience exploration log), unless ``--conditions`` names a file.

For each seed, trains the acquired representation on ``forage`` (shipped config), then, for the
state that was split by ``goto`` on size, evaluates the learned greedy policy twice on the
evaluation layouts: with the large child's action as learned, and with it forced to ``find``
(what the expert representation does in ``large_visible``). It prints the model's Q values of
``find`` and ``goto`` in the large child next to the two evaluation returns. When the model says
the two are equal but ``find`` evaluates higher, the gap is the world's ``find`` dynamics, not the
split: ``find`` sweeps the objects around the robot in angular order (successive finds do not
repeat an object), which a Markov model over internal states cannot represent.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from afford.evaluate import Evaluator
from afford.experiment import experiment_conditions, load_experiment
from afford.tasks import load_task
from afford.train_policy import run_train_policy
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--conditions", type=Path, default=None,
                    help="conditions.yaml (default: learned as afford experiment does)")
    ap.add_argument("--labelling", type=int, default=2000,
                    help="exploration log size of the learned conditions (2000: goto.ind = "
                         "distance(x) <= 281.6; 5000: visible(x))")
    ap.add_argument("--seeds", default="0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15")
    ap.add_argument("--experiences", type=int, default=150)
    args = ap.parse_args()
    if args.conditions is not None and not args.conditions.is_file():
        raise SystemExit(f"--conditions: {args.conditions} not found")
    tmp = tempfile.TemporaryDirectory()
    cfg = load_experiment(ROOT / "configs" / "experiments" / "paper.yaml")
    cond = args.conditions or experiment_conditions(cfg, Path(tmp.name), args.labelling)
    world = load_world_config(cfg.world)
    task = load_task(cfg.tasks[0])
    kind = kind_of(world)
    skills = kind.skills
    print("seed  split@  child   model Q(find)  Q(goto)   eval learned  eval find")
    for seed in [int(s) for s in args.seeds.split(",")]:
        with tempfile.TemporaryDirectory() as d:
            res = run_train_policy(world, task, Path(d), "acquired", cond, args.experiences, seed,
                                   progress=False, log_experiences=False)
        agent = res.agent
        assert agent is not None
        split = next((r for r in res.splits if r.action == "goto" and "size" in r.rule), None)
        if split is None:
            print(f"{seed:>4}  no size split by goto in {args.experiences} experiences")
            continue
        # the child whose goto leads to a large object: the lower-valued one after the split
        kids = [c for c in split.children if c in agent.Q]
        if len(kids) < 2:
            print(f"{seed:>4}  {split.experience:>6}  a child of {split.state} was split again")
            continue
        large = min(kids, key=lambda c: float(np.max(agent.Q[c])))
        q = agent.Q[large]
        learned = Evaluator(kind.make(world), task).evaluate(agent)[0]
        forced = dict(agent.Q)
        row = np.zeros(len(skills))
        row[skills.index("find")] = 1.0
        forced[large] = row
        agent.Q = forced
        with_find = Evaluator(kind.make(world), task).evaluate(agent)[0]
        print(f"{seed:>4}  {split.experience:>6}  {large:<12} {q[skills.index('find')]:>8.3f}"
              f"  {q[skills.index('goto')]:>8.3f}   {learned:>10.3f}  {with_find:>9.3f}")


if __name__ == "__main__":
    main()
