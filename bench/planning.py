"""Planning with the learned symbols against the expert and train-policy (docs/planning.md).

Run: python bench/planning.py [--seeds 3] [--workers 2] [--minigrid]

Per seed s (needs the ``planning`` extra): an exploration log (``afford simulate``, 2000
experiences, seed s + 1) and its conditions (``afford learn-conditions``, shipped settings);
then on the tasks' fixed evaluation layouts (30 episodes, ``evaluation.seed``):

- ``plan``: ``afford plan`` from the exploration log alone (zero task experiences), goal
  ``reward`` (the log's rewarding event: exploration logs the forage reward), with each
  determinization;
- ``train-policy``: acquired at the task's budget (forage 300, forage-red 1000, seed s) over the
  same conditions, its final evaluation (``eval_success``: the share of episodes with discounted
  return > 0, the measure ``afford plan`` reports);
- ``plan (train-policy run)``: ``afford plan`` from that train-policy folder (its task log and
  its split symbols);
- ``expert``: train-policy with the expert representation.

``--minigrid`` adds Minigrid DoorKey (1000-experience exploration log, train-policy 1000).
Prints one table: success and mean discounted return (mean over seeds, and per seed), planner
calls and the median planner time per plan.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
TASKS = {"forage": "forage", "forage-red": "forage-red"}


def _final(run: Path) -> tuple[float, float]:
    rows = list(csv.DictReader((run / "learning_curve.csv").open(encoding="utf-8")))
    return float(rows[-1]["eval_success"]), float(rows[-1]["eval_return"])


def one_seed(seed: int, minigrid: bool) -> list[dict[str, Any]]:
    from afford.learn_conditions import load_ga_config, run_learn_conditions
    from afford.planning.plan import run_plan
    from afford.policy.states import representation_choices
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.train_policy import run_train_policy
    from afford.worlds import kind_of, load_world_config

    out: list[dict[str, Any]] = []
    setups = [("foraging", "explore", 2000, ["forage", "forage-red"])]
    if minigrid:
        setups.append(("minigrid-doorkey", "minigrid-explore", 1000, ["minigrid-doorkey"]))
    with tempfile.TemporaryDirectory() as tmp:
        for world_name, explore, n_log, tasks in setups:
            world = load_world_config(CONFIGS / "world" / f"{world_name}.yaml")
            kind = kind_of(world)
            d = Path(tmp) / world_name
            run_simulate(world, load_task(CONFIGS / "tasks" / f"{explore}.yaml", kind),
                         d / "explore", experiences=n_log, seed=seed + 1, progress=False)
            run_learn_conditions(load_ga_config(CONFIGS / "conditions.yaml"), [d / "explore"],
                                 d / "explore" / "conditions.yaml", progress=False)
            for task_name in tasks:
                task = load_task(CONFIGS / "tasks" / f"{task_name}.yaml", kind)

                def row(method: str, success: float, ret: float, calls: int = 0,
                        secs: list[float] | None = None, task_name: str = task_name) -> None:
                    out.append({"task": task_name, "method": method, "seed": seed,
                                "success": success, "return": ret, "calls": calls,
                                "seconds": secs or []})

                for det in ("all-outcomes", "most-likely-change"):
                    r = run_plan(d / "explore", world, task, d / f"plan-{task_name}-{det}",
                                 determinization=det)
                    ret = statistics.fmean(e.discounted for e in r.episodes)
                    row(f"plan, exploration log ({det})", r.success, ret, r.planner_calls,
                        r.planner_seconds)
                tp = d / f"tp-{task_name}"
                run_train_policy(world, task, tp, conditions=d / "explore" / "conditions.yaml",
                                 seed=seed, progress=False)
                row("train-policy acquired", *_final(tp))
                r = run_plan(tp, world, task, d / f"plan-tp-{task_name}")
                ret = statistics.fmean(e.discounted for e in r.episodes)
                row("plan, train-policy run (all-outcomes)", r.success, ret, r.planner_calls,
                    r.planner_seconds)
                if "expert" in representation_choices(kind):
                    ex = d / f"expert-{task_name}"
                    run_train_policy(world, task, ex, representation="expert", seed=seed,
                                     progress=False)
                    row("train-policy expert", *_final(ex))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--minigrid", action="store_true")
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(args.workers) as pool:
        for part in pool.map(one_seed, range(args.seeds), [args.minigrid] * args.seeds):
            rows.extend(part)
    print("| task | method | success (mean; per seed) | discounted return | planner calls | "
          "planner s per plan (median, max) |")
    print("|---|---|---|---|---|---|")
    keys = list(dict.fromkeys((r["task"], r["method"]) for r in rows))
    for task, method in keys:
        sel = [r for r in rows if r["task"] == task and r["method"] == method]
        secs = [s for r in sel for s in r["seconds"]]
        per = ", ".join(f"{r['success']:.3f}" for r in sel)
        t = f"{statistics.median(secs):.2f}, {max(secs):.2f}" if secs else "–"
        calls = sum(r["calls"] for r in sel)
        print(f"| {task} | {method} | {statistics.fmean(r['success'] for r in sel):.3f}; {per} | "
              f"{statistics.fmean(r['return'] for r in sel):.3f} | {calls or '–'} | {t} |")


if __name__ == "__main__":
    main()
