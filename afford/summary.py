"""Statistics and tables of ``afford experiment``: ``summary.md`` and ``summary.csv``.

Everything here works on data already read from the run folders (:class:`Curve` from a
``learning_curve.csv``, split records from a ``state_space.json``); :mod:`afford.report` reads
the folders and :mod:`afford.figures` draws the figures.

Per task and representation the summary gives the final return (mean and 95% CI over seeds),
experiences to reach 95% of the reference return, states visited at the end, the share of seeds
with a split (any, and the task's expected one) and the split rules.

"Experiences to reach 95%" comes in the two forms of :mod:`afford.metrics`, computed there
once: *first crossing* (the first evaluation point with return >= 0.95 x reference) and *stays
above* (the first evaluation point from which the return stays >= 0.95 x reference at every
later point, so a lucky single evaluation does not count). ``summary.csv``'s
``experiences_to_95`` is the mean stays-above over the seeds that get there (``seeds_reached_95``
counts them); ``summary.md`` adds the median of both over every seed, a seed that never gets
there counted as never, and ``reach.csv`` has both per seed. The reference is the mean final
return of the representation the experiment config's ``reference`` mapping names for a task
(the paper experiment: ``expert`` for ``forage``), else the best representation's. A task's
expected split (``expected_splits``) and targets (``targets``, :class:`Targets`) are experiment
config data too: nothing here names a world or a task.

Size: over 420 lines (the summary rows, summary.md with its target checks and the CSV rows share
:class:`RepSummary`'s layout, so they stay together; the metrics are in :mod:`afford.metrics`,
the figures in :mod:`afford.figures`).
"""

from __future__ import annotations

import csv
import math
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field
from rich.table import Table

from afford.config import StrictModel
from afford.constants import MAX_TASK_EXPERIENCES
from afford.metrics import (
    KEEP_SHARE,
    REACH_SHARE,
    Reach,
    first_crossing,
    keeps_best,
    median_all,
    reach,
    stays_above,
)
from afford.stats import mean_ci  # the one confidence interval (Student t, scipy's quantile)

#: A split record of ``state_space.json`` (state, action, kind, rule, children, experience, ...).
Split = dict[str, Any]

def fmt_value(x: Any) -> str:
    """How numbers are written in the experiment's CSV files (floats with 6 decimals)."""
    return f"{x:.6f}" if isinstance(x, float) else str(x)


@dataclass
class Curve:
    """The evaluation points of one train-policy run."""

    experiences: np.ndarray
    states: np.ndarray
    returns: np.ndarray
    splits: np.ndarray
    success: np.ndarray | None = None  # share of evaluation episodes with a positive return


def read_curve(path: Path) -> Curve:
    """A ``learning_curve.csv`` of a train-policy run."""
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    success = (np.array([float(r["eval_success"]) for r in rows])
               if rows and "eval_success" in rows[0] else None)  # older runs: no column
    return Curve(np.array([int(r["experiences"]) for r in rows]),
                 np.array([int(r["states_visited"]) for r in rows]),
                 np.array([float(r["eval_return"]) for r in rows]),
                 np.array([int(r["splits"]) for r in rows]), success)


def experiences_to_reach(curve: Curve, target: float) -> int | None:
    """Stays-above (:func:`afford.metrics.stays_above`): first evaluation point from which the
    return stays >= ``target``; None if never."""
    return stays_above(curve.experiences, curve.returns, target)


def experiences_to_cross(curve: Curve, target: float) -> int | None:
    """First crossing (:func:`afford.metrics.first_crossing`) of ``target``; None if never."""
    return first_crossing(curve.experiences, curve.returns, target)


def _value_at(curve: Curve, n: int, which: Literal["return", "states"]) -> float | None:
    """Value of the last evaluation point at or before ``n`` experiences (None if n is beyond
    the run)."""
    if curve.experiences[-1] < n:
        return None
    i = int(np.searchsorted(curve.experiences, n, side="right")) - 1
    arr = curve.returns if which == "return" else curve.states
    return float(arr[max(i, 0)])


# ---------------------------------------------------------------------------------------------
class ExpectedSplit(StrictModel):
    """The task-specific split a task is built to need; the summary counts the seeds whose
    acquired run made one that matches every given field (unset fields match anything).

    Skill and feature names belong to the world: :func:`afford.experiment.check_referenced`
    checks them against the experiment's world kind."""

    action: str | None = Field(
        None, description="skill (action) whose experiences E_{a,s} the split bipartitions")
    kind: Literal["value", "reinforcement"] | None = Field(
        None, description="value (eq. 13) or reinforcement (eq. 14) interval bipartition")
    feature: str | None = Field(None, description="feature the split rule must test")

    def matches(self, split: Split) -> bool:
        """Whether one split record of ``state_space.json`` is this split."""
        return ((self.action is None or split.get("action") == self.action)
                and (self.kind is None or split.get("kind") == self.kind)
                and (self.feature is None
                     or re.search(rf"\b{re.escape(self.feature)}\b", split.get("rule", ""))
                     is not None))

    def describe(self) -> str:
        parts = [f"by {self.action}" if self.action else "by any action",
                 f"({self.kind})" if self.kind else "", f"on {self.feature}" if self.feature else ""]
        return " ".join(p for p in parts if p)


class Targets(StrictModel):
    """A task's targets, written into summary.md as yes / no checks (unset: not checked).

    Data of the experiment config (``targets.<task>``), not of the code: the checks are the
    same for any world and task; the numbers are a project's goals."""

    first_crossing: int | None = Field(
        None, ge=0, le=MAX_TASK_EXPERIENCES,
        description="acquired first crosses 95% of the reference (median over every seed) "
                    "within this many experiences")
    stays_above: int | None = Field(
        None, ge=0, le=MAX_TASK_EXPERIENCES,
        description="acquired stays above 95% of the reference from this many experiences on "
                    "(median over every seed)")
    none_below_at_500: bool = Field(
        False, description="no acquired seed below 95% of the reference at 500 experiences")
    discretized_below_at_300: float | None = Field(
        None, gt=0, le=10, allow_inf_nan=False,
        description="every discretized representation's return at 300 experiences below this "
                    "share of the reference's final return")
    states_at_500: float | None = Field(
        None, ge=0, le=1e6, allow_inf_nan=False,
        description="acquired visits at most this many states at 500 experiences (mean)")


# ---------------------------------------------------------------------------------------------
@dataclass
class RepSummary:
    """One row of ``summary.csv``: a task and representation over all seeds."""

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
    finals: list[float] | None = None         # final return per seed
    per_seed: list[Reach] | None = None      # both metrics per seed (None: no positive reference)
    finals_at_500: list[float] | None = None  # return at 500 per seed (None: runs shorter)
    final_success: float | None = None  # mean final success share (None: curves without it)
    #: no collapse (afford.metrics.keeps_best): seeds whose success ever rose above 0, and of
    #: them those that kept >= 90% of their best success to the end (None: curves without it)
    with_success: int | None = None
    keep: int | None = None

    @property
    def median_first_crossing(self) -> float | None:
        """Median first crossing of 95% over every seed (never = inf); None: no reference."""
        return None if self.per_seed is None else median_all(
            [r.first_crossing for r in self.per_seed], math.inf)

    @property
    def median_stays_above(self) -> float | None:
        """Median stays-above of 95% over every seed (never = inf); None: no reference."""
        return None if self.per_seed is None else median_all(
            [r.stays_above for r in self.per_seed], math.inf)

    @property
    def crossed(self) -> int:
        """Seeds whose return crossed 95% of the reference at least once."""
        return sum(r.first_crossing is not None for r in self.per_seed or [])


def summarize_task(task: str, curves: dict[str, list[Curve]], splits: dict[str, list[list[Split]]],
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
        per_seed = [reach(c.experiences, c.returns, ref) for c in cs] if ref > 0 else None
        got = [r.stays_above for r in per_seed or [] if r.stays_above is not None]
        sp = splits.get(rep, [[] for _ in cs])
        rules = Counter(f"{s['state']} by {s['action']} ({s['kind']}): {s['rule']}"
                        for seed_splits in sp for s in seed_splits)
        r300 = [v for c in cs if (v := _value_at(c, 300, "return")) is not None]
        s500 = [v for c in cs if (v := _value_at(c, 500, "states")) is not None]
        r500 = [v for c in cs if (v := _value_at(c, 500, "return")) is not None]
        succ = [c.success for c in cs if c.success is not None and c.success.size]
        has = len(succ) == len(cs)
        rising = [v for v in succ if float(v.max()) > 0]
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
            states_at_500=float(np.mean(s500)) if len(s500) == len(cs) else None,
            finals=[float(c.returns[-1]) for c in cs], per_seed=per_seed,
            finals_at_500=r500 if len(r500) == len(cs) else None,
            final_success=float(np.mean([v[-1] for v in succ])) if has else None,
            with_success=len(rising) if has else None,
            keep=sum(keeps_best(v)[0] for v in rising) if has else None))
    return rows, ref_name


def _share(flags: list[bool]) -> float:
    """Share of True among per-seed flags (0 for no seeds)."""
    return float(np.mean(flags)) if flags else 0.0


def _n(x: float | None, fmt: str = ".3f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def graph_seed(seeds: Sequence[int], task: str, splits: Sequence[list[Split]],
               expected: ExpectedSplit | None = None) -> int:
    """The seed whose acquired state graph is drawn: the first seed whose run made the task's
    expected split (without one: a reinforcement-interval split, eq. 14); else the first seed
    with any split, else the first seed. ``splits`` holds the split records of each seed, in
    the order of ``seeds``."""
    def wanted(x: Split) -> bool:
        if expected is not None:
            return expected.matches(x)
        return x["kind"] == "reinforcement"

    for s, sp in zip(seeds, splits, strict=True):
        if any(wanted(x) for x in sp):
            return s
    for s, sp in zip(seeds, splits, strict=True):
        if sp:
            return s
    return seeds[0]


# ---------------------------------------------------------------------------------------------
# File names of the figures (written by afford.report, referred to by summary.md)
# ---------------------------------------------------------------------------------------------
FIG1 = "fig1_convergence"


def fig3_name(task: str) -> str:
    return f"fig3_states_{task}"


def fig4_name(task: str) -> str:
    return f"fig4_return_{task}"


def graph_name(task: str) -> str:
    return f"state_graph_{task}"


@dataclass
class TaskSummary:
    """What summary.md says about one task."""

    task: str
    experiences: int
    rows: list[RepSummary]
    reference_rep: str              # the configured reference ('best' or a representation)
    reference_name: str             # the representation the reference return came from
    expected: ExpectedSplit | None
    graph_seed: int | None          # seed of the drawn acquired state graph (None: not drawn)
    targets: Targets | None = None  # the experiment config's targets.<task>


def summary_markdown(name: str, seeds: Sequence[int], exploration_experiences: int,
                     exploration_policy: str, conditions_dir: str, representations: Sequence[str],
                     tasks: Sequence[TaskSummary], figure1: bool) -> str:
    """The text of ``summary.md``."""
    md: list[str] = [f"# afford experiment `{name}`", ""]
    md += [f"Seeds: {len(seeds)} ({seeds[0]}..{seeds[-1]}); exploration: "
           f"{exploration_experiences} experiences ({exploration_policy} policy); conditions "
           f"learned once in `{conditions_dir}` and reused by every task.",
           "",
           f"*Experiences to {REACH_SHARE:.0%}* (`afford.metrics`), per seed: *first crossing* "
           f"is the first evaluation point whose return is >= {REACH_SHARE:.0%} of the "
           "reference; *stays above* is the first evaluation point from which the return stays "
           f">= {REACH_SHARE:.0%} of the reference at every later evaluation point. The table "
           "gives the median of both over every seed (a seed that never gets there counts as "
           "never: `-` when most seeds never did; in brackets the seeds that did) and the mean "
           "stays-above over the seeds that get there (`summary.csv`'s `experiences_to_95`); "
           "`reach.csv` has both per seed. The reference is the mean final return of the "
           "representation the experiment config's `reference` names for the task, else of the "
           "best representation. Final "
           "return: mean over seeds with a 95% Student t interval. A row `acquired@N` is "
           "acquired over conditions learned from an N-experience exploration log (another "
           "labelling; `labellings` of the experiment config). *Final success* is the share "
           "of evaluation episodes with a positive return at the end (mean over seeds); a seed "
           f"*keeps {KEEP_SHARE:.0%} of its best* when its success, once it first reached "
           f"{KEEP_SHARE:.0%} of its own best, never fell below that again (no collapse, "
           "`afford.metrics.keeps_best`; counted over the seeds whose success rose above 0).", ""]
    for ts in tasks:
        task, rows = ts.task, ts.rows
        md += [f"## Task `{task}` ({ts.experiences} experiences per run)", ""]
        ref_val = rows[0].reference if rows else math.nan
        md.append(f"Reference return: {ref_val:.3f} ({ts.reference_name}"
                  f"{' mean final return' if ts.reference_rep != 'best' else ', the best mean final return'}"
                  f"); 95% of it: {REACH_SHARE * ref_val:.3f}.")
        if ts.reference_rep != "expert" and "expert" in representations:
            md.append("Note: `expert` is the world's hand-designed state space, not this task's "
                      "reference: it need not see what this task rewards, so here it is only an "
                      "expert-*style* baseline, not an optimal representation.")
        if ts.expected is not None:
            md.append(f"Expected split (`expected_splits.{task}`): {ts.expected.describe()}; "
                      "*seeds with expected split* counts the seeds whose run made one.")
        md += ["", "| representation | final return (95% CI) | final success; seeds keeping "
               f"{KEEP_SHARE:.0%} of their best | first crossing, median (crossed) "
               "| stays above, median | stays above, mean (reached) | "
               "states at end | seeds with any split | seeds with expected split | "
               "split rules (count) |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            exp_share = "-" if r.expected_share is None else f"{r.expected_share:.0%}"
            keep = "-" if r.keep is None else (
                f"{_n(r.final_success, '.2f')}; {r.keep}/{r.with_success}")
            md.append(f"| {r.representation} | {r.final_return:.3f} ({r.final_ci_low:.3f} .. "
                      f"{r.final_ci_high:.3f}) | {keep} | {_median(r.median_first_crossing)} "
                      f"({r.crossed}/{r.seeds}) | {_median(r.median_stays_above)} | "
                      f"{_n(r.experiences_to_95, '.0f')} "
                      f"({r.reached}/{r.seeds}) | {r.states_final:.1f} | "
                      f"{r.split_share:.0%} | {exp_share} | "
                      f"{'<br>'.join(r.split_rules) or '-'} |")
        graph_note = "" if ts.graph_seed is None else (
            f"State graph: `figures/{graph_name(task)}.png` (acquired, seed {ts.graph_seed}).")
        md += ["", f"Figures: `figures/{fig3_name(task)}.png`, `figures/{fig4_name(task)}.png` "
               "(CSV next to each). " + graph_note, ""]
        if ts.targets is not None:
            md += _targets(task, rows, ts.targets)
    if figure1:
        md += ["## Figure 1", "", f"`figures/{FIG1}.png` (CSV: "
               f"`figures/{FIG1}.csv`): held-out misclassified and undetermined share of "
               "each outcome condition vs training experiences, learned from the sparse-world "
               "log (find can fail there).", ""]
    return "\n".join(md) + "\n"


SUMMARY_CSV_HEADER: tuple[str, ...] = (
    "task", "representation", "seeds", "final_return", "final_ci_low", "final_ci_high",
    "reference_return", "seeds_reached_95", "experiences_to_95", "states_final", "split_share",
    "expected_split_share", "return_at_300", "states_at_500", "split_rules", "final_success",
    "seeds_with_success", "seeds_keep_90")


def summary_csv_rows(rows: Sequence[RepSummary]) -> list[list[Any]]:
    """The rows of ``summary.csv`` (header :data:`SUMMARY_CSV_HEADER`)."""
    def opt(x: float | None) -> str:
        return "" if x is None else fmt_value(x)

    return [[r.task, r.representation, r.seeds, fmt_value(r.final_return),
             fmt_value(r.final_ci_low), fmt_value(r.final_ci_high), fmt_value(r.reference),
             r.reached, opt(r.experiences_to_95), fmt_value(r.states_final),
             fmt_value(r.split_share), opt(r.expected_share), opt(r.return_at_300),
             opt(r.states_at_500), " || ".join(r.split_rules), opt(r.final_success),
             "" if r.with_success is None else r.with_success,
             "" if r.keep is None else r.keep] for r in rows]


def _median(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.0f}"


def _targets(task: str, rows: list[RepSummary], t: Targets) -> list[str]:
    """The task's targets (``targets.<task>``) as checks (medians over every seed, afford.metrics)."""
    out = [f"Targets ({task}):", ""]
    acquired = [r for r in rows if r.representation.split("@")[0] == "acquired"]

    def yes(ok: bool) -> str:
        return "yes" if ok else "no"

    for acq in acquired:
        f, st = acq.median_first_crossing, acq.median_stays_above
        if t.first_crossing is not None:
            out.append(f"- {acq.representation} reaches 95% of the reference (first crossing, "
                       f"median over every seed) within {t.first_crossing} experiences: "
                       f"{yes(f is not None and f <= t.first_crossing)} (median {_median(f)}, "
                       f"{acq.crossed}/{acq.seeds} seeds crossed)")
        if t.stays_above is not None:
            out.append(f"- {acq.representation} stays above from <= {t.stays_above}: "
                       f"{yes(st is not None and st <= t.stays_above)} (median {_median(st)}, "
                       f"{acq.reached}/{acq.seeds} seeds)")
        if t.none_below_at_500 and acq.finals_at_500 is not None:
            target = REACH_SHARE * acq.reference
            low = sum(v < target - 1e-12 for v in acq.finals_at_500)
            out.append(f"- {acq.representation}: no seed below 95% of the reference at 500 "
                       f"experiences: {yes(low == 0)} ({low}/{acq.seeds} below)")
    if t.discretized_below_at_300 is not None and rows:
        bound = t.discretized_below_at_300 * rows[0].reference
        for r in rows:
            if r.representation.startswith("discretized"):
                v = r.return_at_300
                out.append(f"- {r.representation} below {t.discretized_below_at_300:.0%} of the "
                           f"reference's final return at 300 experiences: "
                           f"{yes(v < bound) if v is not None else 'n/a'} ({_n(v)} vs "
                           f"{bound:.3f})")
    if t.states_at_500 is not None:
        for acq in acquired:
            v = acq.states_at_500
            out.append(f"- {acq.representation} visits <= {t.states_at_500:g} states at 500 "
                       "experiences: "
                       f"{'n/a (runs shorter than 500)' if v is None else yes(v <= t.states_at_500)}"
                       f"{'' if v is None else f' (mean {v:.1f})'}")
    return out + [""]


REACH_CSV_HEADER: tuple[str, ...] = (
    "task", "representation", "seed", "reference_return", "target", "first_crossing_95",
    "stays_above_95", "final_return")


def reach_csv_rows(rows: Sequence[RepSummary], seeds: Sequence[int]) -> list[list[Any]]:
    """The rows of ``reach.csv`` (header :data:`REACH_CSV_HEADER`): both metrics per seed."""
    out: list[list[Any]] = []
    for r in rows:
        for k, s in enumerate(seeds):
            m = r.per_seed[k] if r.per_seed is not None else None
            out.append([r.task, r.representation, s, fmt_value(r.reference),
                        "" if m is None else fmt_value(m.target),
                        "" if m is None or m.first_crossing is None else m.first_crossing,
                        "" if m is None or m.stays_above is None else m.stays_above,
                        fmt_value((r.finals or [math.nan] * len(seeds))[k])])
    return out


def summary_table(rows: Sequence[RepSummary]) -> Table:
    """The summary as a rich table for the console."""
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


__all__ = ["REACH_CSV_HEADER", "REACH_SHARE", "Curve", "ExpectedSplit", "RepSummary", "Targets", "TaskSummary",
           "experiences_to_cross", "experiences_to_reach", "graph_seed", "reach_csv_rows", "mean_ci", "read_curve", "summarize_task",
           "summary_csv_rows", "summary_markdown", "summary_table"]
