"""Figures and the summary table of ``afford experiment`` (paper, section 4).

Everything here reads only the run folders written by the experiment's jobs
(``learning_curve.csv``, ``state_space.json``, ``convergence.csv``), so the figures can be
re-made from a finished (or copied) experiment folder with :func:`write_figures_and_summary`.

* Figure 1: convergence of the outcome conditions (find predictor) on the sparse log.
* Figure 3: distinct internal states visited vs task experiences, per representation,
  mean over seeds with a 95% band (Student t interval of the mean).
* Figure 4: evaluation discounted return vs task experiences, same layout.
* The acquired state graph with its split (cf. paper Figure 2(b)).
* ``summary.md`` / ``summary.csv``: per task and representation, final return (mean and 95% CI
  over seeds), experiences to reach 95% of the reference return, states visited at the end,
  share of seeds with a split and the split rules.

"Experiences to reach 95%" of a seed is the first evaluation point from which the seed's
evaluation return stays >= 0.95 x reference at every later evaluation point (so a lucky
single evaluation does not count); seeds that never get there are reported as not reached and
left out of the mean. The reference is the expert representation's mean final return for the
paper's ``forage`` task and the best representation's mean final return for the other tasks
(the expert 5-state space cannot see colour or shape, so it is only an expert-*style* baseline
there); the config's ``reference`` mapping can change this per task.
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rich.console import Console
from rich.table import Table

from afford.io import write_bytes, write_csv, write_text

if TYPE_CHECKING:
    from afford.experiment import ExpectedSplit, ExperimentConfig, Plan

REACH_SHARE = 0.95

# two-sided 95% Student t quantiles by degrees of freedom (1.96 beyond the table)
_T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def mean_ci(values: list[float] | np.ndarray) -> tuple[float, float, float]:
    """Mean and 95% Student t confidence interval of the mean (a single value: zero width)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m = float(v.mean())
    if v.size < 2:
        return m, m, m
    df = v.size - 1
    t = _T95[df - 1] if df <= len(_T95) else 1.96
    h = t * float(v.std(ddof=1)) / math.sqrt(v.size)
    return m, m - h, m + h


@dataclass
class Curve:
    experiences: np.ndarray
    states: np.ndarray
    returns: np.ndarray
    splits: np.ndarray


def read_curve(path: Path) -> Curve:
    """A ``learning_curve.csv`` of a train-policy run."""
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return Curve(np.array([int(r["experiences"]) for r in rows]),
                 np.array([int(r["states_visited"]) for r in rows]),
                 np.array([float(r["eval_return"]) for r in rows]),
                 np.array([int(r["splits"]) for r in rows]))


def experiences_to_reach(curve: Curve, target: float) -> int | None:
    """First evaluation point from which the return stays >= ``target``; None if never."""
    ok = curve.returns >= target - 1e-12
    if not ok[-1]:
        return None
    i = len(ok) - 1
    while i > 0 and ok[i - 1]:
        i -= 1
    return int(curve.experiences[i])


def _value_at(curve: Curve, n: int, which: str) -> float | None:
    """Value of the last evaluation point at or before ``n`` experiences (None if n is beyond
    the run)."""
    if curve.experiences[-1] < n:
        return None
    i = int(np.searchsorted(curve.experiences, n, side="right")) - 1
    arr = curve.returns if which == "return" else curve.states
    return float(arr[max(i, 0)])


# ---------------------------------------------------------------------------------------------
def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> None:
    bio = io.BytesIO()
    fig.savefig(bio, format="png", dpi=110)
    _plt().close(fig)
    write_bytes(path, bio.getvalue())


def _fmt(x: float) -> str:
    return f"{x:.6f}" if isinstance(x, float) else str(x)


def band_figure(curves: dict[str, list[Curve]], which: str, task: str, png: Path,
                csv_path: Path) -> None:
    """Figure 3 (``which='states'``) or Figure 4 (``which='return'``): mean and 95% band."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    rows: list[list[Any]] = []
    for rep, cs in curves.items():
        if not cs:
            continue
        xs = sorted(set.intersection(*[set(c.experiences.tolist()) for c in cs]))
        m, lo, hi = [], [], []
        for x in xs:
            vals = []
            for c in cs:
                i = int(np.flatnonzero(c.experiences == x)[0])
                vals.append(float((c.states if which == "states" else c.returns)[i]))
            mu, a, b = mean_ci(vals)
            m.append(mu)
            lo.append(a)
            hi.append(b)
            rows.append([task, rep, x, len(vals), _fmt(mu), _fmt(a), _fmt(b)])
        line = ax.plot(xs, m, label=rep, lw=2 if rep in ("acquired", "expert") else 1.2)[0]
        ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.18, lw=0)
    ax.set_xlabel("task experiences")
    if which == "states":
        ax.set_ylabel("distinct internal states visited")
        ax.set_yscale("symlog", linthresh=2, linscale=0.5)
        top = max((float(r[6]) for r in rows), default=1.0)
        ticks = [t for t in (0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000)
                 if t <= 1.5 * top] or [0, 1]
        ax.set_yticks(ticks, [str(t) for t in ticks])
        ax.minorticks_off()
        ax.set_title(f"State space size ({task}; cf. paper Figure 3)")
    else:
        ax.set_ylabel("evaluation discounted return")
        ax.set_title(f"Policy performance ({task}; cf. paper Figure 4)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, png)
    write_csv(csv_path, ["task", "representation", "experiences", "seeds", "mean", "ci_low",
                          "ci_high"], rows)


def state_graph_figure(state_space: Path, png: Path, csv_path: Path, title: str) -> None:
    """The acquired state graph (cf. paper Figure 2(b)): nodes = internal states with their
    greedy action and value, edges = observed transitions under the greedy action with their
    probabilities; split states (children of a task-specific symbol) shaded, terminal states
    double-rimmed."""
    ss = json.loads(state_space.read_text(encoding="utf-8"))
    states = list(ss["states"])
    greedy = {s["label"]: s["greedy"] for s in states}
    split_children = {c for sp in ss.get("splits", []) for c in sp["children"]}
    split_parents = {sp["state"] for sp in ss.get("splits", [])}
    terminal = {s["label"] for s in states if s.get("terminal")}
    edges = [t for t in ss["transitions"] if greedy.get(t["src"]) == t["action"]]
    # states with no outgoing greedy edge and never a destination are drawn too (visited)
    labels = sorted(greedy, key=lambda s: (s.split(":")[0], s))
    n = len(labels)
    pos = {}
    for i, lab in enumerate(labels):
        ang = math.pi / 2 - 2 * math.pi * i / max(n, 1)
        pos[lab] = (math.cos(ang), math.sin(ang))
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 9))
    rad = 0.135
    for t in edges:
        a, b = pos.get(t["src"]), pos.get(t["dest"])
        if a is None or b is None or t["prob"] < 0.02:
            continue
        if t["src"] == t["dest"]:
            ax.add_patch(plt.Circle((a[0] * 1.17, a[1] * 1.17), 0.06, fill=False, color="0.4",
                                    lw=0.8 + 2 * t["prob"]))
            ax.text(a[0] * 1.27, a[1] * 1.27, f"{t['prob']:.2f}", fontsize=7, ha="center",
                    va="center", color="0.25")
            continue
        ax.annotate("", xy=b, xytext=a,
                    arrowprops={"arrowstyle": "-|>", "color": "0.4", "lw": 0.6 + 2.4 * t["prob"],
                                "shrinkA": 36, "shrinkB": 36,
                                "connectionstyle": "arc3,rad=0.12"})
        mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
        # offset the label to the side of the arc
        dx, dy = b[0] - a[0], b[1] - a[1]
        mx, my = mx - 0.06 * dy, my + 0.06 * dx
        ax.text(mx, my, f"{t['prob']:.2f}", fontsize=7, ha="center", va="center", color="0.2",
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8})
    vmap = {s["label"]: s["V"] for s in states}
    for lab in labels:
        x, y = pos[lab]
        fc = "#ffd27f" if lab in split_children else ("#d0d0d0" if lab in split_parents
                                                       else "#cfe3ff")
        ax.add_patch(plt.Circle((x, y), rad, fc=fc, ec="k", lw=1.2, zorder=3))
        if lab in terminal:
            ax.add_patch(plt.Circle((x, y), rad * 1.18, fill=False, ec="k", lw=1.2, zorder=3))
        ax.text(x, y + 0.03, lab, ha="center", va="center", fontsize=6.5, zorder=4,
                family="monospace")
        ax.text(x, y - 0.035, f"{greedy[lab]}  V={vmap[lab]:.2f}", ha="center", va="center",
                fontsize=6.5, zorder=4)
    for i, sp in enumerate(ss.get("splits", [])):
        ax.text(-1.4, -1.33 - 0.07 * i, f"split @{sp['experience']}: {sp['state']} by "
                f"{sp['action']} ({sp['kind']}): {sp['rule']}", fontsize=7, ha="left")
    ax.set_xlim(-1.45, 1.45)
    ax.set_ylim(-1.5, 1.4)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title + "\n(edges: transitions under the greedy action, with probabilities; "
                 "orange: split states; double rim: terminal)", fontsize=9)
    fig.tight_layout()
    _save(fig, png)
    write_csv(csv_path, ["src", "greedy_action", "dest", "prob", "count", "mean_reward"],
               [[t["src"], t["action"], t["dest"], t["prob"], t["count"], t["mean_reward"]]
                for t in edges])


# ---------------------------------------------------------------------------------------------
@dataclass
class RepSummary:
    task: str
    representation: str
    seeds: int
    final_return: float
    final_ci_low: float
    final_ci_high: float
    reference: float
    reached: int
    experiences_to_95: float | None
    states_final: float
    split_share: float
    expected_share: float | None  # share of seeds with the task's expected split (None: not set)
    split_rules: list[str]
    return_at_300: float | None
    states_at_500: float | None


def summarize_task(task: str, curves: dict[str, list[Curve]],
                   splits: dict[str, list[list[dict[str, Any]]]],
                   reference_rep: str, expected: ExpectedSplit | None = None,
                   ) -> tuple[list[RepSummary], str]:
    """Per-representation summary of one task; returns (rows, name of the reference)."""
    finals = {rep: mean_ci([float(c.returns[-1]) for c in cs])[0]
              for rep, cs in curves.items() if cs}
    if reference_rep != "best" and reference_rep in finals:
        ref, ref_name = finals[reference_rep], reference_rep
    else:
        ref_name = max(finals, key=lambda r: finals[r])
        ref = finals[ref_name]
    rows = []
    for rep, cs in curves.items():
        if not cs:
            continue
        m, lo, hi = mean_ci([float(c.returns[-1]) for c in cs])
        reach = [experiences_to_reach(c, REACH_SHARE * ref) for c in cs] if ref > 0 else []
        got = [r for r in reach if r is not None]
        sp = splits.get(rep, [[] for _ in cs])
        rules = Counter(f"{s['state']} by {s['action']} ({s['kind']}): {s['rule']}"
                        for seed_splits in sp for s in seed_splits)
        r300 = [v for c in cs if (v := _value_at(c, 300, "return")) is not None]
        s500 = [v for c in cs if (v := _value_at(c, 500, "states")) is not None]
        rows.append(RepSummary(
            task=task, representation=rep, seeds=len(cs), final_return=m, final_ci_low=lo,
            final_ci_high=hi, reference=ref, reached=len(got),
            experiences_to_95=float(np.mean(got)) if got else None,
            states_final=float(np.mean([c.states[-1] for c in cs])),
            split_share=_share([len(s) > 0 for s in sp]),
            expected_share=None if expected is None else _share(
                [any(expected.matches(x) for x in s) for s in sp]),
            split_rules=[f"{k} [{v}x]" for k, v in rules.most_common()],
            return_at_300=float(np.mean(r300)) if len(r300) == len(cs) else None,
            states_at_500=float(np.mean(s500)) if len(s500) == len(cs) else None))
    return rows, ref_name


def _share(flags: list[bool]) -> float:
    """Share of True among per-seed flags (0 for no seeds)."""
    return float(np.mean(flags)) if flags else 0.0


def _n(x: float | None, fmt: str = ".3f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def write_figures_and_summary(plan: Plan, run_dir: Path, cfg: ExperimentConfig,
                              console: Console | None = None) -> Path:
    """All figures, ``summary.md`` and ``summary.csv`` of a finished experiment."""
    run_dir = Path(run_dir)
    figs = run_dir / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    if plan.sparse_conditions is not None:
        sc = plan.sparse_conditions.path
        shutil.copyfile(sc / "convergence.csv", figs / "fig1_convergence.csv")
        shutil.copyfile(sc / "convergence.png", figs / "fig1_convergence.png")

    all_rows: list[RepSummary] = []
    md: list[str] = [f"# afford experiment `{cfg.name}`", ""]
    md += [f"Seeds: {len(plan.seeds)} ({plan.seeds[0]}..{plan.seeds[-1]}); exploration: "
           f"{plan.exploration.params['experiences']} experiences "
           f"({plan.exploration.params['policy']} policy); conditions learned once in "
           f"`{plan.conditions.path.relative_to(run_dir.resolve())}` and reused by every task.",
           "",
           f"*Experiences to 95%*: per seed, the first evaluation point from which the evaluation "
           f"return stays >= {REACH_SHARE:.0%} of the reference at every later evaluation point; "
           "the mean is over the seeds that get there (`reached` counts them). The reference is "
           "the expert's mean final return for `forage` and the best representation's mean "
           "final return for other tasks. Final return: mean over seeds with a 95% Student t "
           "interval.", ""]
    tasks = list(plan.experiences)
    for task in tasks:
        curves: dict[str, list[Curve]] = {}
        splits: dict[str, list[list[dict[str, Any]]]] = {}
        for rep in cfg.representations:
            curves[rep], splits[rep] = [], []
            for s in plan.seeds:
                j = plan.train[(task, rep, s)]
                curves[rep].append(read_curve(j.path / "learning_curve.csv"))
                ss = json.loads((j.path / "state_space.json").read_text(encoding="utf-8"))
                splits[rep].append(ss.get("splits", []))
        band_figure(curves, "states", task, figs / f"fig3_states_{task}.png",
                    figs / f"fig3_states_{task}.csv")
        band_figure(curves, "return", task, figs / f"fig4_return_{task}.png",
                    figs / f"fig4_return_{task}.csv")
        ref_rep = cfg.reference.get(task, "best")
        expected = cfg.expected_splits.get(task)
        rows, ref_name = summarize_task(task, curves, splits, ref_rep, expected)
        all_rows += rows
        graph_note = ""
        if "acquired" in cfg.representations:
            seed = _graph_seed(plan, task, splits["acquired"], expected)
            j = plan.train[(task, "acquired", seed)]
            state_graph_figure(j.path / "state_space.json", figs / f"state_graph_{task}.png",
                               figs / f"state_graph_{task}.csv",
                               f"Acquired state space and policy, task {task}, seed {seed} "
                               "(cf. paper Figure 2(b))")
            graph_note = f"State graph: `figures/state_graph_{task}.png` (acquired, seed {seed})."
        md += [f"## Task `{task}` ({plan.experiences[task]} experiences per run)", ""]
        ref_val = rows[0].reference if rows else math.nan
        md.append(f"Reference return: {ref_val:.3f} ({ref_name}"
                  f"{' mean final return' if ref_rep != 'best' else ', the best mean final return'}"
                  f"); 95% of it: {REACH_SHARE * ref_val:.3f}.")
        if task != "forage" and "expert" in cfg.representations:
            md.append("Note: `expert` is the paper's hand-designed 5-state space for `forage`; it "
                      "cannot see colour or shape, so for this task it is only an expert-*style* "
                      "baseline, not an optimal representation.")
        if expected is not None:
            md.append(f"Expected split (`expected_splits.{task}`): {expected.describe()}; "
                      "*seeds with expected split* counts the seeds whose run made one.")
        md += ["", "| representation | final return (95% CI) | experiences to 95% (reached) | "
               "states at end | seeds with any split | seeds with expected split | "
               "split rules (count) |",
               "|---|---|---|---|---|---|---|"]
        for r in rows:
            exp_share = "-" if r.expected_share is None else f"{r.expected_share:.0%}"
            md.append(f"| {r.representation} | {r.final_return:.3f} ({r.final_ci_low:.3f} .. "
                      f"{r.final_ci_high:.3f}) | {_n(r.experiences_to_95, '.0f')} "
                      f"({r.reached}/{r.seeds}) | {r.states_final:.1f} | "
                      f"{r.split_share:.0%} | {exp_share} | "
                      f"{'<br>'.join(r.split_rules) or '-'} |")
        md += ["", f"Figures: `figures/fig3_states_{task}.png`, `figures/fig4_return_{task}.png` "
               "(CSV next to each). " + graph_note, ""]
        if task == "forage":
            md += _targets(rows)
    if plan.sparse_conditions is not None:
        md += ["## Figure 1", "", "`figures/fig1_convergence.png` (CSV: "
               "`figures/fig1_convergence.csv`): held-out misclassified and undetermined share of "
               "each outcome condition vs training experiences, learned from the sparse-world "
               "log (find can fail there).", ""]
    out = run_dir / "summary.md"
    write_text(out, "\n".join(md) + "\n")
    write_csv(run_dir / "summary.csv",
               ["task", "representation", "seeds", "final_return", "final_ci_low",
                "final_ci_high", "reference_return", "seeds_reached_95", "experiences_to_95",
                "states_final", "split_share", "expected_split_share", "return_at_300",
                "states_at_500", "split_rules"],
               [[r.task, r.representation, r.seeds, _fmt(r.final_return), _fmt(r.final_ci_low),
                 _fmt(r.final_ci_high), _fmt(r.reference), r.reached,
                 "" if r.experiences_to_95 is None else _fmt(r.experiences_to_95),
                 _fmt(r.states_final), _fmt(r.split_share),
                 "" if r.expected_share is None else _fmt(r.expected_share),
                 "" if r.return_at_300 is None else _fmt(r.return_at_300),
                 "" if r.states_at_500 is None else _fmt(r.states_at_500),
                 " || ".join(r.split_rules)] for r in all_rows])
    if console is not None:
        console.print(summary_table(all_rows))
    return out


def _graph_seed(plan: Plan, task: str, splits: list[list[dict[str, Any]]],
                expected: ExpectedSplit | None = None) -> int:
    """The first seed whose acquired run made the task's expected split (without one: for
    ``forage`` a rule on size, the paper's split; for other tasks a reinforcement-interval
    split, eq. 14); else the first seed with any split, else the first seed."""
    def wanted(x: dict[str, Any]) -> bool:
        if expected is not None:
            return expected.matches(x)
        return "size(" in x["rule"] if task == "forage" else x["kind"] == "reinforcement"

    for s, sp in zip(plan.seeds, splits, strict=True):
        if any(wanted(x) for x in sp):
            return s
    for s, sp in zip(plan.seeds, splits, strict=True):
        if sp:
            return s
    return plan.seeds[0]


def _targets(rows: list[RepSummary]) -> list[str]:
    """The paper's claims as checks (forage task)."""
    by = {r.representation: r for r in rows}
    out = ["Targets (forage):", ""]
    acq, exp = by.get("acquired"), by.get("expert")
    if acq is not None and exp is not None:
        e = acq.experiences_to_95
        ok = e is not None and e <= 50 and acq.reached == acq.seeds
        out.append(f"- acquired reaches 95% of the expert's final return in <= 50 experiences: "
                   f"{'yes' if ok else 'no'} (mean {_n(e, '.0f')}, {acq.reached}/{acq.seeds} "
                   "seeds)")
        for r in rows:
            if r.representation.startswith("discretized"):
                v = r.return_at_300
                ok = v is not None and v < 0.8 * exp.final_return
                out.append(f"- {r.representation} below 80% of the expert's final return at 300 "
                           f"experiences: {'yes' if ok else 'no' if v is not None else 'n/a'} "
                           f"({_n(v)} vs {0.8 * exp.final_return:.3f})")
    if acq is not None:
        v = acq.states_at_500
        out.append(f"- acquired visits <= 8 states at 500 experiences: "
                   f"{'n/a (runs shorter than 500)' if v is None else ('yes' if v <= 8 else 'no')}"
                   f"{'' if v is None else f' (mean {v:.1f})'}")
    return out + [""]


def summary_table(rows: list[RepSummary]) -> Table:
    t = Table(title="afford experiment summary")
    for c in ("task", "representation", "final return (95% CI)", "exp. to 95%", "states",
              "split", "expected split"):
        t.add_column(c, no_wrap=True)
    for r in rows:
        t.add_row(r.task, r.representation,
                  f"{r.final_return:.3f} ({r.final_ci_low:.3f}..{r.final_ci_high:.3f})",
                  f"{_n(r.experiences_to_95, '.0f')} ({r.reached}/{r.seeds})",
                  f"{r.states_final:.1f}", f"{r.split_share:.0%}",
                  "-" if r.expected_share is None else f"{r.expected_share:.0%}")
    return t


__all__ = ["band_figure", "experiences_to_reach", "mean_ci", "read_curve", "state_graph_figure",
           "summarize_task", "write_figures_and_summary"]
