"""Benchmark: which exploration rule learns ``forage`` fastest, under both labellings.

Run: python bench/explorers.py [--seeds 16] [--first-seed 0] [--experiences 500] [--workers 2]
                               [--variants rmax,posterior-step,...] [--reps acquired,expert,...]
     python bench/explorers.py --cost --variants rmax,shipped --reps acquired,discretized:100

Learns the conditions exactly as ``afford experiment`` does (``configs/experiments/paper.yaml``:
exploration seed 0, random policy, ``tasks/forage-explore``, ``configs/conditions.yaml``) from a
2000-experience log (goto.ind learned as ``distance(x) <= 281.6``) and from a 5000-experience
log (goto.ind learned as Table 1's ``visible(x)``), then trains every (variant, labelling,
representation, seed) in process through :func:`afford.train_policy.run_train_policy` with the
shipped ``forage`` task whose ``learning`` section is patched to the variant. Prints per
variant and labelling, with the metrics of :mod:`afford.metrics` against the expert's mean final
return: the median first crossing and stays-above of 95% (over all seeds, a seed that never got
there counted as run length + 10; and how many got there), the mean return at 300, the number of
seeds below 95% at the end, the mean number of splits and the seconds per run.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from afford.experiment import experiment_conditions, load_experiment
from afford.metrics import REACH_SHARE, median_all, reach
from afford.tasks import load_task
from afford.train_policy import run_train_policy
from afford.worlds import load_world_config

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "experiments" / "paper.yaml"

#: name -> patch of the task's ``learning`` section
VARIANTS: dict[str, dict[str, Any]] = {
    "rmax": {"explorer": "rmax", "epsilon": 0.1},
    "posterior": {"explorer": "posterior", "epsilon": 0.0, "posterior": {"resample": "episode"}},
    "posterior-eps": {"explorer": "posterior", "epsilon": 0.1,
                      "posterior": {"resample": "episode"}},
    "posterior-step": {"explorer": "posterior", "epsilon": 0.0,
                       "posterior": {"resample": "step"}},
    "posterior-opt": {"explorer": "posterior", "epsilon": 0.0,
                      "posterior": {"resample": "step", "untried": "optimistic"}},
    "posterior-opt-eps": {"explorer": "posterior", "epsilon": 0.1,
                          "posterior": {"resample": "step", "untried": "optimistic"}},
    "posterior-gauss": {"explorer": "posterior", "epsilon": 0.0,
                        "posterior": {"reward_prior": "gaussian", "resample": "episode"}},
    "mbie": {"explorer": "mbie", "epsilon": 0.0},
    "mbie-eps": {"explorer": "mbie", "epsilon": 0.1},
    # the one default with its earlier reward prior, Beta(1, 1) (now pooled)
    "beta": {"posterior": {"reward_prior": "beta"}},
    "shipped": {},  # configs/learner.yaml, the one default
}


def make_conditions(d: Path, experiences: int) -> Path:
    """Conditions learned as ``afford experiment`` learns them, from ``experiences``."""
    return experiment_conditions(load_experiment(PAPER), d, experiences)


def _task(variant: str) -> Any:
    cfg = load_experiment(PAPER)
    task = load_task(cfg.tasks[0])
    data = task.learning.model_dump()
    for k, v in VARIANTS[variant].items():
        if isinstance(v, dict):
            data[k].update(v)
        else:
            data[k] = v
    return task.model_copy(update={"learning": type(task.learning).model_validate(data)})


def _one(job: tuple[str, str, str, str | None, int, int]) -> tuple[Any, ...]:
    variant, labelling, rep, cond, seed, n = job
    world = load_world_config(load_experiment(PAPER).world)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        res = run_train_policy(world, _task(variant), Path(d) / "r", representation=rep,
                               conditions=Path(cond) if cond else None, experiences=n,
                               seed=seed, progress=False, log_experiences=False)
    xs = [c.experiences for c in res.curve]
    ys = [c.eval_return for c in res.curve]
    return variant, labelling, rep, seed, xs, ys, len(res.splits), time.perf_counter() - t0


def cost(variants: list[str], reps: list[str], conditions: Path, n: int = 300) -> None:
    """Learning ms per experience of each variant, interleaved twice (seed 0; evaluation only
    at 0 and at the end), next to the simulation's."""
    world = load_world_config(load_experiment(PAPER).world)
    for rep in reps:
        for v in variants * 2:
            task = _task(v)
            task.evaluation.every = 100_000
            task.evaluation.episodes = 1
            with tempfile.TemporaryDirectory() as d:
                r = run_train_policy(world, task, Path(d) / "r", rep,
                                     conditions if rep == "acquired" else None, n, 0,
                                     progress=False, log_experiences=False)
            print(f"{rep:<16} {v:<16} learning {r.seconds_learn / n * 1e3:6.2f} ms/experience, "
                  f"simulation {r.seconds_sim / n * 1e3:5.2f} ms/experience", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--experiences", type=int, default=500)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", default="rmax,posterior-step,mbie")
    ap.add_argument("--reps", default="acquired,expert")
    ap.add_argument("--labellings", default="2000,5000")
    ap.add_argument("--conditions-dir", type=Path, default=None,
                    help="reuse (or make) conditions-<N>.yaml in this folder")
    ap.add_argument("--cost", action="store_true",
                    help="only the learning cost per experience (seed 0, 300 experiences, "
                         "2000-experience conditions)")
    args = ap.parse_args()
    variants = args.variants.split(",")
    for v in variants:
        if v not in VARIANTS:
            raise SystemExit(f"--variants: expected names from {sorted(VARIANTS)}, got {v!r}")
    reps = args.reps.split(",")
    n = args.experiences
    with tempfile.TemporaryDirectory() as tmp:
        base = args.conditions_dir or Path(tmp)
        conds: dict[str, str] = {}
        for lab in args.labellings.split(","):
            path = base / f"conditions-{lab}.yaml"
            if not path.is_file():
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(make_conditions(Path(tmp) / f"c{lab}", int(lab)).read_bytes())
            conds[lab] = str(path)
        if args.cost:
            cost(variants, reps, Path(conds[args.labellings.split(",")[0]]))
            return
        jobs = []
        for v in variants:
            for rep in reps:
                labs = list(conds) if rep == "acquired" else ["-"]
                for lab in labs:
                    for s in range(args.first_seed, args.first_seed + args.seeds):
                        jobs.append((v, lab, rep, conds.get(lab), s, n))
        jobs.sort(key=lambda j: (j[2] != "acquired", j[4]))  # seed-major: partial results compare
        t0 = time.perf_counter()
        results = []
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            futures = [ex.submit(_one, j) for j in jobs]
            for fut in as_completed(futures):  # progress: one line per finished run
                r = fut.result()
                results.append(r)
                print(f"# {r[0]} {r[1]} {r[2]} seed {r[3]}: final {r[5][-1]:.3f}, first 95% "
                      f"{reach(r[4], r[5], 0.842656).first_crossing}, {r[7]:.1f} s", flush=True)
        results.sort(key=lambda r: jobs.index(r[:3] + (conds.get(r[1]), r[3], n)))
        wall = time.perf_counter() - t0
    curves: dict[tuple[str, str, str], list[tuple[list[int], list[float]]]] = defaultdict(list)
    splits: dict[tuple[str, str, str], list[int]] = defaultdict(list)
    secs: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for v, lab, rep, _s, xs, ys, k, sec in results:
        curves[(v, lab, rep)].append((xs, ys))
        splits[(v, lab, rep)].append(k)
        secs[(v, lab, rep)].append(sec)
    # the reference: the expert's mean final return under the variant that does best with it
    # (the expert space's optimum; a variant that explores it badly must not lower the bar)
    expert = [float(np.mean([ys[-1] for _xs, ys in cs]))
              for (_v, _l, r), cs in curves.items() if r == "expert"]
    ref = max(expert) if expert else 0.842656  # the shipped experiment's expert
    never = n + 10
    print(f"{len(jobs)} runs ({args.seeds} seeds x {n} experiences), wall {wall:.0f} s; "
          f"reference (expert mean final return) {ref:.3f}, target {REACH_SHARE * ref:.3f}; "
          f"medians over all seeds, 'never' counted as {never}")
    print(f"{'variant':<16} {'labelling':>9} {'representation':<16} {'first (got)':>12} "
          f"{'stays (got)':>12} {'ret@300':>8} {'final':>6} {'end<95%':>7} {'splits':>6} "
          f"{'s/run':>6}")
    for (v, lab, rep), cs in curves.items():
        rs = [reach(xs, ys, ref) for xs, ys in cs]
        first = [r.first_crossing for r in rs]
        stays = [r.stays_above for r in rs]
        at300 = [ys[int(np.searchsorted(xs, 300, side="right")) - 1] for xs, ys in cs]
        finals = [ys[-1] for _xs, ys in cs]
        below = sum(f < REACH_SHARE * ref - 1e-12 for f in finals)
        got_f = sum(x is not None for x in first)
        got_s = sum(x is not None for x in stays)
        print(f"{v:<16} {lab:>9} {rep:<16} {median_all(first, never):>7.0f} ({got_f:>2})"
              f" {median_all(stays, never):>7.0f} ({got_s:>2}) {np.mean(at300):>8.3f}"
              f" {np.mean(finals):>6.3f} {below:>7} {np.mean(splits[(v, lab, rep)]):>6.1f}"
              f" {np.mean(secs[(v, lab, rep)]):>6.1f}")
        print(f"{'':<16} {'':>9} {'per seed first':<16} {first}")
        print(f"{'':<16} {'':>9} {'per seed stays':<16} {stays}")


if __name__ == "__main__":
    main()
