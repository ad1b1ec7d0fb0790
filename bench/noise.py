"""Benchmark: the outcome conditions under camera noise (issue 14, item 3; docs/noise.md).

For each noise level L (mm) the foraging world's camera reports distance + N(0, L), size +
N(0, L/2) and bearing + N(0, L/1000 rad) (``noise_distance``, ``noise_size``, ``noise_bearing``;
L = 20 is the issue's 20 mm / 10 mm / 0.02 rad). Per level and seed, ``--experiences``
exploration experiences are simulated and the conditions learned (``learn_conditions``, the
stage's own function) with

- ``ga``: the GA alone (``prune_alpha: 0``, ``band_tau: 0.5``), what afford did before;
- ``default``: the shipped ``configs/conditions.yaml`` (significance pruning + undetermined
  bands, afford.conditions.bands).

Every condition is scored against simulator truth (the skills' own outcomes) on an independent
test log of ``--test`` experiences per level (seed 1000 + L), so accuracy where determined is
measured on thousands of pick attempts, not on the 20% held-out share alone. For pick.pre it
reports the learned thresholds on distance and size against the true limits (gripper reach 500
mm, grip size 250 mm: configs/world/foraging.yaml, docs/foraging.md), chance conjuncts (tests
on a feature pick's outcome does not depend on: anything but visible, holding, size, distance),
accuracy where determined, the undetermined share, and how much of the GA's test error the
undetermined band absorbs. Prints a table per level (mean and range over seeds), writes the
per-run rows to ``--csv`` and the figure to ``--png``.

Usage::

    python bench/noise.py [--levels 0 5 10 20 40] [--seeds 11 12 13] [--experiences 3000]
                          [--test 10000] [--png docs/noise.png] [--csv docs/noise.csv]

Logs are simulated once into ``runs/bench_noise/`` and reused.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from afford.conditions.learn import Scores, learn_conditions  # noqa: E402
from afford.conditions.rules import UNDETERMINED, RuleList  # noqa: E402
from afford.learn_conditions import load_ga_config  # noqa: E402
from afford.logs import read_log  # noqa: E402
from afford.types import Experience  # noqa: E402
from afford.worlds import kind_of, load_world_config  # noqa: E402

WORLD = ROOT / "configs" / "world" / "foraging.yaml"
EXPLORE = ROOT / "configs" / "tasks" / "forage-explore.yaml"
LIMITS = {"distance": 500.0, "size": 250.0}  # gripper.reach, gripper.max_size
PICK_FEATURES = {"visible", "holding", "size", "distance"}  # what pick's outcome depends on


def world_at(level: float) -> Any:
    cfg = load_world_config(WORLD)
    cam = cfg.camera.model_copy(update={"noise_distance": level, "noise_size": level / 2,
                                        "noise_bearing": level / 1000})
    return cfg.model_copy(update={"camera": cam})


def experiences(level: float, n: int, seed: int, name: str, console: Console
                ) -> list[Experience]:
    from afford.simulate import run_simulate
    from afford.tasks import load_task

    run = ROOT / "runs" / "bench_noise" / name
    log = run / "experiences.mcap"
    if not log.exists() or len(read_log(log).experiences) < n:
        console.print(f"simulating {n} experiences at noise {level:g} mm into {run} ...")
        cfg = world_at(level)
        run_simulate(cfg, load_task(EXPLORE, kind_of(cfg)), run, experiences=n, seed=seed,
                     console=console, progress=False, force=True)
    return read_log(log).experiences[:n]


def thresholds(rl: RuleList, feature: str) -> list[float]:
    f = rl.space.index(feature)
    return [t.value for r in rl.rules if r.label != UNDETERMINED for t in r.tests if t.f == f]


def bands(rl: RuleList, feature: str) -> str:
    f = rl.space.index(feature)
    out = []
    for r in rl.rules:
        if r.label == UNDETERMINED:
            vs = sorted(t.value for t in r.tests if t.f == f)
            if len(vs) == 2:
                out.append(f"({vs[0]:.0f}, {vs[1]:.0f}]")
    return " ".join(out) or "-"


def rel_error(values: list[float], limit: float) -> float:
    """Largest relative error of the thresholds on one feature (NaN: no test on it)."""
    return max((abs(v - limit) / limit for v in values), default=math.nan)


def evaluate(conds: Any, test: dict[str, Any], ga_wrong: np.ndarray | None
             ) -> tuple[dict[str, Any], np.ndarray]:
    pick = conds.conditions["pick.pre"].rule_list
    Xp, yp = test["pick.pre"]
    pred = pick.predict(Xp)
    sc = Scores.of(pred, yp)
    accs = []
    for name, c in conds.conditions.items():
        X, y = test[name]
        s = Scores.of(c.rule_list.predict(X), y)
        if s.accuracy is not None:
            accs.append(s.accuracy)
    wrong = (pred != yp) & (pred != UNDETERMINED)
    row: dict[str, Any] = {
        "distance": ";".join(f"{v:.1f}" for v in thresholds(pick, "distance")),
        "size": ";".join(f"{v:.1f}" for v in thresholds(pick, "size")),
        "distance_err": rel_error(thresholds(pick, "distance"), LIMITS["distance"]),
        "size_err": rel_error(thresholds(pick, "size"), LIMITS["size"]),
        "chance": sum(1 for r in pick.rules for t in r.tests
                      if pick.space[t.f].name not in PICK_FEATURES),
        "accuracy": sc.accuracy, "undetermined": sc.undetermined, "error": sc.error,
        "min_accuracy_all": min(accs),
        "absorbed": (float(np.mean(pred[ga_wrong] == UNDETERMINED))
                     if ga_wrong is not None and ga_wrong.any() else math.nan),
        "distance_band": bands(pick, "distance"), "size_band": bands(pick, "size"),
        "rules": " | ".join(pick.lines()),
    }
    return row, wrong


def test_sets(exps: list[Experience], kind: Any) -> dict[str, Any]:
    out = {}
    for a in kind.skills:
        es = [e for e in exps if e.action == a]
        y = np.array([e.outcome for e in es], dtype=str)
        out[f"{a}.pre"] = (kind.language.featurize([e.src for e in es]), y)
        out[f"{a}.ind"] = (kind.language.featurize([e.dest for e in es]), y)
    return out


def fmt(vals: list[float], pct: bool = True) -> str:
    v = [x for x in vals if not math.isnan(x)]
    if not v:
        return "-"
    k = 100 if pct else 1
    mean, lo, hi = k * float(np.mean(v)), k * min(v), k * max(v)
    d = 2 if pct else 1
    s = f"{mean:.{d}f}" + ("%" if pct else "")
    return s if lo == hi else f"{s} ({lo:.{d}f}–{hi:.{d}f})"


def plot(rows: list[dict[str, Any]], png: Path) -> None:
    from afford.figures import pyplot, save_png

    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    levels = sorted({r["level"] for r in rows})
    styles = {"ga": ("o--", "GA alone"), "default": ("s-", "pruning + undetermined band")}
    for variant, (style, label) in styles.items():
        def series(key: str, variant: str = variant) -> tuple[list[float], list[float]]:
            m, s = [], []
            for lv in levels:
                v = [r[key] for r in rows if r["level"] == lv and r["variant"] == variant
                     and not math.isnan(r[key])]
                m.append(float(np.mean(v)) if v else math.nan)
                s.append(float(np.max(v)) if v else math.nan)
            return m, s
        for key, ls in (("distance_err", style), ("size_err", style[0] + ":")):
            m, worst = series(key)
            axes[0].plot(levels, [100 * x for x in worst], ls,
                         label=f"{label}: {key.split('_')[0]} (worst seed)")
        m, _ = series("accuracy")
        axes[1].plot(levels, [100 * x for x in m], style, label=label)
        m, _ = series("undetermined")
        e, _ = series("error")
        axes[2].plot(levels, [100 * x for x in m], style, label=f"{label}: undetermined")
        axes[2].plot(levels, [100 * x for x in e], style[0] + ":",
                     label=f"{label}: misclassified")
    axes[0].axhline(2, color="grey", lw=0.8)
    axes[0].set_title("pick.pre threshold vs true limit")
    axes[0].set_ylabel("|threshold - limit| / limit, %")
    axes[1].axhline(99.5, color="grey", lw=0.8)
    axes[1].set_title("pick.pre accuracy where determined (test log)")
    axes[1].set_ylabel("%")
    axes[2].set_title("pick.pre test shares")
    axes[2].set_ylabel("% of pick attempts")
    for ax in axes:
        ax.set_xlabel("camera noise L (distance sd L mm, size sd L/2 mm)")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_png(fig, png)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--levels", type=float, nargs="+", default=[0, 5, 10, 20, 40])
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12, 13])
    ap.add_argument("--experiences", type=int, default=3000)
    ap.add_argument("--test", type=int, default=10000)
    ap.add_argument("--config", type=Path, default=ROOT / "configs" / "conditions.yaml")
    ap.add_argument("--png", type=Path, default=ROOT / "docs" / "noise.png")
    ap.add_argument("--csv", type=Path, default=ROOT / "docs" / "noise.csv")
    args = ap.parse_args()
    console = Console(width=200)
    default = load_ga_config(args.config)
    variants = {"ga": default.model_copy(update={"prune_alpha": 0.0, "band_tau": 0.5}),
                "default": default}
    kind = kind_of(world_at(0))
    rows: list[dict[str, Any]] = []
    for level in args.levels:
        test = test_sets(experiences(level, args.test, 1000 + int(level), f"L{level:g}_test",
                                     console), kind)
        for seed in args.seeds:
            exps = experiences(level, args.experiences, seed, f"L{level:g}_s{seed}", console)
            ga_wrong = None
            for variant, cfg in variants.items():
                cfg = cfg.model_copy(update={"seed": seed})
                t0 = time.perf_counter()
                conds = learn_conditions(exps, cfg, np.random.default_rng(seed), kind.skills,
                                         kind.language, world=kind.name)
                row, wrong = evaluate(conds, test, ga_wrong)
                if variant == "ga":
                    ga_wrong = wrong
                rows.append({"level": level, "seed": seed, "variant": variant,
                             "seconds": time.perf_counter() - t0, **row})
        table = Table(title=f"noise L = {level:g} mm: pick.pre over seeds {args.seeds}, "
                            f"{args.experiences} experiences, test log {args.test}")
        for col in ("variant", "distance err", "size err", "chance", "accuracy (determined)",
                    "undetermined", "misclassified", "min acc. all 8", "GA error absorbed",
                    "distance band", "size band"):
            table.add_column(col, overflow="fold")
        for variant in variants:
            rs = [r for r in rows if r["level"] == level and r["variant"] == variant]
            table.add_row(variant, fmt([r["distance_err"] for r in rs]),
                          fmt([r["size_err"] for r in rs]), str(sum(r["chance"] for r in rs)),
                          fmt([r["accuracy"] for r in rs]), fmt([r["undetermined"] for r in rs]),
                          fmt([r["error"] for r in rs]), fmt([r["min_accuracy_all"] for r in rs]),
                          fmt([r["absorbed"] for r in rs]),
                          " ".join(r["distance_band"] for r in rs),
                          " ".join(r["size_band"] for r in rs))
        console.print(table)
        for r in rows:
            if r["level"] == level:
                console.print(f"  seed {r['seed']} {r['variant']}: {r['rules']}")
    fields = list(rows[0])
    from afford.io import write_csv

    write_csv(args.csv, fields, [[r[k] for k in fields] for r in rows])
    plot(rows, args.png)
    console.print(f"wrote {args.csv} and {args.png}")


if __name__ == "__main__":
    main()
