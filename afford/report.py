"""``afford report EXPERIMENT_DIR``: every figure and the summary of an experiment folder.

:func:`run_report` rebuilds ``figures/*.png`` (with the CSV behind each), ``summary.md`` and
``summary.csv`` from the folder alone, so a copied or renamed folder works. It reads:

* ``results.json``, the results index (:class:`ResultsIndex`) that ``afford experiment`` keeps
  up to date (rewritten atomically at its start and as each job finishes): the seeds, the task
  experiences, the folder of every job, relative to the experiment folder, and ``pending``, the
  job folders not finished yet (a report of an unfinished sweep names them and stops);
* ``experiment.yaml``, the resolved experiment config: its name, representations, reference
  per task and expected splits (:class:`ReportConfig`; other keys are not read);
* the job folders named by the index: ``learning_curve.csv`` and ``state_space.json`` of each
  train run, ``convergence.csv`` of the sparse conditions run (Figure 1).

``afford experiment`` ends by calling :func:`run_report`, so this is the one way figures and
summaries are made. ``afford report EXP --results docs/results.md`` also writes the summary into
a Markdown page between two marker lines (:func:`write_results_page`), leaving the rest of the
page as it is: the repository's measured results are regenerated, not retyped. This module imports nothing from :mod:`afford.experiment`: the experiment
depends on the report, never the reverse.

Results index (``results.json``; ``results.csv`` holds its ``train`` rows as a flat table)::

    {"format": 1,
     "seeds": [0, 1, ...],
     "experiences": {"<task>": <train experiences per run>, ...},          # in task order
     "exploration" | "conditions" | "sparse" | "sparse_conditions":       # the latter two may be null
         {"kind": "simulate" | "conditions", "run_dir": "jobs/exploration", "params": {...}},
     "train": [{"task", "representation", "seed", "run_dir", "experiences",
                "final_return", "states_visited", "splits"}, ...],     # finished train jobs
     "pending": ["jobs/train/forage/acquired/seed-3", ...]}     # unfinished jobs; absent: none

``params`` are the job's parameters with paths inside the experiment written as
``{experiment}/...``; ``final_return`` and ``states_visited`` are the last evaluation point of
``learning_curve.csv``, ``splits`` the number of splits in ``state_space.json``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from rich.console import Console

from afford.config import StrictModel, load_yaml, validate
from afford.errors import AffordError
from afford.figures import band_figure, convergence_figure, state_graph_figure
from afford.io import write_bytes, write_csv, write_json, write_text
from afford.summary import (
    FIG1,
    REACH_CSV_HEADER,
    SUMMARY_CSV_HEADER,
    Curve,
    ExpectedSplit,
    RepSummary,
    Split,
    Targets,
    TaskSummary,
    fig3_name,
    fig4_name,
    graph_name,
    graph_seed,
    reach_csv_rows,
    read_curve,
    summarize_task,
    summary_csv_rows,
    summary_markdown,
    summary_table,
)

RESULTS_JSON = "results.json"
RESULTS_CSV = "results.csv"
RESULTS_FORMAT = 1
EXPERIMENT_YAML = "experiment.yaml"


# ---------------------------------------------------------------------------------------------
# The results index
# ---------------------------------------------------------------------------------------------
def _inside(run_dir: str) -> str:
    p = PurePosixPath(run_dir)
    if p.is_absolute() or ".." in p.parts or "\\" in run_dir or not p.parts:
        raise ValueError("expected a folder inside the experiment folder, relative to it "
                         "with '/' separators")
    return run_dir


#: A job folder, relative to the experiment folder (so a copied or renamed folder works).
RunDir = Annotated[str, AfterValidator(_inside)]


class JobEntry(StrictModel):
    """A job of the index: its stage kind, folder (relative) and parameters."""

    kind: str
    run_dir: RunDir
    params: dict[str, Any] = Field(default_factory=dict)


class TrainEntry(StrictModel):
    """A train-policy job of the index with its final numbers (one row of ``results.csv``)."""

    task: str
    representation: str
    seed: int
    run_dir: RunDir
    experiences: int
    final_return: float
    states_visited: int
    splits: int


class ResultsIndex(StrictModel):
    """``results.json``: what an experiment ran and where its job folders are."""

    format: int = RESULTS_FORMAT
    seeds: list[int] = Field(min_length=1)
    experiences: dict[str, int] = Field(min_length=1)
    exploration: JobEntry
    conditions: JobEntry
    sparse: JobEntry | None = None
    sparse_conditions: JobEntry | None = None
    train: list[TrainEntry]
    #: the folders of the jobs not finished yet (written only when there are any)
    pending: list[RunDir] = Field(default_factory=list)


@dataclass(frozen=True)
class TrainRun:
    """A finished train-policy job, as the experiment hands it to :func:`write_results_index`."""

    task: str
    representation: str
    seed: int
    run_dir: str          # relative to the experiment folder, with '/' separators
    experiences: int


def _train_entry(exp_dir: Path, run: TrainRun) -> TrainEntry:
    folder = exp_dir / run.run_dir
    curve = read_curve(_need(folder / "learning_curve.csv"))
    return TrainEntry(task=run.task, representation=run.representation, seed=run.seed,
                      run_dir=run.run_dir, experiences=run.experiences,
                      final_return=float(curve.returns[-1]),
                      states_visited=int(curve.states[-1]),
                      splits=len(_read_splits(folder / "state_space.json")))


def write_results_index(exp_dir: Path, seeds: Sequence[int], experiences: dict[str, int],
                        exploration: JobEntry, conditions: JobEntry, sparse: JobEntry | None,
                        sparse_conditions: JobEntry | None, train: Sequence[TrainRun],
                        pending: Sequence[str] = (),
                        cache: dict[TrainRun, TrainEntry] | None = None) -> Path:
    """Write ``results.csv`` and then ``results.json`` (each atomically) into ``exp_dir``; the
    final numbers of each (finished) train run are read from its folder, once per run with a
    ``cache``. ``pending``: the folders of the jobs not finished yet. Returns the
    ``results.json``."""
    exp_dir = Path(exp_dir)
    cache = {} if cache is None else cache
    entries = []
    for r in train:
        if r not in cache:
            cache[r] = _train_entry(exp_dir, r)
        entries.append(cache[r])
    index = ResultsIndex(seeds=list(seeds), experiences=dict(experiences),
                         exploration=exploration, conditions=conditions, sparse=sparse,
                         sparse_conditions=sparse_conditions, train=entries,
                         pending=list(pending))
    cols = list(TrainEntry.model_fields)
    write_csv(exp_dir / RESULTS_CSV, cols,
              [[getattr(t, c) for c in cols] for t in index.train])
    data = index.model_dump(mode="json")
    if not index.pending:  # a finished sweep's index is as it always was
        del data["pending"]
    return write_json(exp_dir / RESULTS_JSON, data)


def read_results_index(exp_dir: Path) -> ResultsIndex:
    """The ``results.json`` of an experiment folder (one-line :class:`AffordError` if absent
    or malformed)."""
    path = Path(exp_dir) / RESULTS_JSON
    if not path.is_file():
        raise AffordError(f"{path}: not found; afford experiment writes it when it starts "
                          f"(run it with --out {exp_dir}: finished jobs are skipped)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise AffordError(f"{path}: not a readable JSON file ({e})".splitlines()[0]) from None
    index = validate(ResultsIndex, data, str(path))
    if index.format != RESULTS_FORMAT:
        raise AffordError(f"{path}: expected results index format {RESULTS_FORMAT}, "
                          f"got {index.format}")
    return index


# ---------------------------------------------------------------------------------------------
# experiment.yaml
# ---------------------------------------------------------------------------------------------
class ReportConfig(BaseModel):
    """The keys of ``experiment.yaml``'s ``experiment`` section the report uses."""

    model_config = ConfigDict(extra="ignore")

    name: str
    representations: list[str] = Field(min_length=1)
    reference: dict[str, str] = Field(default_factory=dict)
    expected_splits: dict[str, ExpectedSplit] = Field(default_factory=dict)
    targets: dict[str, Targets] = Field(default_factory=dict)


class _Resolved(BaseModel):
    model_config = ConfigDict(extra="ignore")

    seeds: list[int]
    experiences: dict[str, int]


def read_report_config(exp_dir: Path, index: ResultsIndex) -> ReportConfig:
    """The ``experiment`` section of ``experiment.yaml``, checked against the index."""
    path = Path(exp_dir) / EXPERIMENT_YAML
    data = load_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("experiment"), dict):
        raise AffordError(f"{path}: expected the keys 'experiment' and 'resolved' written by "
                          "afford experiment")
    cfg = validate(ReportConfig, data["experiment"], f"{path}: experiment")
    resolved = validate(_Resolved, data.get("resolved"), f"{path}: resolved")
    if resolved.seeds != index.seeds or resolved.experiences != index.experiences:
        raise AffordError(f"{path}: seeds / experiences differ from {RESULTS_JSON}; the last "
                          f"afford experiment in {exp_dir} did not finish (re-run it)")
    return cfg


# ---------------------------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------------------------
def _need(path: Path) -> Path:
    if not path.is_file():
        raise AffordError(f"{path}: not found (the experiment folder is incomplete)")
    return path


def _read_splits(path: Path) -> list[Split]:
    try:
        ss = json.loads(_need(path).read_text(encoding="utf-8"))
    except ValueError as e:
        raise AffordError(f"{path}: not valid JSON ({e})".splitlines()[0]) from None
    return list(ss.get("splits", []))


def _param(entry: JobEntry, key: str, name: str) -> Any:
    if key not in entry.params:
        raise AffordError(f"{RESULTS_JSON}: {name}.params has no key {key!r}")
    return entry.params[key]


#: The marker lines of the generated part of a results page (``--results``).
RESULTS_BEGIN = "<!-- afford report: generated from here to the end marker; do not edit -->"
RESULTS_END = "<!-- afford report: end -->"


def _shown(p: Path) -> str:
    """A path as a page may print it: as given when relative, else its name (no machine path)."""
    return p.as_posix() if not p.is_absolute() else p.name


def write_results_page(page: Path, summary_md: str, exp_dir: Path) -> Path:
    """Put ``summary_md`` (headings one level down) between the marker lines of ``page``.

    A new page holds only the generated part; an existing one keeps everything outside the
    markers. An existing page without exactly one pair of markers is an error, not replaced."""
    page = Path(page)
    parts = _results_parts(page)
    body = "\n".join("#" + line if line.startswith("#") else line
                     for line in summary_md.rstrip("\n").split("\n"))
    exp = _shown(Path(exp_dir))
    block = (f"{RESULTS_BEGIN}\n\nFrom the experiment folder `{exp}` "
             f"(`afford report {exp} --results {_shown(page)}`).\n\n{body}\n\n{RESULTS_END}")
    if parts is None:
        return write_text(page, block + "\n")
    return write_text(page, parts[0] + block + parts[1])


def _results_parts(page: Path) -> tuple[str, str] | None:
    """The text before and after the generated part of an existing results page (None: a new
    page); a one-line error for a page that cannot hold one."""
    if not page.parent.is_dir():
        raise AffordError(f"{page}: --results: the folder {page.parent} does not exist")
    if not page.exists():
        return None
    if not page.is_file():
        raise AffordError(f"{page}: --results: expected a Markdown file, got a folder")
    try:
        text = page.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise AffordError(f"{page}: --results: cannot read the page ({e})") from None
    if text.count(RESULTS_BEGIN) != 1 or text.count(RESULTS_END) != 1 \
            or text.index(RESULTS_BEGIN) > text.index(RESULTS_END):
        raise AffordError(f"{page}: --results: expected one {RESULTS_BEGIN!r} line and after it "
                          f"one {RESULTS_END!r} line (the generated part); the page is unchanged")
    head, rest = text.split(RESULTS_BEGIN)
    return head, rest.split(RESULTS_END, 1)[1]


def run_report(exp_dir: Path, console: Console | None = None,
               results: Path | None = None) -> Path:
    """Write every figure, ``summary.md`` and ``summary.csv`` of the experiment in ``exp_dir``
    from the folder alone; print the summary table on ``console``; with ``results``, also put
    the summary into that page (:func:`write_results_page`). Returns ``summary.md``."""
    exp_dir = Path(exp_dir)
    if results is not None:
        _results_parts(Path(results))  # a page that cannot take the summary fails first
    index = read_results_index(exp_dir)
    if index.pending:
        n, shown = len(index.pending), ", ".join(index.pending[:3])
        raise AffordError(f"{exp_dir}: the experiment is not finished: {n} job(s) missing "
                          f"({shown}{', ...' if n > 3 else ''}); run afford experiment --out "
                          f"{exp_dir} again to finish them (finished jobs are skipped)")
    cfg = read_report_config(exp_dir, index)
    train = {(t.task, t.representation, t.seed): t for t in index.train}
    figs = exp_dir / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    n_figs = 0
    if index.sparse_conditions is not None:
        conv = _need(exp_dir / index.sparse_conditions.run_dir / "convergence.csv")
        write_bytes(figs / f"{FIG1}.csv", conv.read_bytes())
        convergence_figure(conv, figs / f"{FIG1}.png")
        n_figs += 1

    tasks: list[TaskSummary] = []
    for task, experiences in index.experiences.items():
        curves: dict[str, list[Curve]] = {}
        splits: dict[str, list[list[Split]]] = {}
        folders: dict[tuple[str, int], Path] = {}
        # the configured representations, then rows the experiment added for this task (e.g.
        # acquired@5000: acquired over conditions from a larger exploration log)
        extra = [t.representation for t in index.train if t.task == task
                 and t.representation not in cfg.representations]
        for rep in [*cfg.representations, *dict.fromkeys(extra)]:
            curves[rep], splits[rep] = [], []
            for s in index.seeds:
                entry = train.get((task, rep, s))
                if entry is None:
                    raise AffordError(f"{exp_dir / RESULTS_JSON}: no train job for task {task}, "
                                      f"representation {rep}, seed {s}")
                folder = folders[(rep, s)] = exp_dir / entry.run_dir
                curves[rep].append(read_curve(_need(folder / "learning_curve.csv")))
                splits[rep].append(_read_splits(folder / "state_space.json"))
        band_figure(curves, "states", task, figs / f"{fig3_name(task)}.png",
                    figs / f"{fig3_name(task)}.csv")
        band_figure(curves, "return", task, figs / f"{fig4_name(task)}.png",
                    figs / f"{fig4_name(task)}.csv")
        n_figs += 2
        ref_rep = cfg.reference.get(task, "best")
        expected = cfg.expected_splits.get(task)
        rows, ref_name = summarize_task(task, curves, splits, ref_rep, expected)
        seed = None
        if "acquired" in cfg.representations:
            seed = graph_seed(index.seeds, task, splits["acquired"], expected)
            state_graph_figure(folders[("acquired", seed)] / "state_space.json",
                               figs / f"{graph_name(task)}.png", figs / f"{graph_name(task)}.csv",
                               f"Acquired state space and policy, task {task}, seed {seed} "
                               "(cf. paper Figure 2(b))")
            n_figs += 1
        tasks.append(TaskSummary(task, experiences, rows, ref_rep, ref_name, expected, seed,
                                 cfg.targets.get(task)))

    md = summary_markdown(
        cfg.name, index.seeds, _param(index.exploration, "experiences", "exploration"),
        _param(index.exploration, "policy", "exploration"), index.conditions.run_dir,
        cfg.representations, tasks, figure1=index.sparse_conditions is not None)
    out = write_text(exp_dir / "summary.md", md)
    all_rows: list[RepSummary] = [r for ts in tasks for r in ts.rows]
    write_csv(exp_dir / "summary.csv", SUMMARY_CSV_HEADER, summary_csv_rows(all_rows))
    write_csv(exp_dir / "reach.csv", REACH_CSV_HEADER, reach_csv_rows(all_rows, index.seeds))
    if results is not None:
        write_results_page(results, md, exp_dir)
    if console is not None:
        console.print(summary_table(all_rows))
        console.print(f"wrote {out}, {exp_dir / 'summary.csv'} and {n_figs} figures "
                      f"(PNG + CSV) in {figs}")
    return out


__all__ = ["RESULTS_CSV", "RESULTS_JSON", "JobEntry", "ReportConfig", "ResultsIndex",
           "TrainEntry", "TrainRun", "read_results_index", "run_report", "write_results_index",
           "write_results_page"]
