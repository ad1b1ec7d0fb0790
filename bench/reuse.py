"""Reuse of the vocabulary, measured from finished reuse experiments (docs/planning.md "Reuse").

Run the experiments first (nice, one at a time; ``--seeds`` as many as fit, 16 the target)::

    afford experiment configs/experiments/reuse.yaml --seeds 16 --out runs/reuse
    afford experiment configs/experiments/reuse-grip.yaml --seeds 16 --out runs/reuse-grip
    python bench/reuse.py runs/reuse runs/reuse-grip

Per experiment folder, task and row (``acquired``: the experiment's main conditions;
``acquired@<name>``: a labelling's), over the seeds whose train run finished: the final
``eval_success`` and ``eval_return`` (mean and 95% t interval), the conditions experiences the
row spent (the experiment's exploration log, or each task's own log), and per split feature
(``size``, ``color``, ``shape``, …) the seeds that made a split whose rule tests it and the
median experience of the first one; with ``--threshold size:160:200`` also the seeds whose
run made a split ``size(x) <= t`` with t in [160, 200] (a corrected grip limit: 180 mm in
configs/world/foraging-grip.yaml) and the median experience of the first. The experiment's own
``summary.md`` has the experiences until each row's return reaches 95% of the best row's.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import statistics
from pathlib import Path
from typing import Any

import yaml

from afford.stats import mean_ci


def _final(run: Path) -> tuple[float, float]:
    rows = list(csv.DictReader((run / "learning_curve.csv").open(encoding="utf-8")))
    return float(rows[-1]["eval_success"]), float(rows[-1]["eval_return"])


def _features(rule: str) -> set[str]:
    return set(re.findall(r"([a-z_]+)\(x\)", rule or ""))


def _log_size(exp_dir: Path, row: str, task: str) -> str:
    cfg = yaml.safe_load((exp_dir / "experiment.yaml").read_text(encoding="utf-8"))["experiment"]
    if row == "acquired":
        return (f"{cfg['exploration']['experiences']} ({Path(cfg['world']).stem} "
                f"exploration log, shared by the tasks)")
    name = row.split("@", 1)[1]
    for lab in cfg.get("labellings") or []:
        if (lab.get("name") or str(lab["experiences"])) == name:
            if lab.get("own"):
                return f"{lab['experiences']} (this task's own log)"
            world = Path(lab.get("world") or cfg["world"]).stem
            return f"{lab['experiences']} ({world} exploration log)"
    return "?"


def _thresholds(rule: str, feature: str) -> list[float]:
    return [float(v) for v in re.findall(rf"{re.escape(feature)}\(x\) <= (-?[0-9.]+)", rule or "")]


def summarize(exp_dir: Path, threshold: tuple[str, float, float] | None = None
              ) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    train = exp_dir / "jobs" / "train"
    for task_dir in sorted(p for p in train.iterdir() if p.is_dir()):
        rows: dict[str, list[Path]] = {}
        for rep_dir in sorted(p for p in task_dir.iterdir() if p.is_dir()):
            runs = sorted((r for r in rep_dir.glob("seed-*") if (r / ".done").exists()
                           or (r / "learning_curve.csv").exists()),
                          key=lambda r: int(r.name.removeprefix("seed-")))
            if runs:
                rows[rep_dir.name] = runs
        finals = {rep: [_final(r) for r in runs] for rep, runs in rows.items()}
        for rep, runs in rows.items():
            succ = [f[0] for f in finals[rep]]
            ret = [f[1] for f in finals[rep]]
            firsts: dict[str, list[int]] = {}
            corrected: list[int] = []
            for r in runs:
                ss = json.loads((r / "state_space.json").read_text(encoding="utf-8"))
                seen: set[str] = set()
                if threshold is not None:
                    feat, lo, hi = threshold
                    hit = [int(sp["experience"]) for sp in ss.get("splits", [])
                           if any(lo <= t <= hi for t in _thresholds(str(sp.get("rule")), feat))]
                    if hit:
                        corrected.append(min(hit))
                for sp in ss.get("splits", []):
                    for feat in _features(str(sp.get("rule"))) - seen:
                        firsts.setdefault(feat, []).append(int(sp["experience"]))
                        seen.add(feat)
            out.append({"experiment": exp_dir.name, "task": task_dir.name, "row": rep,
                        "seeds": len(runs), "success": mean_ci(succ), "return": mean_ci(ret),
                        "log": _log_size(exp_dir, rep, task_dir.name), "splits": firsts,
                        "corrected": corrected})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="finished (or partial) experiment "
                                                          "folders of reuse*.yaml")
    ap.add_argument("--threshold", default=None, metavar="FEATURE:LO:HI",
                    help="also count splits FEATURE(x) <= t with t in [LO, HI]")
    args = ap.parse_args()
    thr = None
    if args.threshold:
        try:
            f, lo, hi = args.threshold.split(":")
            thr = (f, float(lo), float(hi))
        except ValueError:
            ap.error(f"--threshold: expected FEATURE:LO:HI, got {args.threshold!r}")
    print("| experiment | task | row | seeds | conditions experiences | final success (95% CI) "
          "| final return (95% CI) | seeds with a split on (median experience of the first) |")
    print("|---|---|---|---|---|---|---|---|")
    for d in args.folders:
        for r in summarize(d, thr):
            s, lo, hi = r["success"]
            m, rlo, rhi = r["return"]
            splits = ", ".join(f"{f}: {len(v)}/{r['seeds']} ({statistics.median(v):.0f})"
                               for f, v in sorted(r["splits"].items())) or "none"
            if thr is not None:
                c = r["corrected"]
                splits += (f"; {thr[0]}(x) <= [{thr[1]:g}, {thr[2]:g}]: {len(c)}/{r['seeds']}"
                           + (f" ({statistics.median(c):.0f})" if c else ""))
            print(f"| {r['experiment']} | {r['task']} | {r['row']} | {r['seeds']} | {r['log']} | "
                  f"{s:.3f} ({lo:.3f}–{hi:.3f}) | {m:.3f} ({rlo:.3f}–{rhi:.3f}) | {splits} |")


if __name__ == "__main__":
    main()
