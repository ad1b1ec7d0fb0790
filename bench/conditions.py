"""Benchmark of the outcome-condition learner (afford.conditions).

For 1k / 5k / 20k experiences of the foraging world it prints, per condition: the GA's training
time, held-out accuracy (correct / definite predictions), undetermined share and rule count, side
by side with scikit-learn's DecisionTreeClassifier (accuracy, leaf count, time) on the same
features and split; then the time the GA needs to reach 100% on the 11-bit multiplexer.

Usage::

    python bench/conditions.py [--sizes 1000 5000 20000] [--world configs/world/foraging.yaml]
                               [--log runs/x/experiences.mcap] [--seed 0] [--skip-mux]

Without ``--log`` the experiences are simulated once (``afford.simulate`` under the exploration
task ``configs/tasks/explore.yaml``) into ``runs/bench_conditions_<world>/`` and reused on later
runs. scikit-learn is imported here only.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from afford.conditions.ga import RuleListClassifier  # noqa: E402
from afford.conditions.learn import (  # noqa: E402
    ConditionsConfig,
    _prepare,
    condition_names,
    learn_conditions,
)
from afford.learn_conditions import load_ga_config  # noqa: E402
from afford.logs import read_log  # noqa: E402
from afford.types import Experience  # noqa: E402
from afford.worlds import kind_of, load_world_config  # noqa: E402

EXPLORE = ROOT / "configs" / "tasks" / "explore.yaml"


def experiences_for(world: Path, world_cfg: Any, n: int, seed: int, log: Path | None,
                    console: Console) -> list[Experience]:
    if log is None:
        run = ROOT / "runs" / f"bench_conditions_{world.stem}"
        log = run / "experiences.mcap"
        have = len(read_log(log).experiences) if log.exists() else 0
        if have < n:
            from afford.simulate import run_simulate
            from afford.tasks import load_task

            console.print(f"simulating {n} experiences of {world} into {run} ...")
            run_simulate(world_cfg, load_task(EXPLORE, kind_of(world_cfg)), run, experiences=n,
                         seed=seed, console=console, progress=False, force=True)
    exps = read_log(log).experiences
    if len(exps) < n:
        console.print(f"[yellow]{log} holds only {len(exps)} experiences (< {n})[/]")
    return exps


def bench_sizes(exps: list[Experience], sizes: list[int], cfg: ConditionsConfig,
                world_kind: Any, console: Console) -> None:
    from sklearn.tree import DecisionTreeClassifier

    skills, language = world_kind.skills, world_kind.language
    names = condition_names(skills)
    for n in sizes:
        sub = exps[:n]
        t0 = time.perf_counter()
        conds = learn_conditions(sub, cfg, np.random.default_rng(cfg.seed), skills, language)
        ga_time = time.perf_counter() - t0
        data = _prepare(sub, cfg.held_out, np.random.default_rng(cfg.seed), skills,
                        language)  # same split
        table = Table(title=f"{len(sub)} experiences: GA all {len(names)} conditions "
                            f"in {ga_time:.2f} s")
        for col in ("condition", "GA rules", "GA acc", "GA undet.", "GA rule list",
                    "tree acc", "tree leaves", "tree s"):
            table.add_column(col, overflow="fold")
        tree_total = 0.0
        for name in names:
            a, kind = name.split(".")
            d = data[a]
            X, y = d.X[kind], d.y
            c = conds.conditions[name]
            t1 = time.perf_counter()
            tree = DecisionTreeClassifier(random_state=0).fit(X[d.train], y[d.train])
            tt = time.perf_counter() - t1
            tree_total += tt
            tacc = float(np.mean(tree.predict(X[d.held]) == y[d.held])) if d.held.size else 0.0
            acc = c.held_out.accuracy
            table.add_row(name, str(c.rule_list.n_rules),
                          "-" if acc is None else f"{100 * acc:.2f}%",
                          f"{100 * c.held_out.undetermined:.1f}%",
                          " | ".join(c.rule_list.lines()),
                          f"{100 * tacc:.2f}%", str(tree.get_n_leaves()), f"{tt:.3f}")
        console.print(table)
        console.print(f"GA {ga_time:.2f} s vs decision trees {tree_total:.3f} s "
                      f"(all {len(names)})\n")


def multiplexer(k: int) -> tuple[np.ndarray, np.ndarray]:
    n = k + 2**k
    X = np.array(list(itertools.product([0, 1], repeat=n)), dtype=float)
    addr = (X[:, :k] @ (2 ** np.arange(k)[::-1])).astype(int)
    return X, X[np.arange(len(X)), k + addr].astype(int)


def bench_mux(console: Console, seeds: int = 3, budget: float = 120.0) -> None:
    for k in (2, 3):
        X, y = multiplexer(k)
        bits = k + 2**k
        for seed in range(seeds):
            t0 = time.perf_counter()
            gens = 0
            clf = RuleListClassifier(random_state=seed, population=100, generations=100,
                                     patience=100, max_rules=12, max_tests=k + 1)
            rng = np.random.default_rng(seed)
            clf.set_params(random_state=rng)
            score = 0.0
            while time.perf_counter() - t0 < budget:
                clf.fit(X, y)
                gens += clf.n_generations_
                score = clf.score(X, y)
                if score == 1.0:
                    break
            dt = time.perf_counter() - t0
            console.print(f"{bits}-bit multiplexer, seed {seed}: accuracy {100 * score:.1f}% "
                          f"after {dt:.1f} s ({gens} generations, "
                          f"{clf.rule_list_.n_rules} rules)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--world", type=Path, default=ROOT / "configs/world/foraging.yaml")
    ap.add_argument("--log", type=Path, default=None)
    ap.add_argument("--config", type=Path, default=ROOT / "configs/conditions.yaml")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-mux", action="store_true")
    args = ap.parse_args()
    console = Console(width=160)
    cfg = load_ga_config(args.config).model_copy(update={"seed": args.seed})
    world_cfg = load_world_config(args.world)
    exps = experiences_for(args.world, world_cfg, max(args.sizes), args.seed, args.log, console)
    bench_sizes(exps, args.sizes, cfg, kind_of(world_cfg), console)
    if not args.skip_mux:
        bench_mux(console)


if __name__ == "__main__":
    main()
