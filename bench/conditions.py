"""Benchmark of the outcome-condition learner (afford.conditions).

For 1k / 5k / 20k experiences of the foraging world it prints, per condition: the GA's training
time, held-out accuracy (correct / definite predictions), undetermined share and rule count, side
by side with scikit-learn's DecisionTreeClassifier (accuracy, leaf count, time) on the same
features and split. Then the 6/11/20/37-bit multiplexers: per seed, ONE ``fit`` of
``RuleListClassifier`` with its defaults and (20/37-bit) with the larger settings of
:func:`larger`, accuracy (on all inputs for 6/11-bit, else on 5000 held-out random inputs) and
wall and CPU time (the CPU seconds are the figure to read on a busy machine), next to
scikit-learn's DecisionTreeClassifier and, if ``scikit-ExSTraCS`` is
installed (``pip install scikit-ExSTraCS``; not an extra: GPL and pandas), the ExSTraCS learning
classifier system on the same data, in the same process.

Usage::

    python bench/conditions.py [--sizes 1000 5000 20000] [--world configs/world/foraging.yaml]
                               [--log runs/x/experiences.mcap] [--seed 0] [--skip-mux]
                               [--skip-foraging] [--mux 2 3 4 5] [--mux-seeds 10]
                               [--big-seeds 3] [--lcs-iterations 20000]
                               [--lcs-seeds 1] [--lcs-bits 2 3]

Without ``--log`` the experiences are simulated once (``afford.simulate`` under the exploration
task ``configs/tasks/forage-explore.yaml``) into ``runs/bench_conditions_<world>/`` and reused on later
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

from afford.conditions.estimator import RuleListClassifier  # noqa: E402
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

EXPLORE = ROOT / "configs" / "tasks" / "forage-explore.yaml"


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
        conds = learn_conditions(sub, cfg, np.random.default_rng(cfg.seed), skills, language,
                                 world=world_kind.name)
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


#: the pre-issue-14 search: GAConfig's own defaults for the new fields
LEGACY = {"islands": 1, "beam": 0, "rule_crossover": 0.0, "significance": 0.0}


def bench_legacy(exps: list[Experience], n: int, cfg: ConditionsConfig, world_kind: Any,
                 console: Console, repeats: int = 2) -> None:
    """CPU and wall time of all conditions on ``n`` experiences: shipped settings vs the
    pre-issue-14 search, interleaved in this process (a ratio that survives a busy machine)."""
    skills, language = world_kind.skills, world_kind.language
    legacy = cfg.model_copy(update={"ga": cfg.ga.model_copy(update=LEGACY)})
    times: dict[str, list[tuple[float, float]]] = {"issue-14 search": [], "pre-issue-14": []}
    same = True
    for _ in range(repeats):
        texts = []
        for name, c in (("issue-14 search", cfg), ("pre-issue-14", legacy)):
            w0, c0 = time.perf_counter(), time.process_time()
            conds = learn_conditions(exps[:n], c, np.random.default_rng(c.seed), skills,
                                     language, world=world_kind.name)
            times[name].append((time.process_time() - c0, time.perf_counter() - w0))
            texts.append({k: v.rule_list.lines() for k, v in conds.conditions.items()})
        same = same and texts[0] == texts[1]
    new_cpu = min(t[0] for t in times["issue-14 search"])
    old_cpu = min(t[0] for t in times["pre-issue-14"])
    for name, ts in times.items():
        console.print(f"learn all conditions, {n} experiences, {name}: CPU "
                      f"{min(t[0] for t in ts):.2f} s, wall {min(t[1] for t in ts):.2f} s "
                      f"(best of {repeats})", highlight=False)
    console.print(f"CPU ratio issue-14 / pre-issue-14: {new_cpu / old_cpu:.2f}; identical rule "
                  f"text: {same}\n", highlight=False)


def multiplexer(k: int, n: int | None = None,
                rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The (k + 2^k)-bit multiplexer: all inputs (``n`` None) or ``n`` random ones."""
    bits = k + 2**k
    if n is None:
        X = np.array(list(itertools.product([0, 1], repeat=bits)), dtype=float)
    else:
        assert rng is not None
        X = rng.integers(0, 2, size=(n, bits)).astype(float)
    addr = (X[:, :k] @ (2 ** np.arange(k)[::-1])).astype(int)
    return X, X[np.arange(len(X)), k + addr].astype(int)


#: training inputs per multiplexer (None: all inputs, scored on all inputs); the 20- and 37-bit
#: ones are scored on 5000 other random inputs
MUX_TRAIN: dict[int, int | None] = {2: None, 3: None, 4: 8000, 5: 20000}


def larger(k: int) -> dict[str, Any]:
    """The documented larger settings: room for one rule per address (2^k rules of k + 1 tests,
    plus slack) -- the default max_rules 10 / max_tests 4 cannot express the 20-bit one."""
    return {"max_rules": 2**k + 4, "max_tests": k + 1}


def _lcs(X: np.ndarray, y: np.ndarray, seed: int, iterations: int) -> Any:
    from skExSTraCS import ExSTraCS  # type: ignore[import-not-found]

    return ExSTraCS(learning_iterations=iterations, N=2000, nu=10, random_state=seed).fit(X, y)


def bench_mux(console: Console, ks: list[int], seeds: int, big_seeds: int,
              lcs_iterations: int, lcs_seeds: int, lcs_bits: list[int]) -> None:
    """One fit per (multiplexer, seed, setting): held-out accuracy and wall time, next to a
    decision tree and ExSTraCS (if installed) on the same data in this process."""
    from sklearn.tree import DecisionTreeClassifier

    try:
        import skExSTraCS  # type: ignore[import-not-found]  # noqa: F401
        have_lcs = lcs_iterations > 0
    except ImportError:
        have_lcs = False
        console.print("[yellow]scikit-ExSTraCS not installed (pip install scikit-ExSTraCS): "
                      "no LCS column[/]")
    for k in ks:
        bits = k + 2**k
        n_train = MUX_TRAIN[k]
        table = Table(title=f"{bits}-bit multiplexer, one fit per seed "
                            f"({'all ' + str(2**bits) + ' inputs' if n_train is None else f'{n_train} random training inputs, 5000 held-out'})")
        for col in ("seed", "GA default", "s", "cpu s", "rules", "GA larger", "s", "cpu s",
                    "rules", "tree", "leaves", "s", "ExSTraCS", "s", "cpu s"):
            table.add_column(col)
        settings: list[tuple[str, dict[str, Any]]] = [("default", {})]
        if 2**k > 8:  # the default max_rules fits the 6- and 11-bit multiplexers already
            settings.append(("larger", larger(k)))
        sums: dict[str, list[float]] = {}
        for seed in range(seeds if n_train is None else big_seeds):
            if n_train is None:
                X, y = multiplexer(k)
                Xh, yh = X, y
            else:
                r = np.random.default_rng(1000 + seed)
                X, y = multiplexer(k, n_train, r)
                Xh, yh = multiplexer(k, 5000, r)
            row = [str(seed)]
            for name, extra in (("default", {}), ("larger", larger(k))):
                if name not in dict(settings):
                    row += ["-", "-", "-", "-"]
                    continue
                t0, c0 = time.perf_counter(), time.process_time()
                clf = RuleListClassifier(random_state=seed, **extra).fit(X, y)
                dt, ct = time.perf_counter() - t0, time.process_time() - c0
                acc = clf.score(Xh, yh)
                sums.setdefault(name, []).append(acc)
                sums.setdefault(name + " s", []).append(dt)
                sums.setdefault(name + " cpu s", []).append(ct)
                row += [f"{100 * acc:.2f}%", f"{dt:.1f}", f"{ct:.1f}",
                        str(clf.rule_list_.n_rules)]
            t0 = time.perf_counter()
            tree = DecisionTreeClassifier(random_state=seed).fit(X, y)
            dt = time.perf_counter() - t0
            tacc = float(np.mean(tree.predict(Xh) == yh))
            sums.setdefault("tree", []).append(tacc)
            row += [f"{100 * tacc:.2f}%", str(tree.get_n_leaves()), f"{dt:.2f}"]
            if have_lcs and seed < lcs_seeds and k in lcs_bits:
                t0, c0 = time.perf_counter(), time.process_time()
                lcs = _lcs(X, y, seed, lcs_iterations)
                dt, ct = time.perf_counter() - t0, time.process_time() - c0
                lacc = float(np.mean(lcs.predict(Xh) == yh))
                sums.setdefault("lcs", []).append(lacc)
                row += [f"{100 * lacc:.2f}%", f"{dt:.1f}", f"{ct:.1f}"]
            else:
                row += ["-", "-", "-"]
            table.add_row(*row)
            console.print(f"  {bits}-bit seed {seed}: " + " ".join(row[1:]), highlight=False)
        console.print(table)
        summary = ", ".join(f"{n}: min {100 * min(v):.2f}% mean {100 * float(np.mean(v)):.2f}%"
                            if not n.endswith(" s") else f"{n} max {max(v):.1f}"
                            for n, v in sums.items())
        console.print(f"{bits}-bit summary: {summary}\n", highlight=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--world", type=Path, default=ROOT / "configs/world/foraging.yaml")
    ap.add_argument("--log", type=Path, default=None)
    ap.add_argument("--config", type=Path, default=ROOT / "configs/conditions.yaml")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-mux", action="store_true")
    ap.add_argument("--skip-foraging", action="store_true")
    ap.add_argument("--mux", type=int, nargs="+", default=[2, 3, 4, 5], choices=[2, 3, 4, 5],
                    help="address bits of the multiplexers (2: 6-bit ... 5: 37-bit)")
    ap.add_argument("--mux-seeds", type=int, default=10, help="seeds of the 6- and 11-bit one")
    ap.add_argument("--big-seeds", type=int, default=3, help="seeds of the 20- and 37-bit one")
    ap.add_argument("--lcs-iterations", type=int, default=20000,
                    help="ExSTraCS learning iterations (0: no LCS column)")
    ap.add_argument("--lcs-seeds", type=int, default=1,
                    help="seeds ExSTraCS runs for (it is slow: ~1 min per 20k iterations)")
    ap.add_argument("--lcs-bits", type=int, nargs="+", default=[2, 3],
                    help="address bits of the multiplexers ExSTraCS runs on")
    args = ap.parse_args()
    console = Console(width=160)
    if not args.skip_foraging:
        cfg = load_ga_config(args.config).model_copy(update={"seed": args.seed})
        world_cfg = load_world_config(args.world)
        exps = experiences_for(args.world, world_cfg, max(args.sizes), args.seed, args.log,
                               console)
        bench_sizes(exps, args.sizes, cfg, kind_of(world_cfg), console)
        bench_legacy(exps, 5000, cfg, kind_of(world_cfg), console)
    if not args.skip_mux:
        bench_mux(console, args.mux, args.mux_seeds, args.big_seeds, args.lcs_iterations,
                  args.lcs_seeds, args.lcs_bits)


if __name__ == "__main__":
    main()
