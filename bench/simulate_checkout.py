"""Benchmark: CPU time of `afford simulate` in whichever afford checkout runs this script.

Run: <checkout>/.venv/bin/python bench/simulate_checkout.py   (e.g. once with another
checkout's interpreter, once with this one's, alternately: the same load for both)

Uses only APIs older checkouts have too, so that code before and after a change can be timed the
same way: CPU seconds (``time.process_time``, fastest of 4) of ``run_simulate`` for 2000
experiences (shipped world, exploration task, random policy, seed 0), of the same episodes
without the log writer, and of bare pymunk stepping the same space as often with the robot's
velocity set before every step (this bench's bare loop before the driven-body drive).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import afford
from afford.episode import run_episode
from afford.seeds import POLICY_STREAM, episode_rng, stream_rng
from afford.simulate import RandomPolicy, run_simulate
from afford.tasks import load_task
from afford.worlds import kind_of, load_world_config

ROOT = Path(afford.__file__).resolve().parent.parent
N = 2000


def main() -> None:
    cfg = load_world_config(ROOT / "configs" / "world" / "foraging.yaml")
    kind = kind_of(cfg)
    task = load_task(ROOT / "configs" / "tasks" / "forage-explore.yaml", kind)

    def alone() -> float:
        world = kind.make(cfg)
        policy = RandomPolicy(kind.skills, stream_rng(0, POLICY_STREAM))
        n = episode = 0
        t0 = time.process_time()
        while n < N:
            n += run_episode(world, task, policy, episode_rng(0, episode), index=episode,
                             budget=N - n).length
            episode += 1
        return time.process_time() - t0

    def bare(steps: int) -> float:
        world = kind.make(cfg)
        world.reset(episode_rng(0, 0))
        body, space, dt = world.robot, world.space, cfg.physics.dt
        t0 = time.process_time()
        for i in range(steps):
            body.velocity = (200.0 * math.cos(i * 0.01), 200.0 * math.sin(i * 0.01))
            body.angular_velocity = 0.5
            space.step(dt)
        return time.process_time() - t0

    full, solo, bares = [], [], []
    steps = 0
    with tempfile.TemporaryDirectory() as d:
        for k in range(4):
            t0 = time.process_time()
            s = run_simulate(cfg, task, Path(d) / f"a{k}", experiences=N, seed=0, progress=False)
            full.append(time.process_time() - t0)
            steps = s.physics_steps
            solo.append(alone())
            bares.append(bare(steps))
    f, a, b = min(full), min(solo), min(bares)
    print(f"{ROOT}: {steps} physics steps; simulate {f:.3f} s CPU ({N / f:.0f} experiences/s), "
          f"world alone {a:.3f} s, bare every-step {b:.3f} s ({b / steps * 1e6:.2f} us/step), "
          f"ratio {b / f:.3f}")


if __name__ == "__main__":
    main()
