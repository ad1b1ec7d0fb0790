"""Benchmark: `simulate` throughput vs bare pymunk stepping the same bodies, and peak memory.

Run: python bench/simulate.py [--experiences N] [--repeat K]
Prints experiences/s, the bare-physics time for the same number of physics steps, the ratio
afford rate / bare rate (target >= 1/3), and peak traced memory at N and 10,000 experiences
(target: flat in N). The runs are ``afford simulate``'s defaults: configs/world/foraging.yaml,
the exploration task configs/tasks/explore.yaml and the random policy.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pymunk

from afford.runs import episode_rng
from afford.simulate import run_simulate
from afford.tasks import load_task
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent


def bare_pymunk(cfg, seed: int, steps: int) -> float:
    """Seconds for pymunk alone to step the same bodies (robot, objects, walls) ``steps`` times."""
    world = kind_of(cfg).make(cfg)
    world.reset(episode_rng(seed, 0))
    space: pymunk.Space = world.space
    body = world.robot
    dt = cfg.physics.dt
    t0 = time.perf_counter()
    for i in range(steps):
        body.velocity = (200.0 * np.cos(i * 0.01), 200.0 * np.sin(i * 0.01))
        body.angular_velocity = 0.5
        space.step(dt)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--experiences", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each, interleaved; the fastest of each is reported (noise)")
    args = ap.parse_args()
    cfg = load_world_config(ROOT / "configs" / "world" / "foraging.yaml")
    task = load_task(ROOT / "configs" / "tasks" / "explore.yaml", kind_of(cfg))
    with tempfile.TemporaryDirectory() as d:
        runs, bares = [], []
        for k in range(max(1, args.repeat)):
            s = run_simulate(cfg, task, Path(d) / f"a{k}", experiences=args.experiences, seed=0,
                             progress=False)
            runs.append(s)
            bares.append(bare_pymunk(cfg, 0, s.physics_steps))
        s = min(runs, key=lambda r: r.seconds)
        bare = min(bares)
        afford_rate = s.physics_steps / s.seconds
        bare_rate = s.physics_steps / bare
        print(f"experiences            {s.experiences}  (fastest of {len(runs)} interleaved runs)")
        print(f"simulate seconds       {s.seconds:.2f}  ({s.experiences / s.seconds:.0f} experiences/s)")
        print(f"physics steps          {s.physics_steps}")
        print(f"bare pymunk seconds    {bare:.2f}  (same number of steps, same bodies)")
        print(f"ratio afford/bare rate {afford_rate / bare_rate:.3f}  (target >= 0.333)")
        for n in (1000, 10000):
            tracemalloc.start()
            run_simulate(cfg, task, Path(d) / f"m{n}", experiences=n, seed=1, progress=False)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            print(f"peak memory {n:>6} exp  {peak / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
