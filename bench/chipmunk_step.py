"""Benchmark: the foraging world's physics step through pymunk's public ``Space.step``.

Run: python bench/chipmunk_step.py [--experiences N] [--repeat K]

Issue 23: a private-API shortcut stays only where this kind of bench shows >= 20 % on the
whole command. The world once stepped its space with its own ``chipmunk.step`` (``cpSpaceStep``
called through pymunk's private cffi binding, skipping ``Space.step``'s bookkeeping); it now
calls ``space.step(dt)``. This bench times ``afford simulate``'s run (configs/world/foraging.yaml,
configs/tasks/forage-explore.yaml, the random policy, seed 0) both ways, interleaved, in CPU seconds
of this process (``time.process_time``: wall time on a shared machine mostly measures the other
processes), and prints the sha256 of each way's ``experiences.mcap``: the physics is the same
C call, so the logs must be the same bytes.

The private way is rebuilt here from pymunk's cffi binding (the code the world had), so the
comparison can be re-run after the world dropped it.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import pymunk

from afford.simulate import run_simulate
from afford.tasks import load_task
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent


def public_step(space: pymunk.Space, dt: float, n: int) -> None:
    """``n`` steps through pymunk's public API (what the world does)."""
    for _ in range(n):
        space.step(dt)


def private_step(space: pymunk.Space, dt: float, n: int) -> None:
    """The removed shortcut: ``cpSpaceStep`` directly while ``Space.step`` has nothing else due."""
    from pymunk._chipmunk import lib

    if space._bodies_to_check or space._add_later or space._remove_later \
            or space._post_step_callbacks:
        space.step(dt)
        n -= 1
    s, f = space._space, lib.cpSpaceStep
    for _ in range(n):
        f(s, dt)


def _run(step: Callable[[pymunk.Space, float, int], None], out: Path, n: int) -> tuple[float, str]:
    """CPU seconds of one ``run_simulate`` with the world's physics step replaced by ``step``,
    and the sha256 of its log."""
    from afford.worlds.foraging import chipmunk

    cfg = load_world_config(ROOT / "configs" / "world" / "foraging.yaml")
    task = load_task(ROOT / "configs" / "tasks" / "forage-explore.yaml", kind_of(cfg))
    saved = chipmunk.step
    chipmunk.step = step  # type: ignore[assignment]
    try:
        t0 = time.process_time()
        run_simulate(cfg, task, out, experiences=n, seed=0, progress=False)
        sec = time.process_time() - t0
    finally:
        chipmunk.step = saved  # type: ignore[assignment]
    return sec, hashlib.sha256((out / "experiences.mcap").read_bytes()).hexdigest()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--experiences", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=7, help="runs of each way, interleaved")
    args = ap.parse_args()
    ways = {"space.step (public)": public_step, "cpSpaceStep (private)": private_step}
    times: dict[str, list[float]] = {k: [] for k in ways}
    digests: dict[str, set[str]] = {k: set() for k in ways}
    with tempfile.TemporaryDirectory() as d:
        for k in range(max(1, args.repeat)):
            order = list(ways) if k % 2 == 0 else list(reversed(ways))
            for name in order:
                sec, digest = _run(ways[name], Path(d) / f"{k}-{len(times[name])}-{name[:5]}",
                                   args.experiences)
                times[name].append(sec)
                digests[name].add(digest)
    print(f"experiences {args.experiences}, {args.repeat} interleaved runs of each, CPU s")
    for name, ts in times.items():
        print(f"  {name:<22} min {min(ts):.3f}  median {statistics.median(ts):.3f}  "
              f"max {max(ts):.3f}  sha256 {', '.join(sorted(digests[name]))}")
    pub, priv = (statistics.median(times[k]) for k in ways)
    print(f"private saves {1 - priv / pub:.1%} of the public median (kept only at >= 20%)")
    same = len(set().union(*digests.values())) == 1
    print(f"logs byte-identical: {same}")


if __name__ == "__main__":
    main()
