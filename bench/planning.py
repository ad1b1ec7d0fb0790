"""Planning with the learned symbols against the expert and train-policy (docs/planning.md).

Run: python bench/planning.py [--seeds 3] [--workers 2] [--worlds foraging,minigrid-doorkey,...]
     [--most-likely] [--csv FILE]

Per seed s and world (needs the ``planning`` extra): an exploration log (``afford simulate``,
the world's log size below, seed s + 1) and its conditions (``afford learn-conditions``, shipped
settings); then on each task's fixed evaluation layouts (30 episodes, ``evaluation.seed``):

- ``plan, exploration log``: ``afford plan`` from the exploration log alone (zero task
  experiences), goal ``reward`` (the log's rewarding event), all-outcomes (and
  most-likely-change with ``--most-likely``);
- ``train-policy acquired``: at the task's budget (seed s) over the same conditions, its final
  evaluation (``eval_success``: the share of episodes with discounted return > 0, the measure
  ``afford plan`` reports). Only the final evaluation is made (``evaluation.every`` set to the
  budget): the intermediate ones are not needed here and dominate Minigrid's run time;
- ``plan, train-policy run``: ``afford plan`` from that train-policy folder (its task log and
  its split symbols);
- ``train-policy expert``: the expert representation (the foraging world only: Minigrid has none).

Prints one table: success (mean over seeds; per seed), mean discounted return, planner calls,
planner seconds per plan (median, max over all calls) and the failure reasons of the plan
rows (episodes, summed over seeds); ``--csv`` writes the per-seed rows.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
# bench/minigrid.py would shadow the minigrid package (this folder is sys.path[0])
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]
CONFIGS = ROOT / "configs"
#: world -> (exploration task, exploration experiences, tasks): the world's own exploration task
#: (``WorldKind.exploration_task``, what ``afford simulate --world`` logs with; foraging's logs the
#: forage reward, and the plan's goal is the log's rewarding event), the log sizes of the shipped
#: experiments (configs/experiments/paper.yaml, minigrid-fetch.yaml); DoorKey's 3000, not
#: minigrid.yaml's 10000 (which puts every condition >= 99% held-out, docs/minigrid.md): the
#: 10000-experience conditions did not fit the shared machine's time for this page
SETUPS: dict[str, tuple[str, int, list[str]]] = {
    "foraging": ("forage-explore", 2000, ["forage", "forage-red"]),
    "minigrid-doorkey": ("minigrid-explore", 3000, ["minigrid-doorkey"]),
    "minigrid-fetch": ("minigrid-explore", 3000, ["minigrid-fetch"]),
}


def _world_of(task: str) -> str:
    return next(w for w, (_, _, tasks) in SETUPS.items() if task in tasks)


def _final(run: Path) -> tuple[float, float]:
    rows = list(csv.DictReader((run / "learning_curve.csv").open(encoding="utf-8")))
    return float(rows[-1]["eval_success"]), float(rows[-1]["eval_return"])


def _reasons(result: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for e in result.episodes:
        if not e.success:
            key = e.reason.split(" (")[0]
            key = "no plan" if key.startswith("no plan from") else key
            key = "ends before the goal" if key.startswith("episode ended") else key
            out[key] = out.get(key, 0) + 1
    return out


def one(seed: int, world_name: str, most_likely: bool) -> list[dict[str, Any]]:
    from afford.learn_conditions import load_ga_config, run_learn_conditions
    from afford.planning.plan import run_plan
    from afford.policy.states import representation_choices
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.train_policy import run_train_policy
    from afford.worlds import kind_of, load_world_config

    explore, n_log, tasks = SETUPS[world_name]
    out: list[dict[str, Any]] = []
    world = load_world_config(CONFIGS / "world" / f"{world_name}.yaml")
    kind = kind_of(world)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        run_simulate(world, load_task(CONFIGS / "tasks" / f"{explore}.yaml", kind),
                     d / "explore", experiences=n_log, seed=seed + 1, progress=False)
        run_learn_conditions(load_ga_config(CONFIGS / "conditions.yaml"), [d / "explore"],
                             d / "explore" / "conditions.yaml", progress=False)
        for task_name in tasks:
            task = load_task(CONFIGS / "tasks" / f"{task_name}.yaml", kind)

            def row(method: str, success: float, ret: float, res: Any = None,
                    task_name: str = task_name) -> None:
                out.append({"task": task_name, "method": method, "seed": seed,
                            "success": success, "return": ret,
                            "calls": res.planner_calls if res else 0,
                            "seconds": res.planner_seconds if res else [],
                            "reasons": _reasons(res) if res else {}})

            for det in ("all-outcomes",) + (("most-likely-change",) if most_likely else ()):
                r = run_plan(d / "explore", world, task, d / f"plan-{task_name}-{det}",
                             determinization=det)
                row(f"plan, exploration log ({det})", r.success,
                    statistics.fmean(e.discounted for e in r.episodes), r)
            budget = task.learning.experiences
            final_only = task.model_copy(update={"evaluation": task.evaluation.model_copy(
                update={"every": budget})})
            tp = d / f"tp-{task_name}"
            run_train_policy(world, final_only, tp, conditions=d / "explore" / "conditions.yaml",
                             seed=seed, progress=False)
            row("train-policy acquired", *_final(tp))
            r = run_plan(tp, world, task, d / f"plan-tp-{task_name}")
            row("plan, train-policy run (all-outcomes)", r.success,
                statistics.fmean(e.discounted for e in r.episodes), r)
            if "expert" in representation_choices(kind):
                ex = d / f"expert-{task_name}"
                run_train_policy(world, final_only, ex, representation="expert", seed=seed,
                                 progress=False)
                row("train-policy expert", *_final(ex))
    print(f"seed {seed} {world_name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr,
          flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--worlds", default=",".join(SETUPS))
    ap.add_argument("--most-likely", action="store_true",
                    help="also plan with the most-likely-change determinization")
    ap.add_argument("--csv", type=Path, default=None, help="write the per-seed rows here")
    args = ap.parse_args()
    worlds = args.worlds.split(",")
    bad = [w for w in worlds if w not in SETUPS]
    if bad:
        ap.error(f"--worlds: unknown {bad}; expected some of {list(SETUPS)}")
    jobs = [(s, w) for s in range(args.seeds) for w in worlds]  # seed 0 of each first
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        futures = {pool.submit(one, s, w, args.most_likely): (s, w) for s, w in jobs}
        for fut in as_completed(futures):
            try:
                part = fut.result()
            except Exception as e:  # a job that failed is reported, the others still count
                print(f"seed {futures[fut][0]} {futures[fut][1]} failed: {e}", file=sys.stderr)
                continue
            print(json.dumps(part), file=sys.stderr, flush=True)  # partial results survive
            rows.extend(part)
    rows.sort(key=lambda r: (list(SETUPS).index(_world_of(r["task"])), r["seed"]))
    if args.csv is not None:
        with args.csv.open("w", encoding="utf-8", newline="") as f:
            w = csv.writer(f)
            w.writerow(["task", "method", "seed", "success", "return", "calls",
                        "median_s", "reasons"])
            for r in rows:
                w.writerow([r["task"], r["method"], r["seed"], f"{r['success']:.3f}",
                            f"{r['return']:.3f}", r["calls"],
                            f"{statistics.median(r['seconds']):.2f}" if r["seconds"] else "",
                            "; ".join(f"{k}: {n}" for k, n in sorted(r["reasons"].items()))])
    print(f"{args.seeds} seed(s), wall {time.perf_counter() - t0:.0f} s")
    print("| task | method | success (mean; per seed) | discounted return | planner calls | "
          "planner s per plan (median, max) | failed episodes (all seeds) |")
    print("|---|---|---|---|---|---|---|")
    keys = list(dict.fromkeys((r["task"], r["method"]) for r in rows))
    for task, method in keys:
        sel = [r for r in rows if r["task"] == task and r["method"] == method]
        secs = [s for r in sel for s in r["seconds"]]
        per = ", ".join(f"{r['success']:.3f}" for r in sel)
        t = f"{statistics.median(secs):.2f}, {max(secs):.2f}" if secs else "–"
        calls = sum(r["calls"] for r in sel)
        why: dict[str, int] = {}
        for r in sel:
            for k, n in r["reasons"].items():
                why[k] = why.get(k, 0) + n
        fails = "; ".join(f"{k}: {n}" for k, n in sorted(why.items())) or "–"
        print(f"| {task} | {method} | {statistics.fmean(r['success'] for r in sel):.3f}; {per} | "
              f"{statistics.fmean(r['return'] for r in sel):.3f} | {calls or '–'} | {t} | "
              f"{fails if method.startswith('plan') else '–'} |")


if __name__ == "__main__":
    main()
