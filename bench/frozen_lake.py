"""The FrozenLake tutorial of docs/worlds.md, run from the page itself, with its measured figures.

Writes every code block marked ``file=PATH`` of docs/worlds.md into a folder, turns the
``pyproject.toml`` block's ``afford.worlds`` entry points into an installed entry point (a
``*.dist-info/entry_points.txt`` on ``PYTHONPATH``, what ``pip install -e .`` of that folder
would leave), runs every ``afford`` line of the page's ``sh`` blocks there, then
``train-policy`` for seeds 1..9 and the random policy under the world's task, and prints::

    seeds reaching the goal in every evaluation episode: k of 10 (final returns ...)
    random policy: goal reached in p% of N episodes

Usage: ``python bench/frozen_lake.py [--out DIR]`` (about a minute on 2 idle cores).
tests/test_docs_worlds.py uses :func:`blocks` and :func:`materialize` on the same page.
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import shlex
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "worlds.md"
FENCE = re.compile(r"^```([^\n]*)\n(.*?)^```\s*$", re.S | re.M)


def blocks(text: str) -> list[tuple[str, dict[str, str], str]]:
    """The fenced code blocks of a Markdown page: (language, {key: value} of the info string's
    ``key=value`` words, body)."""
    out = []
    for m in FENCE.finditer(text):
        words = m.group(1).split()
        lang = words[0] if words else ""
        attrs = dict(w.split("=", 1) for w in words[1:] if "=" in w)
        out.append((lang, attrs, m.group(2)))
    return out


def materialize(text: str, folder: Path) -> list[list[str]]:
    """Write the page's ``file=`` blocks into ``folder`` and its entry points as an installed
    distribution; return the ``afford`` commands of its ``sh`` blocks (argument lists)."""
    commands: list[list[str]] = []
    for lang, attrs, body in blocks(text):
        if "file" in attrs:
            path = folder / attrs["file"]
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(body)
            if lang == "toml" and path.name == "pyproject.toml":
                _install(tomllib.loads(body), folder)
        elif lang == "sh":
            commands += [shlex.split(ln) for ln in body.splitlines()
                         if ln.strip().startswith("afford ")]
    return commands


def _install(project: dict, folder: Path) -> None:
    meta = project["project"]
    eps = meta.get("entry-points", {})
    dist = folder / f"{meta['name'].replace('-', '_')}-{meta['version']}.dist-info"
    dist.mkdir(exist_ok=True)
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {meta['name']}\n"
                                   f"Version: {meta['version']}\n")
    lines = []
    for group, items in eps.items():
        lines.append(f"[{group}]")
        lines += [f"{k} = {v}" for k, v in items.items()]
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")


def _env(folder: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(folder), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _afford(args: list[str], folder: Path) -> str:
    exe = [sys.executable, "-c", "from afford.cli import run; run()"]
    r = subprocess.run([*exe, *args[1:]], cwd=folder, env=_env(folder), capture_output=True,
                       text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(args)}: exit {r.returncode}: {r.stderr.strip()}")
    return r.stdout


def final_return(run: Path) -> float:
    with open(run / "learning_curve.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return float(rows[-1]["eval_return"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="folder (default: a temporary one)")
    a = ap.parse_args()
    folder = a.out or Path(tempfile.mkdtemp(prefix="frozen-lake-"))
    folder.mkdir(parents=True, exist_ok=True)
    commands = materialize(PAGE.read_text(), folder)
    for cmd in commands:
        print("$", shlex.join(cmd), flush=True)
        _afford([*cmd, *(["--force"] if cmd[1] in ("simulate", "learn-conditions",
                                                   "train-policy") else [])], folder)
    returns = [final_return(folder / "runs" / "fl-train")]
    for seed in range(1, 10):
        out = folder / "runs" / f"fl-train-{seed}"
        _afford(["afford", "train-policy", "--world", "frozen-lake.yaml", "--conditions",
                 "runs/fl-sim/conditions.yaml", "--seed", str(seed), "--out", str(out),
                 "--force"], folder)
        returns.append(final_return(out))
    optimum = 0.9 ** 5
    k = sum(abs(r - optimum) < 1e-6 for r in returns)
    print(f"seeds reaching the goal in every evaluation episode on the shortest path: {k} of "
          f"{len(returns)} (final returns {', '.join(f'{r:.3f}' for r in returns)})")
    _afford(["afford", "simulate", "--world", "frozen-lake.yaml", "--task",
             "frozen_lake/reach-goal.yaml", "--experiences", "2000", "--out",
             "runs/fl-random", "--force"], folder)
    sys.path.insert(0, str(folder))  # the world's entry point, in this process too
    import importlib

    importlib.invalidate_caches()
    from afford.logs import iter_experiences

    ends = [e for e in iter_experiences(folder / "runs" / "fl-random" / "experiences.mcap")
            if e.terminated or e.truncated]
    goals = sum(e.reward > 0 for e in ends)
    print(f"random policy: goal reached in {100 * goals / len(ends):.1f}% of {len(ends)} "
          f"episodes ({goals} goals)")


if __name__ == "__main__":
    main()
