"""Benchmark peak memory (RSS) of ``afford learn-conditions`` and ``afford replay`` as logs grow.

For each size N: a random-policy foraging log (shipped ``world/foraging``, ``tasks/forage-explore``,
seed 0) is made with ``afford simulate --experiences N`` (or reused from ``--keep DIR``; about
1,500 experiences/s, so 1M takes about 11 minutes), then ``afford learn-conditions`` and
``afford replay`` each run on it in a child process. Peak RSS is the child's own
``ru_maxrss`` (``os.wait4``), so nothing of this script counts. One table row per size and
command: peak MB, seconds, and the slope (KB per experience) against the previous size.

``--extrapolate N`` adds a row per command extrapolated linearly from the two largest sizes
measured, marked *extrapolated*.

``--save DIR`` keeps every conditions file learned (``sim-N.conditions.yaml``), to compare the
rules of two versions on the same logs.

Run: ``python bench/memory.py [--sizes 20000,100000] [--keep DIR] [--only learn|replay]
[--extrapolate 1000000] [--save DIR]``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

CLI = [sys.executable, "-m", "afford.cli"]


def run_measured(args: list[str]) -> tuple[float, float, int]:
    """(peak RSS in MB, wall seconds, exit status) of one child process."""
    t0 = time.perf_counter()
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert p.stderr is not None
    _, status, usage = os.wait4(p.pid, 0)
    err = p.stderr.read().decode(errors="replace")
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({p.returncode}): {err[-2000:]}")
    return usage.ru_maxrss / 1024, time.perf_counter() - t0, p.returncode


def make_log(root: Path, n: int, console: Console) -> Path:
    run = root / f"sim-{n}"
    log = run / "experiences.mcap"
    if not log.exists():
        if run.exists():
            shutil.rmtree(run)
        console.print(f"simulating {n:,} experiences into {run} ...")
        t0 = time.perf_counter()
        subprocess.run([*CLI, "simulate", "--experiences", str(n), "--seed", "0", "--out",
                        str(run)], check=True, stdout=subprocess.DEVNULL)
        console.print(f"  {time.perf_counter() - t0:.0f} s")
    return log


def measure(kind: str, log: Path, work: Path, save: Path | None = None) -> tuple[float, float]:
    if kind == "learn":
        out = work / f"{log.parent.name}.conditions.yaml"
        args = [*CLI, "learn-conditions", str(log), "--out", str(out)]
    else:
        out = work / f"{log.parent.name}.rrd"
        args = [*CLI, "replay", str(log), "--out", str(out)]
    out.unlink(missing_ok=True)
    mb, secs, _ = run_measured(args)
    if save is not None and kind == "learn":  # the conditions learned, to compare runs by
        save.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(out, save / out.name)
    out.unlink(missing_ok=True)
    return mb, secs


def bench(sizes: list[int], root: Path, kinds: list[str], extrapolate: int | None,
          console: Console, save: Path | None = None) -> Table:
    table = Table(title="afford peak memory (child ru_maxrss)")
    for col in ("command", "experiences", "log MB", "peak RSS MB", "seconds",
                "KB/exp (slope)"):
        table.add_column(col, justify="right")
    logs = {n: make_log(root, n, console) for n in sizes}
    with tempfile.TemporaryDirectory(prefix="afford-bench-memory-") as w:
        work = Path(w)
        for kind in kinds:
            name = "learn-conditions" if kind == "learn" else "replay"
            points: list[tuple[int, float]] = []
            for n in sizes:
                mb, secs = measure(kind, logs[n], work, save)
                slope = ""
                if points:
                    n0, mb0 = points[-1]
                    slope = f"{(mb - mb0) * 1024 / (n - n0):.3f}"
                points.append((n, mb))
                table.add_row(name, f"{n:,}", f"{logs[n].stat().st_size / 2**20:.0f}",
                              f"{mb:.0f}", f"{secs:.0f}", slope)
                console.print(f"{name} {n:,}: peak {mb:.0f} MB, {secs:.0f} s")
            if extrapolate and len(points) >= 2 and extrapolate not in sizes:
                (n0, mb0), (n1, mb1) = points[-2], points[-1]
                est = mb1 + (mb1 - mb0) * (extrapolate - n1) / (n1 - n0)
                table.add_row(name, f"{extrapolate:,}", "", f"{est:.0f} (extrapolated)", "",
                              "")
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20000,100000", help="comma-separated experience counts")
    ap.add_argument("--keep", type=Path, default=None, help="folder for (and reuse of) the logs")
    ap.add_argument("--only", choices=("learn", "replay"), default=None)
    ap.add_argument("--extrapolate", type=int, default=None, metavar="N",
                    help="also extrapolate the peak to N experiences (marked as such)")
    ap.add_argument("--save", type=Path, default=None, metavar="DIR",
                    help="keep each conditions file learned (sim-N.conditions.yaml) in DIR")
    a = ap.parse_args()
    sizes = sorted(int(x) for x in a.sizes.split(",") if x.strip())
    kinds = [a.only] if a.only else ["learn", "replay"]
    console = Console(width=120)
    if a.keep is not None:
        a.keep.mkdir(parents=True, exist_ok=True)
        console.print(bench(sizes, a.keep, kinds, a.extrapolate, console, a.save))
    else:
        with tempfile.TemporaryDirectory(prefix="afford-bench-memory-") as d:
            console.print(bench(sizes, Path(d), kinds, a.extrapolate, console, a.save))


if __name__ == "__main__":
    main()
