"""Benchmark: what the Foxglove channels cost `simulate`, in file size and in speed.

Run: python bench/foxglove.py [--experiences N] [--repeat K] [--world PATH --task PATH]
Runs ``afford simulate``'s defaults (configs/world/foraging.yaml, the exploration task, the random
policy, seed 0) with and without the Foxglove channels (``--no-foxglove``), interleaved K times
in one process, and prints the fastest wall time and the fastest CPU time (``process_time``:
this process's own, so other load on a shared machine counts less) of each, their ratios with /
without (target <= 1.25) and the file sizes and their ratio. The same seed gives the same episodes both ways, so
the only difference is the channels (docs/logs.md).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from afford.simulate import run_simulate
from afford.tasks import load_task
from afford.worlds import kind_of, load_world_config

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--experiences", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5,
                    help="runs of each, interleaved; the fastest of each is reported (noise)")
    ap.add_argument("--world", type=Path, default=ROOT / "configs" / "world" / "foraging.yaml")
    ap.add_argument("--task", type=Path, default=ROOT / "configs" / "tasks" / "forage-explore.yaml",
                    help="exploration task (Minigrid: configs/tasks/minigrid-explore.yaml)")
    args = ap.parse_args()
    cfg = load_world_config(args.world)
    task = load_task(args.task, kind_of(cfg))
    best: dict[bool, float] = {}
    cpu: dict[bool, float] = {}
    size: dict[bool, int] = {}
    with tempfile.TemporaryDirectory() as d:
        for k in range(max(1, args.repeat)):
            for fox in ((False, True) if k % 2 == 0 else (True, False)):
                run = Path(d) / f"{'fox' if fox else 'json'}{k}"
                c0 = time.process_time()
                s = run_simulate(cfg, task, run, experiences=args.experiences, seed=0,
                                 progress=False, foxglove=fox)
                c = time.process_time() - c0
                best[fox] = min(best.get(fox, s.seconds), s.seconds)
                cpu[fox] = min(cpu.get(fox, c), c)
                size[fox] = (run / "experiences.mcap").stat().st_size
    print(f"world {args.world.name}, {args.experiences} experiences, fastest of {args.repeat}")
    for fox, name in ((False, "without Foxglove channels"), (True, "with Foxglove channels   ")):
        print(f"  {name}: {best[fox]:.3f} s wall ({args.experiences / best[fox]:.0f} exp/s), "
              f"{cpu[fox]:.3f} s CPU, file {size[fox] / 1024:.1f} KiB")
    for what, d in (("wall", best), ("CPU", cpu)):
        ratio = d[True] / d[False]
        print(f"  {what} time ratio with / without: {ratio:.3f} (target <= 1.25: "
              f"{'met' if ratio <= 1.25 else 'missed'})")
    print(f"  file size ratio with / without: {size[True] / size[False]:.2f}")


if __name__ == "__main__":
    main()
