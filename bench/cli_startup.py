"""Benchmark CLI start-up: median wall time of ``afford --help`` and ``python -c "import afford"``.

Each command runs as a fresh process, interleaved with the others, ``--runs`` times (the
interpreter's own start-up, ``python -c pass``, is shown for reference). The target is
``afford --help`` under 0.3 s. Run: ``python bench/cli_startup.py [--runs 15]``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path


def afford_script() -> str:
    here = Path(sys.executable).parent / "afford"
    found = str(here) if here.exists() else shutil.which("afford")
    if found is None:
        sys.exit("no `afford` script next to this python or on PATH: pip install -e . first")
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=15, help="runs per command (default 15)")
    args = ap.parse_args()
    commands = {
        "afford --help": [afford_script(), "--help"],
        "afford --version": [afford_script(), "--version"],
        "afford config show world/foraging": [afford_script(), "config", "show", "world/foraging"],
        'python -c "import afford"': [sys.executable, "-c", "import afford"],
        'python -c "pass"': [sys.executable, "-c", "pass"],
    }
    times: dict[str, list[float]] = {k: [] for k in commands}
    for _ in range(args.runs):
        for name, cmd in commands.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
            times[name].append(time.perf_counter() - t0)
    width = max(map(len, commands))
    print(f"{'command':<{width}}  median s  (min .. max, {args.runs} runs)")
    for name, ts in times.items():
        print(f"{name:<{width}}  {statistics.median(ts):8.3f}  ({min(ts):.3f} .. {max(ts):.3f})")


if __name__ == "__main__":
    main()
