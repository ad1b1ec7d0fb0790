"""Benchmark: does `find` cycle, and how much of acquired's gap to expert does the cycling cause?

Run: python bench/find_sweep.py [--conditions FILE] [--seeds 0,...] [--experiences N]
                                [--layouts L] [--sweeps ccw,random] [--skip-gap]

For each ``actions.find_sweep`` of the foraging world (configs/world/foraging.yaml otherwise):

1. *Cycling from a fixed spot*: on ``--layouts`` fresh layouts, 24 finds in a row without moving;
   the mean number of distinct objects that end a find as the closest visible one (of 12), and
   for the k-th of those finds that starts from a far large object (size > gripper.max_size,
   distance > gripper.reach) the share that ends on a small object.
2. *Small after a far large object*: the same share in random-policy exploration episodes (the
   exploration task), by the index of such a find within its episode (1st, ..., 5th or later).
3. *The gap*: ``afford train-policy`` on ``forage`` (acquired over ``--conditions``, and expert)
   for every seed; final return (the last evaluation, fixed evaluation layouts) per
   representation, and acquired / expert.

Same seeds, same conditions for both sweeps; the only difference is the world option.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from afford.episode import Episode
from afford.seeds import POLICY_STREAM, episode_rng, stream_rng
from afford.simulate import RandomPolicy
from afford.tasks import load_task
from afford.train_policy import run_train_policy
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent


def cycling(cfg: Any, layouts: int) -> tuple[float, dict[int, tuple[int, int]]]:
    """Mean distinct closest objects over 24 finds from one spot, and {k: (finds, of which
    ended small)} for the k-th of those finds that started from a far large object (5 = 5+)."""
    world = kind_of(cfg).make(cfg)
    g = cfg.gripper
    distinct = []
    tally: dict[int, list[int]] = defaultdict(lambda: [0, 0])
    for i in range(layouts):
        world.reset(episode_rng(7, i))
        ids = set()
        k = 0
        x = world.closest_visible()
        for _ in range(24):
            world.run_skill("find")
            c = world.closest_visible()
            if x is not None and x.size > g.max_size and x.distance > g.reach:
                k += 1
                t = tally[min(k, 5)]
                t[0] += 1
                t[1] += int(c is not None and c.size <= g.max_size)
            if c is not None:
                ids.add(c.id)
            x = c
        distinct.append(len(ids))
    return float(np.mean(distinct)), {k: (v[0], v[1]) for k, v in sorted(tally.items())}


def small_after_large(cfg: Any, episodes: int) -> dict[int, tuple[int, int]]:
    """{k: (finds, of which ended small)} for the k-th find from a far large object (5 = 5+)."""
    kind = kind_of(cfg)
    world = kind.make(cfg)
    task = load_task(ROOT / "configs" / "tasks" / "forage-explore.yaml", kind)
    policy = RandomPolicy(kind.skills, stream_rng(3, POLICY_STREAM))
    g = cfg.gripper
    tally: dict[int, list[int]] = defaultdict(lambda: [0, 0])
    for e in range(episodes):
        ep = Episode(world, task, episode_rng(3, e), e)
        k = 0
        while not ep.done:
            src = ep.snapshot
            step = ep.step(policy.act(src))
            x = src.closest
            if step.experience.action != "find" or x is None or x.size <= g.max_size \
                    or x.distance <= g.reach:
                continue
            k += 1
            d = step.experience.dest.closest
            t = tally[min(k, 5)]
            t[0] += 1
            t[1] += int(d is not None and d.size <= g.max_size)
    return {k: (v[0], v[1]) for k, v in sorted(tally.items())}


def gap(cfg: Any, conditions: Path, seeds: list[int], experiences: int) -> dict[str, list[float]]:
    task = load_task(ROOT / "configs" / "tasks" / "forage.yaml")
    out: dict[str, list[float]] = {"acquired": [], "expert": []}
    for rep in out:
        for seed in seeds:
            with tempfile.TemporaryDirectory() as d:
                res = run_train_policy(cfg, task, Path(d) / "r", rep, conditions, experiences,
                                       seed, progress=False, log_experiences=False)
            out[rep].append(res.curve[-1].eval_return)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--world", type=Path, default=ROOT / "configs" / "world" / "foraging.yaml")
    ap.add_argument("--conditions", type=Path, default=None, help="conditions.yaml for acquired")
    ap.add_argument("--seeds", default="0,1,2,3,4,5,6,7")
    ap.add_argument("--experiences", type=int, default=300)
    ap.add_argument("--layouts", type=int, default=100)
    ap.add_argument("--episodes", type=int, default=300, help="exploration episodes of part 2")
    ap.add_argument("--sweeps", default="ccw,random")
    ap.add_argument("--skip-gap", action="store_true")
    args = ap.parse_args()
    if not args.skip_gap and (args.conditions is None or not args.conditions.is_file()):
        raise SystemExit(f"--conditions: expected a conditions.yaml, got {args.conditions}")
    base = load_world_config(args.world)
    seeds = [int(s) for s in args.seeds.split(",")]
    for sweep in args.sweeps.split(","):
        cfg = base.model_copy(deep=True)
        cfg.actions.find_sweep = sweep  # type: ignore[assignment]
        cfg = type(cfg).model_validate(cfg.model_dump())
        print(f"== find_sweep: {sweep}")
        mean_distinct, spot = cycling(cfg, args.layouts)
        print(f"distinct closest objects in 24 finds from one spot: {mean_distinct:.2f}"
              f" of {cfg.objects.count}")
        for title, rows in (("from one spot", spot),
                            ("in random exploration episodes", small_after_large(cfg, args.episodes))):
            print(f"k-th find from a far large object {title}: share ending on a small one")
            for k, (n, s) in rows.items():
                print(f"  {'5+' if k == 5 else k:>3}: {s / max(n, 1):.2f}  ({s}/{n})")
        if args.skip_gap:
            continue
        g = gap(cfg, args.conditions, seeds, args.experiences)
        a, e = np.array(g["acquired"]), np.array(g["expert"])
        print(f"final return at {args.experiences} experiences over seeds {args.seeds}:")
        print(f"  acquired {a.mean():.3f} (min {a.min():.3f})  expert {e.mean():.3f}  "
              f"acquired/expert {a.mean() / e.mean():.3f}")
        print("  per seed acquired: " + " ".join(f"{v:.3f}" for v in a))
        print("  per seed expert:   " + " ".join(f"{v:.3f}" for v in e))


if __name__ == "__main__":
    main()
