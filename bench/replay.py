"""Benchmark ``afford replay``: seconds to replay 1,000 and 10,000 experiences, recording size.

Generates random-policy foraging logs (shipped ``world/foraging`` and ``tasks/forage-explore``) with
:func:`afford.simulate.run_simulate` in a temporary folder (or reuses ``--keep DIR``), replays
each one with :func:`afford.replay.run_replay` and prints one table row per size: the replay's
total seconds and, of those, the seconds spent building the pure timeline (the rest reads the
log and sends to Rerun). Run: ``python bench/replay.py [--sizes 1000,10000] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from afford.replay import run_replay
from afford.resources import config_dir
from afford.simulate import run_simulate
from afford.tasks import load_task
from afford.worlds import kind_of, load_world_config

CONFIG_DIR = config_dir()


def bench(sizes: list[int], root: Path, console: Console) -> Table:
    cfg = load_world_config(CONFIG_DIR / "world" / "foraging.yaml")
    task = load_task(CONFIG_DIR / "tasks" / "forage-explore.yaml", kind_of(cfg))
    table = Table(title="afford replay")
    for col in ("experiences", "episodes", "simulate s", "replay s", "timeline s", "exp/s",
                "rrd KiB", "bytes/exp", "log KiB"):
        table.add_column(col, justify="right")
    quiet = Console(file=open("/dev/null", "w"))  # noqa: SIM115
    for n in sizes:
        run = root / f"bench-{n}"
        t0 = time.perf_counter()
        if not (run / "experiences.mcap").exists():
            run_simulate(cfg, task, run, experiences=n, seed=0, progress=False, console=quiet)
        t_sim = time.perf_counter() - t0
        t0 = time.perf_counter()
        s = run_replay(run, console=quiet, progress=False)
        t_rep = time.perf_counter() - t0
        table.add_row(f"{n:,}", str(s.episodes), f"{t_sim:.1f}", f"{t_rep:.2f}",
                      f"{s.timeline_seconds:.2f}", f"{n / t_rep:,.0f}",
                      f"{s.size_bytes / 1024:,.0f}", f"{s.size_bytes / n:,.0f}",
                      f"{(run / 'experiences.mcap').stat().st_size / 1024:,.0f}")
        console.print(f"{n} experiences: replay {t_rep:.2f} s (timeline {s.timeline_seconds:.2f} s), "
                      f"{s.size_bytes / n:.0f} bytes/exp")
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000", help="comma-separated experience counts")
    ap.add_argument("--keep", type=Path, default=None, help="folder for (and reuse of) the logs")
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",") if x.strip()]
    console = Console(width=120)
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
        console.print(bench(sizes, args.keep, console))
    else:
        with tempfile.TemporaryDirectory(prefix="afford-bench-replay-") as d:
            console.print(bench(sizes, Path(d), console))


if __name__ == "__main__":
    main()
