"""``afford experiment``: the paper's comparison (section 4) as one resumable sweep.

An experiment config (``configs/experiments/*.yaml``, model :class:`ExperimentConfig`) names a
world, the exploration run, the tasks, the representations and the seeds. The sweep is a set of
*jobs*, each an ordinary run folder of one pipeline stage, run in three dependency stages:

1. ``exploration`` (``afford simulate``, random policy, foraging world) and ``sparse``
   (``afford simulate`` in the sparse world, for Figure 1);
2. ``conditions`` (``afford learn-conditions`` on the exploration log);
3. every ``train/<task>/<representation>/seed-<k>`` (``afford train-policy`` over the learned
   conditions — the same conditions for every task: no relearning) and ``sparse-conditions``
   (``afford learn-conditions --convergence`` on the sparse log, Figure 1).

Jobs run through a :class:`Backend` (``map(fn, jobs)`` yielding results as they finish):
:class:`LocalProcessBackend` (worker processes, ``forkserver``/``spawn`` context) or
:class:`SerialBackend` (in process). A cluster engine only has to implement the same ``map``.

A job is finished when its outputs exist and its ``done.json`` marker, written atomically after
everything else, records the same job parameters; a re-run with the same folder skips finished
jobs and starts unfinished ones from scratch. Afterwards :mod:`afford.figures` writes the
figures (PNG + the CSV behind each) and ``summary.md`` / ``summary.csv``.

Folder layout::

    DIR/experiment.yaml                     resolved experiment config
    DIR/jobs/exploration/                   simulate run (experiences.mcap)
    DIR/jobs/conditions/                    conditions.yaml learned from it
    DIR/jobs/sparse/, DIR/jobs/sparse-conditions/   Figure 1 (convergence.csv/png)
    DIR/jobs/train/<task>/<rep>/seed-<k>/   train-policy run folders
    DIR/figures/*.png, *.csv                Figures 1, 3, 4 and the acquired state graph
    DIR/summary.md, DIR/summary.csv
"""

from __future__ import annotations

import io
import multiprocessing
import os
import re
import shutil
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol, TypeVar

from pydantic import Field, field_validator, model_validator
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from afford.config import CONFIG_DIR, StrictModel, dump_config, load_yaml, validate
from afford.errors import AffordError, ConfigError
from afford.io import write_json, write_yaml

J = TypeVar("J")
R = TypeVar("R")

DONE = "done.json"


# ---------------------------------------------------------------------------------------------
# Config
# ---------------------------------------------------------------------------------------------
class ExplorationConfig(StrictModel):
    """The exploration ``simulate`` run the conditions are learned from."""

    experiences: int = Field(2000, ge=1, description="experiences of the exploration run")
    seed: int = Field(0, ge=0, description="seed of layouts and the random policy")
    policy: Literal["random", "expert"] = "random"


class Figure1Config(StrictModel):
    """The sparse-world run whose find predictor convergence is Figure 1."""

    enabled: bool = True
    world: Path = Field(CONFIG_DIR / "world" / "sparse.yaml")
    experiences: int = Field(2000, ge=1)
    seed: int = Field(0, ge=0)


class FullConfig(StrictModel):
    """Bigger sizes used with ``--full``; ``null`` keeps the default value."""

    seeds: int | None = Field(None, ge=1)
    experiences: int | None = Field(None, ge=1, description="at least this many task experiences "
                                                          "per run (a task asking for more keeps its own)")
    exploration_experiences: int | None = Field(None, ge=1)
    figure1_experiences: int | None = Field(None, ge=1)


class ExpectedSplit(StrictModel):
    """The task-specific split a task is built to need; the summary counts the seeds whose
    acquired run made one that matches every given field (unset fields match anything)."""

    action: Literal["find", "goto", "pick", "drop"] | None = Field(
        None, description="action whose experiences E_{a,s} the split bipartitions")
    kind: Literal["value", "reinforcement"] | None = Field(
        None, description="value (eq. 13) or reinforcement (eq. 14) interval bipartition")
    feature: str | None = Field(None, description="feature the split rule must test")

    @field_validator("feature")
    @classmethod
    def _feature(cls, v: str | None) -> str | None:
        from afford.conditions.features import SNAPSHOT_SPACE

        if v is not None and v not in SNAPSHOT_SPACE.names:
            raise ValueError(f"expected a feature name, one of {list(SNAPSHOT_SPACE.names)}")
        return v

    def matches(self, split: dict[str, Any]) -> bool:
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


class ExperimentConfig(StrictModel):
    """One comparison: world, exploration, tasks x representations x seeds, and figure sizes."""

    name: str = "paper"
    world: Path = Field(CONFIG_DIR / "world" / "foraging.yaml")
    conditions: Path = Field(CONFIG_DIR / "conditions.yaml")
    exploration: ExplorationConfig = Field(default_factory=ExplorationConfig)
    figure1: Figure1Config = Field(default_factory=Figure1Config)
    tasks: list[Path] = Field(default_factory=lambda: [CONFIG_DIR / "tasks" / "forage.yaml"],
                              min_length=1)
    reference: dict[str, str] = Field(default_factory=lambda: {"forage": "expert"})
    expected_splits: dict[str, ExpectedSplit] = Field(
        default_factory=dict, description="per task name: the split it is built to need")
    representations: list[str] = Field(
        default_factory=lambda: ["acquired", "expert", "discretized:1", "discretized:10",
                                 "discretized:50", "discretized:100"], min_length=1)
    seeds: int = Field(5, ge=1)
    seed_base: int = Field(0, ge=0)
    experiences: int | None = Field(None, ge=1)
    full: FullConfig = Field(default_factory=FullConfig)

    @field_validator("representations")
    @classmethod
    def _reps(cls, v: list[str]) -> list[str]:
        from afford.policy.states import parse_spec

        out = []
        for s in v:
            try:
                parse_spec(s)
            except AffordError as e:
                raise ValueError(str(e)) from None
            out.append(s.strip())
        if len(set(out)) != len(out):
            raise ValueError(f"expected distinct representations, got {v}")
        return out

    @model_validator(mode="after")
    def _refs(self) -> ExperimentConfig:
        for task, rep in self.reference.items():
            if rep != "best" and rep not in self.representations:
                raise ValueError(f"reference.{task}: expected 'best' or one of "
                                 f"{self.representations}, got {rep!r}")
        return self


def load_experiment(path: Path | str) -> ExperimentConfig:
    """Load an experiment config; relative paths are relative to the config file's folder.

    Every referenced world / task / conditions config is loaded too, so a bad one fails here
    with a one-line :class:`ConfigError` before any job starts.
    """
    path = Path(path)
    data = load_yaml(path)
    cfg = validate(ExperimentConfig, data, str(path))
    base = path.resolve().parent

    def res(p: Path) -> Path:
        return p if p.is_absolute() else (base / p).resolve()

    cfg.world = res(cfg.world)
    cfg.conditions = res(cfg.conditions)
    cfg.figure1.world = res(cfg.figure1.world)
    cfg.tasks = [res(t) for t in cfg.tasks]
    check_referenced(cfg, str(path))
    return cfg


def check_referenced(cfg: ExperimentConfig, source: str) -> None:
    """Load every config file the experiment names (one-line errors), check task names."""
    from afford.conditions.learn import ConditionsConfig
    from afford.config import load_config, load_world
    from afford.policy.learner import load_task

    load_world(cfg.world)
    load_config(ConditionsConfig, cfg.conditions)
    if cfg.figure1.enabled:
        load_world(cfg.figure1.world)
    names = [load_task(t).name for t in cfg.tasks]
    if len(set(names)) != len(names):
        raise ConfigError(f"{source}: key 'tasks': expected tasks with distinct names, got {names}")
    for key in ("reference", "expected_splits"):
        for t in getattr(cfg, key):
            if t not in names:
                raise ConfigError(f"{source}: key '{key}.{t}': expected one of the task names "
                                  f"{names}")


# ---------------------------------------------------------------------------------------------
# Jobs
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    """One stage run: ``kind`` in simulate | conditions | train, its folder and parameters."""

    kind: str
    name: str
    run_dir: str
    params: dict[str, Any] = field(hash=False, default_factory=dict)

    @property
    def path(self) -> Path:
        return Path(self.run_dir)


@dataclass
class JobResult:
    job: Job
    ok: bool
    seconds: float
    skipped: bool = False
    error: str = ""
    info: dict[str, Any] = field(default_factory=dict)


OUTPUTS: dict[str, tuple[str, ...]] = {
    "simulate": ("experiences.mcap", "config.yaml"),
    "conditions": ("conditions.yaml",),
    "conditions+convergence": ("conditions.yaml", "convergence.csv", "convergence.png"),
    "train": ("learning_curve.csv", "state_space.json", "policy.yaml", "config.yaml"),
}


def _outputs(job: Job) -> tuple[str, ...]:
    if job.kind == "conditions" and job.params.get("convergence"):
        return OUTPUTS["conditions+convergence"]
    return OUTPUTS[job.kind]


def _portable(job: Job) -> dict[str, Any]:
    """``job.params`` with paths inside the experiment folder written relative to it
    (``{experiment}/jobs/...``), so a moved or renamed experiment folder still resumes."""
    root = next((p.parent for p in job.path.resolve().parents if p.name == "jobs"), None)
    if root is None:
        return job.params
    prefix = str(root) + os.sep

    def conv(v: Any) -> Any:
        if isinstance(v, str) and v.startswith(prefix):
            return "{experiment}/" + v[len(prefix):].replace(os.sep, "/")
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, list):
            return [conv(x) for x in v]
        return v

    return conv(job.params)


def is_done(job: Job) -> bool:
    """Finished: the ``done.json`` marker holds the same parameters and every output exists."""
    import json

    marker = job.path / DONE
    if not marker.is_file():
        return False
    try:
        done = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    # markers written before paths were stored relative to the experiment hold absolute ones
    if done.get("kind") != job.kind or done.get("params") not in (_portable(job), job.params):
        return False
    return all((job.path / f).is_file() and (job.path / f).stat().st_size > 0
               for f in _outputs(job))


def run_job(job: Job) -> JobResult:
    """Run one job in this process (the function the backends map); never raises."""
    t0 = time.perf_counter()
    try:
        info = _run(job)
    except BaseException as e:  # noqa: BLE001 - reported back to the experiment
        if isinstance(e, KeyboardInterrupt):
            raise
        msg = f"{type(e).__name__}: {e}".splitlines()[0]
        try:
            job.path.mkdir(parents=True, exist_ok=True)
            (job.path / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        except OSError:
            pass
        return JobResult(job, ok=False, seconds=time.perf_counter() - t0, error=msg)
    secs = time.perf_counter() - t0
    write_json(job.path / DONE, {"kind": job.kind, "name": job.name, "params": _portable(job),
                                 "seconds": round(secs, 3), "info": info,
                                 "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
    return JobResult(job, ok=True, seconds=secs, info=info)


def _run(job: Job) -> dict[str, Any]:
    from afford.config import load_config, load_world

    p = job.params
    run_dir = job.path
    if run_dir.exists():  # an unfinished earlier attempt: start from scratch
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    quiet = Console(file=io.StringIO())
    if job.kind == "simulate":
        from afford.simulate import run_simulate

        s = run_simulate(load_world(p["world"]), run_dir, experiences=p["experiences"],
                         seed=p["seed"], policy=p["policy"], console=quiet, progress=False)
        return {"experiences": s.experiences, "episodes": s.episodes}
    if job.kind == "conditions":
        from afford.conditions.learn import ConditionsConfig, run_learn_conditions

        cfg = load_config(ConditionsConfig, p["config"])
        run_learn_conditions(cfg, [Path(p["log"])], run_dir / "conditions.yaml",
                             convergence=bool(p.get("convergence")), console=None)
        return {}
    if job.kind == "train":
        from afford.policy.learner import load_task, run_train_policy

        res = run_train_policy(load_world(p["world"]), load_task(p["task"]), run_dir,
                               representation=p["representation"],
                               conditions=Path(p["conditions"]) if p["conditions"] else None,
                               experiences=p["experiences"], seed=p["seed"], console=quiet,
                               progress=False)
        last = res.curve[-1]
        return {"final_return": last.eval_return, "states_visited": last.states_visited,
                "splits": len(res.splits)}
    raise AffordError(f"unknown job kind {job.kind!r}")


# ---------------------------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------------------------
class Backend(Protocol):
    """Runs independent jobs; yields each result as soon as it is available (any order)."""

    workers: int

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]: ...

    def close(self) -> None: ...


class SerialBackend:
    """Runs jobs one after the other in this process (tests, debugging)."""

    workers = 1

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]:
        for j in jobs:
            yield fn(j)

    def close(self) -> None:
        pass


class LocalProcessBackend:
    """Runs jobs in ``workers`` local processes (``forkserver`` where available, else ``spawn``).

    One pool serves every ``map`` call until :meth:`close`. Worker processes get single-threaded
    BLAS so that ``workers`` processes use ``workers`` cores.
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._pool: ProcessPoolExecutor | None = None

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
            for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
                os.environ.setdefault(var, "1")  # inherited by the workers
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        return self._pool

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]:
        if not jobs:
            return
        pool = self._get_pool()
        pending: set[Future[R]] = {pool.submit(fn, j) for j in jobs}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        except BaseException:
            for f in pending:
                f.cancel()
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def make_backend(workers: int | None) -> Backend:
    """``workers == 1``: :class:`SerialBackend`; otherwise :class:`LocalProcessBackend`."""
    if workers is not None and workers < 1:
        raise AffordError(f"--workers: expected >= 1, got {workers}")
    if workers == 1:
        return SerialBackend()
    return LocalProcessBackend(workers)


# ---------------------------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------------------------
def rep_dirname(rep: str) -> str:
    """Folder name of a representation spec (``discretized:10`` -> ``discretized-10``)."""
    return rep.replace(":", "-")


@dataclass
class Plan:
    """Resolved sizes and the jobs of every stage."""

    seeds: list[int]
    experiences: dict[str, int]            # task name -> train experiences
    task_files: dict[str, Path]            # task name -> task config
    stages: list[list[Job]]
    train: dict[tuple[str, str, int], Job]  # (task, rep, seed) -> job
    exploration: Job
    conditions: Job
    sparse_conditions: Job | None

    @property
    def jobs(self) -> list[Job]:
        return [j for s in self.stages for j in s]


def plan_experiment(cfg: ExperimentConfig, run_dir: Path, seeds: int | None = None,
                    full: bool = False) -> Plan:
    """The jobs of ``cfg`` in ``run_dir`` (nothing is run)."""
    from afford.policy.learner import load_task

    f = cfg.full if full else FullConfig()
    n_seeds = seeds if seeds is not None else (f.seeds or cfg.seeds)
    if n_seeds < 1:
        raise AffordError(f"--seeds: expected >= 1, got {n_seeds}")
    jobs_dir = Path(run_dir).resolve() / "jobs"
    expl = Job("simulate", "exploration", str(jobs_dir / "exploration"), {
        "world": str(cfg.world), "policy": cfg.exploration.policy, "seed": cfg.exploration.seed,
        "experiences": f.exploration_experiences or cfg.exploration.experiences})
    cond = Job("conditions", "conditions", str(jobs_dir / "conditions"), {
        "config": str(cfg.conditions), "log": str(expl.path / "experiences.mcap"),
        "convergence": False, "after": expl.params})
    stages: list[list[Job]] = [[expl], [cond], []]
    sparse_cond = None
    if cfg.figure1.enabled:
        sp = Job("simulate", "sparse", str(jobs_dir / "sparse"), {
            "world": str(cfg.figure1.world), "policy": "random", "seed": cfg.figure1.seed,
            "experiences": f.figure1_experiences or cfg.figure1.experiences})
        sparse_cond = Job("conditions", "sparse-conditions", str(jobs_dir / "sparse-conditions"),
                          {"config": str(cfg.conditions), "log": str(sp.path / "experiences.mcap"),
                           "convergence": True, "after": sp.params})
        stages[0].append(sp)
        stages[2].append(sparse_cond)
    seed_list = [cfg.seed_base + k for k in range(n_seeds)]
    exps: dict[str, int] = {}
    files: dict[str, Path] = {}
    train: dict[tuple[str, str, int], Job] = {}
    reps = cfg.representations
    for tpath in cfg.tasks:
        task = load_task(tpath)
        n = cfg.experiences or task.learning.experiences
        if f.experiences:  # --full: at least this many (forage-red's 1000 stays 1000)
            n = max(n, f.experiences)
        exps[task.name], files[task.name] = n, tpath
        for rep in reps:
            for s in seed_list:
                j = Job("train", f"{task.name}/{rep}/seed-{s}",
                        str(jobs_dir / "train" / task.name / rep_dirname(rep) / f"seed-{s}"), {
                            "world": str(cfg.world), "task": str(tpath), "representation": rep,
                            "conditions": str(cond.path / "conditions.yaml")
                            if rep == "acquired" else None,
                            "experiences": n, "seed": s,
                            "after": cond.params if rep == "acquired" else None})
                train[(task.name, rep, s)] = j
                stages[2].append(j)
    # the convergence run and the acquired runs are the slowest: submit them first (stable)
    stages[2].sort(key=lambda j: not (j.kind == "conditions"
                                      or j.params.get("representation") == "acquired"))
    return Plan(seeds=seed_list, experiences=exps, task_files=files, stages=stages, train=train,
                exploration=expl, conditions=cond, sparse_conditions=sparse_cond)


@dataclass
class ExperimentResult:
    run_dir: Path
    plan: Plan
    results: list[JobResult]
    seconds: float
    summary: Path | None = None

    @property
    def ran(self) -> int:
        return sum(1 for r in self.results if not r.skipped)

    @property
    def skipped(self) -> int:
        return sum(1 for r in self.results if r.skipped)


def run_experiment(cfg: ExperimentConfig, run_dir: Path, workers: int | None = None,
                   seeds: int | None = None, full: bool = False, console: Console | None = None,
                   backend: Backend | None = None, progress: bool = True) -> ExperimentResult:
    """Run (or resume) the experiment in ``run_dir``; write figures, summary.md and summary.csv."""
    from afford.figures import write_figures_and_summary

    console = console or Console()
    t0 = time.perf_counter()
    run_dir = Path(run_dir)
    plan = plan_experiment(cfg, run_dir, seeds=seeds, full=full)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_yaml(run_dir / "experiment.yaml",
               {"experiment": dump_config(cfg), "resolved": {
                   "seeds": plan.seeds, "experiences": plan.experiences, "full": full}},
               header="# resolved config of this afford experiment run")
    own_backend = backend is None
    be = backend if backend is not None else make_backend(workers)
    results: list[JobResult] = []
    failed: list[JobResult] = []
    prog = Progress(TextColumn("experiment {task.description}"), BarColumn(),
                    MofNCompleteColumn(), TextColumn("{task.fields[info]}"), TimeElapsedColumn(),
                    console=console, disable=not progress, transient=False)
    try:
        with prog:
            bar = prog.add_task(cfg.name, total=len(plan.jobs), info="")
            for stage in plan.stages:
                todo = []
                for j in stage:
                    if is_done(j):
                        results.append(JobResult(j, ok=True, seconds=0.0, skipped=True))
                        prog.advance(bar)
                    else:
                        todo.append(j)
                if failed:  # a later stage depends on the failed one
                    break
                for r in be.map(run_job, todo):
                    results.append(r)
                    if not r.ok:
                        failed.append(r)
                    prog.advance(bar)
                    prog.update(bar, info=f"{r.job.name} {'ok' if r.ok else 'FAILED'} "
                                          f"({r.seconds:.1f} s)")
    finally:
        if own_backend:
            be.close()
    if failed:
        first = failed[0]
        raise AffordError(f"{len(failed)} experiment job(s) failed; first: {first.job.name}: "
                          f"{first.error} (traceback in {first.job.path / 'error.txt'}); "
                          f"re-run with --out {run_dir} to resume")
    summary = write_figures_and_summary(plan, run_dir, cfg, console=console)
    secs = time.perf_counter() - t0
    res = ExperimentResult(run_dir, plan, results, secs, summary)
    console.print(f"{res.ran} job(s) run, {res.skipped} skipped (finished earlier); "
                  f"{secs:.1f} s wall; wrote {summary} and {run_dir / 'figures'}")
    return res


__all__ = ["Backend", "ExperimentConfig", "ExperimentResult", "Job", "JobResult",
           "LocalProcessBackend", "SerialBackend", "is_done", "load_experiment", "make_backend",
           "plan_experiment", "run_experiment", "run_job"]
