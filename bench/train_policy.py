"""Benchmark: cost of online task learning, and experiences needed per representation.

Run: python bench/train_policy.py [--quick] [--seeds N] [--workers W]

(a) Learning cost. For the acquired representation at 100 / 1,000 / 10,000 experiences
    (``--quick`` skips 10,000), the per-experience cost of learning (labelling, acting, model
    update, planning, split search; TrainResult.seconds_learn) as a ratio to the per-experience
    simulation cost (TrainResult.seconds_sim). Evaluation is pushed out of the way
    (evaluation.every = 100,000: train-policy evaluates only at 0 and at the end). The learning
    time is also broken down by wrapping Agent and Splitter methods (exclusive times: planning
    inside a split's relabelling counts as split search). Target: learning <= 10% of simulation
    at 1,000.

(b) Sample efficiency. Over N seeds (default 10), 300 experiences per run, evaluation every
    10 experiences: the experiences needed until the evaluation return first reaches 95% of the
    expert representation's final return (mean over seeds), per representation (acquired,
    expert, discretized:1/10/50/100). Runs that never reach it count as "not reached"; the
    table gives the median over seeds that reached it and how many did.

The acquired runs need learned conditions: made here from 2,000 random-policy experiences on
configs/world/foraging.yaml under configs/tasks/forage-explore.yaml (afford simulate defaults), with
configs/conditions.yaml (afford learn-conditions defaults).
"""

from __future__ import annotations

import argparse
import functools
import os
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from afford.learn_conditions import load_ga_config, run_learn_conditions
from afford.metrics import first_crossing
from afford.policy.agent import Agent
from afford.policy.splitter import Splitter
from afford.simulate import run_simulate
from afford.stats import mean_ci
from afford.tasks import TaskConfig, load_task
from afford.train_policy import run_train_policy
from afford.worlds import load_world_config

ROOT = Path(__file__).resolve().parent.parent
WORLD = ROOT / "configs" / "world" / "foraging.yaml"
EXPLORE = ROOT / "configs" / "tasks" / "forage-explore.yaml"
TASK = ROOT / "configs" / "tasks" / "forage.yaml"
REPRESENTATIONS = ("acquired", "expert", "discretized:1", "discretized:10", "discretized:50",
                   "discretized:100")


def make_conditions(d: Path) -> Path:
    t0 = time.perf_counter()
    world = load_world_config(WORLD)
    run_simulate(world, load_task(EXPLORE), d / "sim", experiences=2000, seed=12345,
                 progress=False)
    cfg = load_ga_config(ROOT / "configs" / "conditions.yaml")
    out = run_learn_conditions(cfg, [d / "sim"], d / "conditions.yaml")
    print(f"conditions: 2000 random experiences + learn-conditions in "
          f"{time.perf_counter() - t0:.1f} s -> {out}")
    return out


# -- (a) learning cost -----------------------------------------------------------------------
class Timers:
    """Exclusive wall time per wrapped method (nested calls are charged to the outermost)."""

    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        self.depth = 0

    def wrap(self, name: str, fn):  # noqa: ANN001, ANN201
        @functools.wraps(fn)
        def inner(*a, **k):  # noqa: ANN002, ANN003, ANN202
            if self.depth:
                return fn(*a, **k)
            self.depth += 1
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[name] += time.perf_counter() - t0
                self.depth -= 1
        return inner


#: (class, method) -> column of the breakdown
TIMED = {(Agent, "add"): "model update", (Agent, "plan"): "planning",
         (Splitter, "update"): "split search",
         (Agent, "label"): "labelling", (Agent, "act"): "acting"}


def cost_run(world, task: TaskConfig, conditions: Path, n: int, d: Path) -> tuple:  # noqa: ANN001
    timers = Timers()
    saved = {(cls, m): getattr(cls, m) for cls, m in TIMED}
    try:
        for (cls, m), fn in saved.items():
            setattr(cls, m, timers.wrap(TIMED[(cls, m)], fn))
        res = run_train_policy(world, task, d, representation="acquired", conditions=conditions,
                               experiences=n, seed=0, progress=False, log_experiences=False)
    finally:
        for (cls, m), fn in saved.items():
            setattr(cls, m, fn)
    # label() is also called by the evaluator; charge only the learning share of it
    return res, dict(timers.t)


def bench_cost(conditions: Path, sizes: list[int]) -> None:
    world = load_world_config(WORLD)
    task = load_task(TASK).model_copy(deep=True)
    task.evaluation.every = 100_000  # the maximum: evaluate only at 0 and at the end
    task.evaluation.episodes = 5
    print("\n(a) learning cost per experience, acquired representation "
          "(evaluation only at 0 and at the end)")
    hdr = (f"{'experiences':>11} {'sim ms/exp':>10} {'learn ms/exp':>12} {'learn/sim':>9} "
           f"{'-label':>7} {'update':>7} {'plan':>7} {'split':>7} {'label':>7} {'act':>7} "
           f"{'splits':>6} {'states':>6}")
    print(hdr)
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            t0 = time.perf_counter()
            res, t = cost_run(world, task, conditions, n, Path(tmp) / f"c{n}")
            wall = time.perf_counter() - t0
            sim, learn = res.seconds_sim / n * 1e3, res.seconds_learn / n * 1e3

            def ms(k: str, t: dict[str, float] = t, n: int = n) -> str:
                return f"{t.get(k, 0.0) / n * 1e3:7.3f}"

            rest = learn - t.get("labelling", 0.0) / n * 1e3
            print(f"{n:>11} {sim:>10.3f} {learn:>12.3f} {learn / sim:>9.1%} {rest / sim:>7.1%} "
                  f"{ms('model update')} "
                  f"{ms('planning')} {ms('split search')} {ms('labelling')} {ms('acting')} "
                  f"{len(res.splits):>6} {res.curve[-1].states_visited:>6}   (wall {wall:.1f} s)")
    print("columns update..act: ms per experience inside Agent.add / Agent.plan / "
          "Splitter.update / Agent.label (incl. the evaluator's calls) / "
          "Agent.act; -label = (learn - label) / sim; target learn/sim <= 10% at 1,000")


# -- (b) sample efficiency -------------------------------------------------------------------
def _one(args: tuple[str, int, str, int]) -> tuple[str, int, list[tuple[int, float]], int, float]:
    rep, seed, conditions, n = args
    world = load_world_config(WORLD)
    task = load_task(TASK)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        res = run_train_policy(world, task, Path(d) / "r", representation=rep,
                               conditions=Path(conditions), experiences=n, seed=seed,
                               progress=False, log_experiences=False)
    curve = [(c.experiences, c.eval_return) for c in res.curve]
    return rep, seed, curve, len(res.splits), time.perf_counter() - t0


def bench_efficiency(conditions: Path, seeds: int, workers: int, n: int = 300) -> None:
    jobs = [(rep, s, str(conditions), n) for rep in REPRESENTATIONS for s in range(seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as ex:
        results = list(ex.map(_one, jobs))
    wall = time.perf_counter() - t0
    curves: dict[str, list[list[tuple[int, float]]]] = defaultdict(list)
    splits: dict[str, list[int]] = defaultdict(list)
    secs: dict[str, list[float]] = defaultdict(list)
    for rep, _seed, curve, k, s in results:
        curves[rep].append(curve)
        splits[rep].append(k)
        secs[rep].append(s)
    expert_final = float(np.mean([c[-1][1] for c in curves["expert"]]))
    target = 0.95 * expert_final
    print(f"\n(b) experiences to reach 95% of the expert's final return "
          f"({seeds} seeds x {n} experiences, evaluation every 10 on 30 fixed episodes; "
          f"expert final return {expert_final:.3f} -> target {target:.3f}; wall {wall:.0f} s)")
    print(f"{'representation':<16} {'reached':>8} {'median':>7} {'mean':>7} {'min':>5} {'max':>5} "
          f"{'final return (95% CI)':>24} {'splits':>6} {'s/run':>6}")
    for rep in REPRESENTATIONS:
        need = []
        for curve in curves[rep]:
            hit = first_crossing([e for e, _ in curve], [r for _, r in curve], target)
            if hit is not None:
                need.append(hit)
        fm, flo, fhi = mean_ci([c[-1][1] for c in curves[rep]])
        k = len(curves[rep])
        med = f"{np.median(need):7.0f}" if need else f"{'-':>7}"
        mean = f"{np.mean(need):7.1f}" if need else f"{'-':>7}"
        lo = f"{min(need):5d}" if need else f"{'-':>5}"
        hi = f"{max(need):5d}" if need else f"{'-':>5}"
        print(f"{rep:<16} {len(need):>4}/{k:<3} {med} {mean} {lo} {hi} "
              f"{fm:>6.3f} ({flo:.3f}..{fhi:.3f}) {np.mean(splits[rep]):>6.1f} "
              f"{np.mean(secs[rep]):>6.1f}")
    print("median/mean/min/max over the seeds that reached the target; final return: mean over "
          "all seeds with its 95% Student t interval (afford.stats); splits = mean splits per run")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="skip the 10,000-experience cost run")
    ap.add_argument("--seeds", type=int, default=10, help="seeds per representation in (b)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--skip-cost", action="store_true", help="only run (b)")
    ap.add_argument("--skip-efficiency", action="store_true", help="only run (a)")
    ap.add_argument("--sizes", type=int, nargs="+", help="experiences of the cost runs in (a)")
    ap.add_argument("--conditions", type=Path,
                    help="reuse this conditions.yaml instead of learning one (faster)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        conditions = args.conditions or make_conditions(Path(d))
        if not args.skip_cost:
            sizes = args.sizes or ([100, 1000] if args.quick else [100, 1000, 10000])
            bench_cost(conditions, sizes)
        if not args.skip_efficiency:
            bench_efficiency(conditions, args.seeds, args.workers)


if __name__ == "__main__":
    main()
