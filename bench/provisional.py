"""Benchmark: provisional splits (``learning.split.provisional_alpha``) on forage, 16 seeds.

Run: python bench/provisional.py [--levels 0,0.05,0.1,0.2] [--seeds 16] [--first-seed 0]
                                 [--labellings 2000,5000] [--experiences N] [--workers 2]
                                 [--task 0]    (1: forage-red, 2: forage-circle, --labellings 2000)

Issue 21 asks forage's acquired agent to reach 95% of the expert's final return within 50
experiences (first crossing) and to stay above from 75 (medians of 16 seeds, both goto.ind
labellings), with spurious splits on at most 1 of 10 seeds. The permutation test at alpha 0.01
cannot pass before a median of ~80 experiences (docs/splitting.md, *How early a split can be
significant*). A provisional split is made at alpha < p <= ``provisional_alpha`` and the agent
acts on it at once; it is confirmed at p <= alpha or merged back (afford/policy/splitter.py).

For each level, each labelling (conditions learned as ``afford experiment`` learns them from that
many exploration experiences) and each seed, the shipped task (``--task``: an index into
configs/experiments/paper.yaml's tasks) is trained with only ``learning.split.provisional_alpha``
changed, for the task's own budget unless ``--experiences``; the expert is trained on the same
seeds for the 95% reference. Prints per level and labelling: the median first crossing and
stays-above (a seed that never gets there counts as the run length + 10), the mean final return,
the median experience of the first expected split (the experiment's ``expected_splits`` for the
task: forage's goto on size, forage-red's pick on colour, forage-circle's any split on shape),
the seeds that made it, and the seeds with a spurious split (any other split: made, and still
standing at the end) and with a split merged back.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
# bench/minigrid.py would shadow the minigrid package (this folder is sys.path[0])
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT / "bench"]

import afford.train_policy as tp  # noqa: E402
from afford.experiment import experiment_conditions, load_experiment  # noqa: E402
from afford.metrics import median_all, reach  # noqa: E402
from afford.tasks import load_task  # noqa: E402
from afford.worlds import kind_of, load_world_config  # noqa: E402

EXPERIMENT = ROOT / "configs/experiments/paper.yaml"


def _one(job: tuple[int, str, str | None, float, bool, int | None, int]) -> dict[str, Any]:
    task_index, rep, cond, level, decisive, experiences, seed = job
    cfg = load_experiment(EXPERIMENT)
    world = load_world_config(cfg.world)
    task = load_task(cfg.tasks[task_index], kind_of(world))
    want = cfg.expected_splits[task.name]
    task.learning.split.provisional_alpha = level
    task.learning.split.decisive = decisive
    with tempfile.TemporaryDirectory() as d:
        res = tp.run_train_policy(world, task, Path(d) / "r", rep, Path(cond) if cond else None,
                                  seed=seed, experiences=experiences, progress=False,
                                  log_experiences=False)
    made = res.splits + res.merged
    size = [r.experience for r in made if want.matches(r.to_dict())]
    return {"rep": rep, "cond": cond, "level": level, "decisive": decisive, "seed": seed,
            "n": [c.experiences for c in res.curve], "ret": [c.eval_return for c in res.curve],
            "size_split": min(size) if size else None,
            "spurious_made": any(not want.matches(r.to_dict()) for r in made),
            "spurious_end": any(not want.matches(r.to_dict()) for r in res.splits),
            "expected_end": any(want.matches(r.to_dict()) for r in res.splits),
            "by_decision": sum(r.merged_by == "decision" for r in res.merged),
            "merged": len(res.merged), "confirmed": sum(r.confirmed is not None for r in made),
            "seconds_learn": res.seconds_learn}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--levels", default="0,0.05,0.1,0.2")
    ap.add_argument("--decisive", default="true", help="split.decisive values, e.g. true,false")
    ap.add_argument("--seeds", type=int, default=16)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--labellings", default="2000,5000")
    ap.add_argument("--experiences", type=int, default=None)
    ap.add_argument("--task", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    levels = [float(x) for x in args.levels.split(",")]
    decisives = [x.strip().lower() == "true" for x in args.decisive.split(",")]
    labs = [int(x) for x in args.labellings.split(",")]
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    cfg = load_experiment(EXPERIMENT)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        conds = {n: str(experiment_conditions(cfg, Path(tmp), n)) for n in labs}
        jobs = [(args.task, "expert", None, 0.0, False, args.experiences, s) for s in seeds]
        jobs += [(args.task, "acquired", conds[n], lv, dc, args.experiences, s)
                 for lv in levels for dc in decisives for n in labs for s in seeds]
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            results = list(ex.map(_one, jobs))
    ref = float(np.mean([r["ret"][-1] for r in results if r["rep"] == "expert"]))
    never = max(results[0]["n"]) + 10
    print(f"{Path(cfg.tasks[args.task]).stem}, {args.seeds} seeds x {never - 10} experiences; "
          f"expert final return "
          f"{ref:.3f} (95%: {0.95 * ref:.3f}); wall {time.perf_counter() - t0:.0f} s")
    print("provisional_alpha | decisive | log | first crossing | stays above | final return | "
          "expected split (seeds; standing at the end) | spurious made / at end | merged (seeds; "
          "by decision) | confirmed | learning s")
    for lv, dc, n in [(lv, dc, n) for lv in levels for dc in decisives for n in labs]:
            rs = [r for r in results if r["rep"] == "acquired" and r["level"] == lv
                  and r["decisive"] == dc and r["cond"] == conds[n]]
            reaches = [reach(r["n"], r["ret"], ref) for r in rs]
            print(f"{lv:g} | {dc} | {n} | {median_all([x.first_crossing for x in reaches], never):.0f} | "
                  f"{median_all([x.stays_above for x in reaches], never):.0f} | "
                  f"{np.mean([r['ret'][-1] for r in rs]):.3f} | "
                  f"{median_all([r['size_split'] for r in rs], never):.0f} "
                  f"({sum(r['size_split'] is not None for r in rs)}/{len(rs)}; "
                  f"{sum(r['expected_end'] for r in rs)}) | "
                  f"{sum(r['spurious_made'] for r in rs)}/{len(rs)} / "
                  f"{sum(r['spurious_end'] for r in rs)}/{len(rs)} | "
                  f"{sum(r['merged'] > 0 for r in rs)}/{len(rs)}; "
                  f"{sum(r['by_decision'] for r in rs)} | "
                  f"{sum(r['confirmed'] for r in rs)} | "
                  f"{np.mean([r['seconds_learn'] for r in rs]):.2f}")


if __name__ == "__main__":
    main()
