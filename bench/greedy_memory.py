"""Benchmark: the greedy policy's memory (``learning.greedy.memory``) on the same training runs.

Run: python bench/greedy_memory.py [--experiment configs/experiments/minigrid.yaml] [--task 0]
                                   [--seeds 16] [--first-seed 0] [--workers 2]
                                   [--labelling 10000] [--memories none,episode,loops]
                                   [--layouts 100]   (NAME@X sets greedy.near X: loops@0.1;
                                   NAME/counted sets greedy.unchanged false: loops/counted)
     python bench/greedy_memory.py --experiment configs/experiments/paper.yaml --labelling 2000
                                   --reference expert

Only the greedy policy that evaluation runs reads ``greedy.memory``: exploration, the model and the
splits, so the whole training run, are the same experience for experience whatever it is. So each
seed trains once (``afford train-policy`` in process, the task as shipped) and every evaluation
point evaluates the greedy policy once per memory on the task's fixed layouts; at the end, each is
evaluated again on ``--layouts`` layouts. Conditions are learned as ``afford experiment`` learns
them (the experiment's exploration and GA settings) from ``--labelling`` exploration experiences.

Prints per memory: the mean final success (share of evaluation episodes with a positive return)
and return on the task's layouts and on ``--layouts``; seeds at >= 90% success at the end; the
median first evaluation point at >= 90% success; the seeds that keep >= 90% of their best success
once they reach it, and of their best return (issue 21's no-collapse measure: the minimum
success after that point is printed per seed); each memory after the first against the first,
evaluation point by evaluation point (the same agent, so a memory that caused a dip shows below); with ``--reference expert`` also the first crossing and stays-above of 95% of the expert's
mean final return (the expert trained on the same seeds, each memory its own reference).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import afford.train_policy as tp
from afford.evaluate import Evaluator
from afford.experiment import experiment_conditions, load_experiment
from afford.metrics import keeps_best, median_all, reach
from afford.tasks import load_task
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent
# bench/minigrid.py would shadow the minigrid package (this folder is sys.path[0])
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]


def _task_with(task: Any, memory: str, episodes: int) -> Any:
    """The task with the greedy policy ``memory`` names, evaluated on ``episodes`` layouts."""
    t = task.model_copy(deep=True)
    spec, counted, _ = memory.partition("/counted")  # "loops/counted": greedy.unchanged false
    name, _, near = spec.partition("@")  # "loops@0.1": greedy.near 0.1
    t.learning.greedy.memory = name  # type: ignore[assignment]
    t.learning.greedy.unchanged = not counted
    if near:
        t.learning.greedy.near = float(near)
    t.evaluation.episodes = episodes
    return t


def _evaluate(ev: Evaluator, agent: Any) -> tuple[float, float]:
    """(success share, mean discounted return) of the greedy policy: afford's own evaluator
    (its cache re-simulates only the episodes whose choices changed since the last call)."""
    mean, _lo, _hi = ev.evaluate(agent)
    episodes = ev.task.evaluation.episodes
    return sum(ev.cache[i].discounted_return > 0 for i in range(episodes)) / episodes, mean


Job = tuple[str, int, str, "str | None", list[str], int, int]


def _one(job: Job) -> dict[str, Any]:
    """One training run (experiment, task index, representation, conditions, memories, final
    layouts, seed) and every memory's evaluations along it."""
    experiment, task_index, rep, cond, memories, layouts, seed = job
    cfg = load_experiment(Path(experiment))
    world = load_world_config(cfg.world)
    task = load_task(cfg.tasks[task_index], kind_of(world))
    rec: dict[str, Any] = {"seed": seed, "rep": rep, "n": [],
                           **{m: [] for m in memories}, **{"ret_" + m: [] for m in memories}}
    held: dict[str, Any] = {}
    evaluators: dict[str, Evaluator] = {}  # per memory, kept along the run

    class _Every(Evaluator):  # the shipped evaluation, and each memory's beside it
        def evaluate(self, agent: Any) -> tuple[float, float, float]:
            out = super().evaluate(agent)
            held["world"], held["agent"] = self.world, agent
            rec["n"].append(len(agent.exps))
            for m in memories:
                if m not in evaluators:
                    evaluators[m] = Evaluator(self.world, _task_with(
                        self.task, m, self.task.evaluation.episodes))
                s, r = _evaluate(evaluators[m], agent)
                rec[m].append(s)
                rec["ret_" + m].append(r)
            return out

    t0 = time.perf_counter()
    saved, tp.Evaluator = tp.Evaluator, _Every
    try:
        with tempfile.TemporaryDirectory() as d:
            tp.run_train_policy(world, task, Path(d) / "r", rep, Path(cond) if cond else None,
                                seed=seed, progress=False, log_experiences=False)
    finally:
        tp.Evaluator = saved
    for m in memories:
        rec["final_" + m] = _evaluate(Evaluator(held["world"], _task_with(task, m, layouts)),
                                      held["agent"])
    rec["seconds"] = time.perf_counter() - t0
    return rec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", type=Path, default=ROOT / "configs/experiments/minigrid.yaml")
    ap.add_argument("--task", type=int, default=0, help="index into the experiment's tasks")
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--labelling", type=int, default=None,
                    help="exploration experiences of the conditions (default: the experiment's)")
    ap.add_argument("--memories", default="none,episode,loops",
                    help="greedy.memory values, comma-separated; NAME@X also sets greedy.near X, "
                         "NAME/counted greedy.unchanged false")
    ap.add_argument("--layouts", type=int, default=100)
    ap.add_argument("--json", type=Path, default=None,
                    help="also write every run's evaluation curves to this file")
    ap.add_argument("--reference", default=None, help="a representation trained beside "
                    "acquired whose mean final return is the 95%% target (e.g. expert)")
    args = ap.parse_args()
    memories = args.memories.split(",")
    cfg = load_experiment(args.experiment)
    n_log = args.labelling or cfg.exploration.experiences
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        cond = str(experiment_conditions(cfg, Path(tmp), n_log))
        reps = ["acquired"] + ([args.reference] if args.reference else [])
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        jobs = [(str(args.experiment), args.task, rep, cond if rep == "acquired" else None,
                 memories, args.layouts, s) for s in seeds for rep in reps]
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            results = list(ex.map(_one, jobs))
    wall = time.perf_counter() - t0
    if args.json:
        args.json.write_text(json.dumps(results))
    acq = [r for r in results if r["rep"] == "acquired"]
    print(f"{cfg.name} task {args.task}, conditions from {n_log} exploration experiences, "
          f"{len(acq)} seeds, {args.layouts} final layouts, wall {wall:.0f} s")
    for m in memories:
        fin = [r[m][-1] for r in acq]
        fin_l = [r["final_" + m][0] for r in acq]
        ret_l = [r["final_" + m][1] for r in acq]
        keeps = [keeps_best(r[m]) for r in acq]
        keeps_ret = [keeps_best(r["ret_" + m]) for r in acq]
        first = [next((n for n, x in zip(r["n"], r[m], strict=True) if x >= 0.9), None)
                 for r in acq]
        print(f"memory {m:<8} success {np.mean(fin):.3f} (task layouts), {np.mean(fin_l):.3f} "
              f"({args.layouts}); return {np.mean(ret_l):.3f}; seeds >= 90% at the end "
              f"{sum(x >= 0.9 for x in fin_l)}/{len(acq)} ({args.layouts}); first >= 90% median "
              f"{median_all(first, max(acq[0]['n']) + 1):.0f} ({sum(x is not None for x in first)}"
              f" got there); keep >= 90% of best success {sum(k for k, _ in keeps)}/{len(acq)},"
              f" of best return {sum(k for k, _ in keeps_ret)}/{len(acq)}")
        print(f"  per seed final ({args.layouts}): " + " ".join(f"{x:.2f}" for x in fin_l))
        print("  per seed min after 90% of best: " + " ".join(f"{lo:.2f}" for _, lo in keeps))
        if m != memories[0]:  # paired, point by point, on the same training runs
            diff = [(y - x, r["seed"], n) for r in acq
                    for n, x, y in zip(r["n"], r[memories[0]], r[m], strict=True)]
            below = [d for d in diff if d[0] < -1e-9]
            worst = min(below, default=None)
            print(f"  against {memories[0]} at the same evaluation points: below at "
                  f"{len(below)}, above at {sum(d[0] > 1e-9 for d in diff)}, equal at "
                  f"{sum(abs(d[0]) <= 1e-9 for d in diff)}" + (
                      f" (largest drop {worst[0]:.2f}: seed {worst[1]} at {worst[2]})"
                      if worst else ""))
        if args.reference:
            ref = float(np.mean([r["ret_" + m][-1] for r in results
                                 if r["rep"] == args.reference]))
            rs = [reach(r["n"], r["ret_" + m], ref) for r in acq]
            never = max(acq[0]["n"]) + 10
            print(f"  {args.reference} final return {ref:.3f}: acquired first crossing of 95% "
                  f"median {median_all([x.first_crossing for x in rs], never):.0f}, stays above "
                  f"{median_all([x.stays_above for x in rs], never):.0f}; final return "
                  f"{np.mean([r['ret_' + m][-1] for r in acq]):.3f}")


if __name__ == "__main__":
    main()
