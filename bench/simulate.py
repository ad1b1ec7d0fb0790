"""Benchmark: `simulate` throughput vs bare pymunk stepping the same bodies, and peak memory.

Run: python bench/simulate.py [--experiences N] [--repeat K] [--no-memory] [--breakdown]

Prints experiences/s under both drives (``actions.drive: per_step``, the earlier drive, and
``tick``; docs/foraging.md, "Motion") and their ratio, and, for the same number of physics steps in the same space (robot, its
drive, objects, walls; episode 0's layout), the CPU time of two bare pymunk loops:

- ``bare, once per tick``: the robot's drive set once per control tick, then ``space.step`` for
  the tick's physics steps: the least Python any pymunk program driving this robot needs. The
  target (afford rate / bare rate >= 1/3) is judged against this one.
- ``bare, every step``: the velocity set before every physics step (this bench's bare loop
  before the driven-body drive; printed so that older figures stay comparable).

- ``bare, C steps``: the same, ``cpSpaceStep`` called directly (pymunk's own cffi binding),
  as afford's world does (afford/worlds/foraging/chipmunk.py): the physics alone, without
  pymunk's Python wrapper.

It also times the world alone (the same episodes, no log writer) to say where the rest goes,
and with ``--breakdown`` splits a tick-drive experience's CPU time into physics, the world's
Python, the JSON channels (their parts timed again on the run's own records: snapshot
dicts, checks, JSON encoding, MCAP records and chunks) and the Foxglove channels.
Times are CPU seconds of this process (``time.process_time``): on a shared machine wall time
mostly measures the other processes. Each figure is the fastest of ``--repeat`` interleaved runs.
Peak traced memory at 1,000 and 10,000 experiences should be flat in N. The runs are
``afford simulate``'s defaults: configs/world/foraging.yaml, the exploration task
configs/tasks/forage-explore.yaml and the random policy.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
import tracemalloc
from itertools import repeat
from pathlib import Path
from typing import Any

import pymunk

from afford.episode import run_episode
from afford.seeds import POLICY_STREAM, episode_rng, stream_rng
from afford.simulate import RandomPolicy, run_simulate
from afford.tasks import TaskConfig, load_task
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent


def _space(cfg: Any) -> tuple[Any, pymunk.Space]:
    world = kind_of(cfg).make(cfg)
    world.reset(episode_rng(0, 0))
    return world, world.space


def bare_once_per_tick(cfg: Any, steps: int) -> float:
    """CPU seconds for pymunk to step the world's space ``steps`` times, the drive's velocity
    set once per control tick (a slow circle: the robot meets walls and objects)."""
    world, space = _space(cfg)
    ctrl, n, dt = world.control, world.steps_per_tick, cfg.physics.dt
    t0 = time.process_time()
    for i in range(0, steps, n):
        ctrl.velocity = (200.0 * math.cos(i * 0.01), 200.0 * math.sin(i * 0.01))
        ctrl.angular_velocity = 0.5
        for _ in range(min(n, steps - i)):
            space.step(dt)
    return time.process_time() - t0


def bare_every_step(cfg: Any, steps: int) -> float:
    """CPU seconds for the same, the velocity set before every physics step."""
    world, space = _space(cfg)
    ctrl, dt = world.control, cfg.physics.dt
    t0 = time.process_time()
    for i in range(steps):
        ctrl.velocity = (200.0 * math.cos(i * 0.01), 200.0 * math.sin(i * 0.01))
        ctrl.angular_velocity = 0.5
        space.step(dt)
    return time.process_time() - t0


def bare_c_steps(cfg: Any, steps: int) -> float:
    """CPU seconds of :func:`bare_once_per_tick` with ``cpSpaceStep`` called directly."""
    from pymunk._chipmunk import lib

    world, space = _space(cfg)
    ctrl, n, dt = world.control, world.steps_per_tick, cfg.physics.dt
    f, sp = lib.cpSpaceStep, space._space
    space.step(dt)  # pymunk's checks of the bodies just added
    t0 = time.process_time()
    for i in range(0, steps, n):
        ctrl.velocity = (200.0 * math.cos(i * 0.01), 200.0 * math.sin(i * 0.01))
        ctrl.angular_velocity = 0.5
        for _ in range(min(n, steps - i)):
            f(sp, dt)
    return time.process_time() - t0


_ROUNDING = (("t", 6), ("x", 2), ("y", 2), ("theta", 5))  # the writer's, per column


def json_parts(log_path: Path, skills: tuple[str, ...], runs: int) -> dict[str, float]:
    """CPU seconds of the JSON channels' parts, redone on a run's records as the writer does
    them: snapshot dicts (each snapshot once), checks, JSON encoding, and the MCAP records and
    chunks of the payloads (written with the writer's settings)."""
    from mcap.writer import CompressionType

    from afford.logs.mcapbatch import BatchWriter
    from afford.logs.reader import read_log
    from afford.logs.records import (
        check_episode,
        check_experience,
        check_trajectory,
        dumps,
        dumps_plain,
    )

    log = read_log(log_path)
    snaps = [log.experiences[0].src] + [e.dest for e in log.experiences]
    heads = [e.to_dict(snapshots=False) for e in log.experiences]
    records = heads + log.trajectories + log.episodes
    clock = time.process_time
    out: dict[str, list[float]] = {}
    for _ in range(max(1, runs)):
        t: dict[str, float] = {}
        t0 = clock()
        dicts = [s.to_dict() for s in snaps]
        t["snapshot dicts (to_dict, each snapshot once)"] = clock() - t0
        t0 = clock()
        for tr in log.trajectories:  # the writer's rounding of a trace's columns
            n = len(tr["t"])
            [list(map(round, tr[c], repeat(p, n))) for c, p in _ROUNDING]
        t["trajectory samples rounded (t, x, y, theta)"] = clock() - t0
        t0 = clock()
        for h in heads:
            check_experience(h, skills)
        for tr in log.trajectories:
            check_trajectory(tr, skills)
        for ep in log.episodes:
            check_episode(ep)
        t["checks (experience, trajectory, episode records)"] = clock() - t0
        t0 = clock()
        payloads = [dumps_plain(x, "src") for x in dicts] + [dumps(x) for x in records]
        t["JSON encoding (snapshots with their range screen)"] = clock() - t0
        with tempfile.TemporaryFile() as f:
            t0 = clock()
            w = BatchWriter(f, chunk_size=1 << 40, compression=CompressionType.ZSTD,
                            enable_data_crcs=True)
            w.start(profile="afford", library="afford")
            cid = w.register_channel("/x", "json", w.register_schema("x", "jsonschema", b"{}"))
            for k in range(0, len(payloads), 4):  # a step's messages, a chunk per 200 steps
                w.add_messages([(cid, j, j, j, payloads[j])
                                for j in range(k, min(k + 4, len(payloads)))])
                if k % 800 == 796:
                    w.flush()
            w.finish()
            t["MCAP records and chunks (zstd, CRCs)"] = clock() - t0
        for k, v in t.items():
            out.setdefault(k, []).append(v)
    return {k: min(v) for k, v in out.items()}


def world_alone(cfg: Any, task: TaskConfig, experiences: int) -> tuple[float, int]:
    """CPU seconds and physics steps of simulate's episodes without the log writer."""
    kind = kind_of(cfg)
    world = kind.make(cfg)
    policy = RandomPolicy(kind.skills, stream_rng(0, POLICY_STREAM))
    n = episode = steps = 0
    t0 = time.process_time()
    while n < experiences:
        end = run_episode(world, task, policy, episode_rng(0, episode), index=episode,
                          budget=experiences - n)
        n += end.length
        steps += world.physics_steps
        episode += 1
    return time.process_time() - t0, steps


def with_drive(cfg: Any, drive: str) -> Any:
    """The world config with ``actions.drive`` set (per_step | tick)."""
    return cfg.model_copy(update={"actions": cfg.actions.model_copy(update={"drive": drive})})


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--experiences", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5,
                    help="runs of each, interleaved; the fastest of each is reported (noise)")
    ap.add_argument("--no-memory", action="store_true", help="skip the peak-memory runs")
    ap.add_argument("--breakdown", action="store_true",
                    help="also split a tick-drive experience's CPU time into its parts")
    args = ap.parse_args()
    cfg = load_world_config(ROOT / "configs" / "world" / "foraging.yaml")
    task = load_task(ROOT / "configs" / "tasks" / "forage-explore.yaml", kind_of(cfg))
    drives = {d: with_drive(cfg, d) for d in ("per_step", "tick")}
    n = args.experiences
    with tempfile.TemporaryDirectory() as d:
        full: dict[str, list[float]] = {k: [] for k in drives}
        alone: dict[str, list[float]] = {k: [] for k in drives}
        steps: dict[str, int] = {}
        tick, every, c_steps, nofox = [], [], [], []
        for k in range(max(1, args.repeat)):
            for name, c in drives.items():
                t0 = time.process_time()
                s = run_simulate(c, task, Path(d) / f"{name}{k}", experiences=n, seed=0,
                                 progress=False)
                full[name].append(time.process_time() - t0)
                steps[name] = s.physics_steps
                sec, alone_steps = world_alone(c, task, n)
                assert alone_steps == steps[name], (alone_steps, steps[name])
                alone[name].append(sec)
            # the bare loops drive the control body: the tick drive's space
            tick.append(bare_once_per_tick(drives["tick"], steps["tick"]))
            every.append(bare_every_step(drives["tick"], steps["tick"]))
            c_steps.append(bare_c_steps(drives["tick"], steps["tick"]))
            if args.breakdown:
                t0 = time.process_time()
                run_simulate(drives["tick"], task, Path(d) / f"nofox{k}", experiences=n,
                             seed=0, progress=False, foxglove=False)
                nofox.append(time.process_time() - t0)
        print(f"experiences              {n}  (fastest of {args.repeat} interleaved runs, CPU s)")
        for name in drives:
            f, a, st = min(full[name]), min(alone[name]), steps[name]
            print(f"drive: {name}")
            print(f"  physics steps          {st}  ({st / n:.1f} per experience)")
            print(f"  simulate               {f:.3f} s  ({n / f:.0f} experiences/s)")
            print(f"  world alone (no log)   {a:.3f} s  ({a / f:.0%}; log writer and stage "
                  f"{(f - a) / f:.0%})")
        ft, fp = min(full["tick"]), min(full["per_step"])
        print(f"simulate per_step / tick {fp / ft:.2f}x the CPU time  (world alone "
              f"{min(alone['per_step']) / min(alone['tick']):.2f}x)")
        bt, be, bc, st = min(tick), min(every), min(c_steps), steps["tick"]
        print(f"bare, once per tick      {bt:.3f} s  ({bt / st * 1e6:.2f} us per step)")
        print(f"bare, every step         {be:.3f} s  ({be / st * 1e6:.2f} us per step)")
        print(f"bare, C steps            {bc:.3f} s  ({bc / st * 1e6:.2f} us per step)")
        for name in drives:
            f, a = min(full[name]) * st / steps[name], min(alone[name]) * st / steps[name]
            print(f"ratio afford/bare rate   {name:<8} {bt / f:.3f}  (target >= 0.333; vs "
                  f"every-step bare {be / f:.3f}; world alone vs once-per-tick bare "
                  f"{bt / a:.3f}; per physics step)")
        if args.breakdown:
            f, a, j = min(full["tick"]), min(alone["tick"]), min(nofox)
            print(f"breakdown (drive: tick), us per experience, of {f / n * 1e6:.1f}:")
            rows = [("physics (bare, C steps)", bc), ("world's Python (skills, sensors, "
                    "snapshots, resets, engine, policy)", a - bc),
                    ("JSON channels (simulate --no-foxglove - world alone)", j - a),
                    ("Foxglove channels (simulate - simulate --no-foxglove)", f - j)]
            for label, sec in rows:
                print(f"  {label:<58} {sec / n * 1e6:6.1f}  ({sec / f:.0%})")
            parts = json_parts(Path(d) / "tick0" / "experiences.mcap", kind_of(cfg).skills,
                               args.repeat)
            print("  the JSON channels' parts, redone on the run's records:")
            for label, sec in parts.items():
                print(f"    {label:<56} {sec / n * 1e6:6.1f}")
            rest = (j - a) - sum(parts.values())
            print(f"    {'the rest (writer, sink and stage Python; run setup)':<56} "
                  f"{rest / n * 1e6:6.1f}")
        if args.no_memory:
            return
        for m in (1000, 10000):
            tracemalloc.start()
            run_simulate(cfg, task, Path(d) / f"m{m}", experiences=m, seed=1, progress=False)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            print(f"peak memory {m:>6} exp    {peak / 2**20:.1f} MiB")


if __name__ == "__main__":
    main()
