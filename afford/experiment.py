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

Jobs run through a :class:`~afford.backends.Backend` chosen by name (``local``: worker
processes; ``serial``: in process; ``ray``: Ray tasks on a local instance or a cluster; see
:mod:`afford.backends`).

A re-run with the same folder skips finished jobs (:func:`afford.jobs.is_done`) and starts
unfinished ones from scratch. The results index (``results.json`` / ``results.csv``, see
:mod:`afford.report`) is written at the start and rewritten atomically as each job finishes,
the unfinished jobs listed as ``pending``; once every job has finished,
:func:`afford.report.run_report` makes the figures (PNG + the CSV behind each) and
``summary.md`` / ``summary.csv`` from the folder alone (``afford report DIR`` does the same).

Size: over 400 lines (the config models, the planning, :func:`run_job` / ``_run`` and the sweep
loop share the job parameters' layout, so they stay together; the backends, job markers,
report, tables and figures are in their own modules.)

Folder layout::

    DIR/experiment.yaml                     resolved experiment config
    DIR/jobs/exploration/                   simulate run (experiences.mcap)
    DIR/jobs/conditions/                    conditions.yaml learned from it
    DIR/jobs/sparse/, DIR/jobs/sparse-conditions/   Figure 1 (convergence.csv/png)
    DIR/jobs/train/<task>/<rep>/seed-<k>/   train-policy run folders
    DIR/results.json, DIR/results.csv       results index: every job folder (relative), final numbers
    DIR/figures/*.png, *.csv                Figures 1, 3, 4 and the acquired state graph
    DIR/summary.md, DIR/summary.csv
"""

from __future__ import annotations

import io
import shutil
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator
from rich.console import Console
from rich.table import Table

from afford.backends import Backend, LocalProcessBackend, SerialBackend, make_backend
from afford.config import StrictModel, dump_config, key_error, load_yaml, validate
from afford.constants import MAX_LOG_EXPERIENCES, MAX_SEED, MAX_SEEDS, MAX_TASK_EXPERIENCES
from afford.errors import AffordError, ConfigError
from afford.io import write_yaml
from afford.jobs import DONE, Job, JobResult, is_done, mark_done, portable_params
from afford.progress import progress_bar
from afford.report import (
    RESULTS_CSV,
    RESULTS_JSON,
    JobEntry,
    TrainEntry,
    TrainRun,
    run_report,
    write_results_index,
)
from afford.resources import config_dir, config_path
from afford.runs import check_resumable_dir, folder_lock
from afford.summary import ExpectedSplit, Targets

# ---------------------------------------------------------------------------------------------
# Config
# ---------------------------------------------------------------------------------------------
#: Bounds of the experiment's sizes: exploration / sparse logs (shipped 2000, --full 5000),
#: task experiences per run (shipped 300-1000; as a task's learning.experiences), seeds per
#: (task, representation) (shipped 5, --full 10): the CLI's bounds too (afford.constants); and
#: the jobs of one sweep (shipped 90).
MAX_JOBS = 100_000
#: Rows of the live table of finished jobs (the latest ones).
TABLE_ROWS = 12


class ExplorationConfig(StrictModel):
    """The exploration ``simulate`` run the conditions are learned from."""

    experiences: int = Field(2000, ge=1, le=MAX_LOG_EXPERIENCES,
                             description=f"experiences of the exploration run; "
                                         f"[1, {MAX_LOG_EXPERIENCES}]")
    seed: int = Field(0, ge=0, le=MAX_SEED,
                      description="seed of layouts and the random policy; [0, 2^63 - 1]")
    policy: Literal["random", "expert"] = "random"
    task: Path | None = Field(None, description="the exploration task (episode rules of "
                                                "exploration runs); null: the world's own")


class Figure1Config(StrictModel):
    """The sparse-world run whose find predictor convergence is Figure 1."""

    enabled: bool = True
    world: Path = Field(default_factory=lambda: config_path("world/sparse"))
    experiences: int = Field(2000, ge=1, le=MAX_LOG_EXPERIENCES,
                             description=f"experiences of the sparse run; "
                                         f"[1, {MAX_LOG_EXPERIENCES}]")
    seed: int = Field(0, ge=0, le=MAX_SEED, description="[0, 2^63 - 1]")


class LabellingConfig(StrictModel):
    """A second labelling: ``acquired`` also learned over conditions from an exploration log of
    another size (same world, task, policy and seed as ``exploration``), in its own row
    ``acquired@<experiences>``. With the shipped drive goto.ind is learned from 2000 experiences
    as Table 1's ``visible(x)``, from 5000 as ``distance(x) > 9.30`` with an undetermined band
    (the same partition); the drive before gave ``distance(x) <= 281.6`` from 2000 (CHANGELOG.md)."""

    experiences: int = Field(ge=1, le=MAX_LOG_EXPERIENCES,
                             description=f"experiences of this exploration log; "
                                         f"[1, {MAX_LOG_EXPERIENCES}]")
    tasks: list[str] | None = Field(None, min_length=1, max_length=100,
                                    description="task names that get the row (null: every task)")
    # reuse (docs/planning.md, configs/experiments/reuse.yaml): where the log comes from
    name: str | None = Field(None, pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$",
                             description="the row is acquired@<name> (default: the size)")
    world: Path | None = Field(None, description="world of this log (default: the experiment's)"
                                                 "; a world of the same kind")
    own: bool = Field(False, description="each task's own log: simulated with the task's file "
                                         "(its rules and rewards, random policy) instead of "
                                         "exploration.task, conditions learned per task")

    @property
    def row(self) -> str:
        """The name after ``acquired@`` (and after ``exploration@`` / ``conditions@``)."""
        if self.name is not None:
            return self.name
        return str(self.experiences) + ("-own" if self.own else "") + (
            f"-{self.world.stem}" if self.world is not None else "")

    @property
    def same_log(self) -> bool:
        """Only the size differs from the main exploration log's."""
        return self.world is None and not self.own


class FullConfig(StrictModel):
    """Bigger sizes used with ``--full``; ``null`` keeps the default value."""

    seeds: int | None = Field(None, ge=1, le=MAX_SEEDS, description="[1, 1000]")
    experiences: int | None = Field(None, ge=1, le=MAX_TASK_EXPERIENCES,
                                    description="at least this many task experiences per run (a "
                                                "task asking for more keeps its own); [1, 100000]")
    exploration_experiences: int | None = Field(None, ge=1, le=MAX_LOG_EXPERIENCES,
                                                description=f"[1, {MAX_LOG_EXPERIENCES}]")
    figure1_experiences: int | None = Field(None, ge=1, le=MAX_LOG_EXPERIENCES,
                                            description=f"[1, {MAX_LOG_EXPERIENCES}]")
    labellings: list[LabellingConfig] | None = Field(None, max_length=10,
                                                     description="replaces 'labellings'")


class ExperimentConfig(StrictModel):
    """One comparison: world, exploration, tasks x representations x seeds, and figure sizes."""

    name: str = "paper"
    world: Path = Field(default_factory=lambda: config_path("world/foraging"))
    conditions: Path = Field(default_factory=lambda: config_path("conditions"))
    exploration: ExplorationConfig = Field(default_factory=ExplorationConfig)
    figure1: Figure1Config = Field(default_factory=Figure1Config)
    tasks: list[Path] = Field(default_factory=lambda: [config_path("tasks/forage")],
                              min_length=1, max_length=100)
    reference: dict[str, str] = Field(
        default_factory=dict, description="per task name: the representation whose mean final "
                                          "return is the reference (unlisted: 'best')")
    expected_splits: dict[str, ExpectedSplit] = Field(
        default_factory=dict, description="per task name: the split it is built to need")
    targets: dict[str, Targets] = Field(
        default_factory=dict, description="per task name: the checks summary.md writes")
    representations: list[str] = Field(
        default_factory=lambda: ["acquired", "expert", "discretized:1", "discretized:10",
                                 "discretized:50", "discretized:100"], min_length=1,
        max_length=100)
    seeds: int = Field(5, ge=1, le=MAX_SEEDS, description="seeds per (task, representation); "
                                                         "[1, 1000]")
    seed_base: int = Field(0, ge=0, le=MAX_SEED - MAX_SEEDS,
                           description="first seed; [0, 2^63 - 1001] so every seed is a 63-bit int")
    experiences: int | None = Field(None, ge=1, le=MAX_TASK_EXPERIENCES,
                                    description="task experiences per train run (null: the "
                                                "task's); [1, 100000]")
    labellings: list[LabellingConfig] = Field(
        default_factory=list, max_length=10,
        description="acquired also over conditions from exploration logs of these sizes")
    full: FullConfig = Field(default_factory=FullConfig)

    @model_validator(mode="after")
    def _jobs(self) -> ExperimentConfig:
        seeds = max(self.seeds, self.full.seeds or 0)
        labelled = max(len(self.labellings), len(self.full.labellings or []))
        jobs = len(self.tasks) * (len(self.representations) + labelled) * seeds
        if jobs > MAX_JOBS:
            raise key_error("seeds", f"tasks x representations x seeds must be <= {MAX_JOBS} "
                                     f"train jobs, got {len(self.tasks)} x "
                                     f"{len(self.representations)} x {seeds}")
        return self

    @field_validator("representations")
    @classmethod
    def _reps(cls, v: list[str]) -> list[str]:
        # the world decides which specs exist: check_referenced checks them against it
        out = [s.strip() for s in v]
        if not all(out):
            raise ValueError(f"expected representation specs (kind[:argument]), got {v}")
        if len(set(out)) != len(out):
            raise ValueError(f"expected distinct representations, got {v}")
        return out


def resolve_ref(base: Path, p: Path) -> Path:
    """A path named in an experiment (or suite) config in folder ``base``: relative paths are
    relative to it; an edited copy of a shipped config keeps referring to the shipped files."""
    if p.is_absolute():
        return p
    q = (base / p).resolve()
    if not q.exists():
        shipped = (config_dir() / "experiments" / p).resolve()
        if shipped.exists():
            return shipped
    return q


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
        return resolve_ref(base, p)

    cfg.world = res(cfg.world)
    cfg.conditions = res(cfg.conditions)
    cfg.figure1.world = res(cfg.figure1.world)
    if cfg.exploration.task is None:
        from afford.tasks import world_task
        from afford.worlds import load_world_config

        cfg.exploration.task = world_task(load_world_config(cfg.world), "explore")
    cfg.exploration.task = res(cfg.exploration.task)
    cfg.tasks = [res(t) for t in cfg.tasks]
    for lab in cfg.labellings + (cfg.full.labellings or []):
        if lab.world is not None:
            lab.world = res(lab.world)
    check_referenced(cfg, str(path))
    return cfg


def check_referenced(cfg: ExperimentConfig, source: str) -> None:
    """Load every config file the experiment names and check the names it uses against them:
    representations and expected-split skills / features against the world kind, task names
    (one-line :class:`ConfigError`)."""
    from afford.learn_conditions import load_ga_config
    from afford.policy.states import build_representation, check_spec
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_cfg = load_world_config(cfg.world)
    kind = kind_of(world_cfg)
    for rep in cfg.representations:
        try:
            rkind, arg = check_spec(rep, kind)
            if rkind != "acquired" or arg is not None:  # acquired needs learned conditions
                build_representation(rep, kind, world_cfg)
        except AffordError as e:
            raise ConfigError(f"{source}: key 'representations': {e}") from None
    for task, rep in cfg.reference.items():
        if rep != "best" and rep not in cfg.representations:
            raise ConfigError(f"{source}: key 'reference.{task}': expected 'best' or one of "
                              f"{cfg.representations}, got {rep!r}")
    load_ga_config(cfg.conditions)
    load_task(cfg.exploration.task, kind)
    if cfg.figure1.enabled:
        load_task(cfg.exploration.task, kind_of(load_world_config(cfg.figure1.world)))
    names = [load_task(t, kind).name for t in cfg.tasks]
    if len({n.casefold() for n in names}) != len(names):  # their job folders must differ, also
        raise ConfigError(f"{source}: key 'tasks': expected tasks with distinct names (ignoring "
                          f"case: they name job folders), got {names}")  # on macOS / Windows
    for key, lab in [(f"labellings[{i}].tasks", x) for i, x in enumerate(cfg.labellings)] + [
            (f"full.labellings[{i}].tasks", x) for i, x in enumerate(cfg.full.labellings or [])]:
        for t in lab.tasks or []:
            if t not in names:
                raise ConfigError(f"{source}: key '{key}': expected task names from {names}, "
                                  f"got {t!r}")
        if lab.world is not None and kind_of(load_world_config(lab.world)).name != kind.name:
            raise ConfigError(f"{source}: key '{key.removesuffix('.tasks')}.world': expected a "
                              f"world of kind {kind.name!r} (the conditions are used in "
                              f"{cfg.world}), got {lab.world}")
    for key in ("reference", "expected_splits", "targets"):
        for t in getattr(cfg, key):
            if t not in names:
                raise ConfigError(f"{source}: key '{key}.{t}': expected one of the task names "
                                  f"{names}")
    for t, split in cfg.expected_splits.items():  # skill and feature names of the world
        for key, value, choices in (("action", split.action, kind.skills),
                                    ("feature", split.feature, kind.language.names)):
            if value is not None and value not in choices:
                raise ConfigError(f"{source}: key 'expected_splits.{t}.{key}': expected one of "
                                  f"{list(choices)}, got {value!r}")


# ---------------------------------------------------------------------------------------------
# Running one job
# ---------------------------------------------------------------------------------------------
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
    mark_done(job, secs, info)
    return JobResult(job, ok=True, seconds=secs, info=info)


def _run(job: Job) -> dict[str, Any]:
    from afford.tasks import load_task
    from afford.worlds import load_world_config

    p = job.params
    run_dir = job.path
    if run_dir.exists():  # an unfinished earlier attempt: start from scratch
        shutil.rmtree(run_dir)
    quiet = Console(file=io.StringIO())
    if job.kind == "simulate":
        from afford.simulate import run_simulate

        task = load_task(p["task"])
        s = run_simulate(load_world_config(p["world"]), task, run_dir,
                         experiences=p["experiences"], seed=p["seed"], policy=p["policy"],
                         console=quiet, progress=False)
        return {"experiences": s.experiences, "episodes": s.episodes}
    if job.kind == "conditions":
        from afford.learn_conditions import load_ga_config, run_learn_conditions
        from afford.runs import staged_run_dir

        cfg = load_ga_config(p["config"])
        # staged like simulate and train: the folder appears finished (a Ctrl-C leaves none)
        with staged_run_dir(run_dir) as tmp:
            run_learn_conditions(cfg, [Path(p["log"])], tmp / "conditions.yaml",
                                 convergence=bool(p.get("convergence")), console=None)
        return {}
    if job.kind == "train":
        from afford.train_policy import run_train_policy

        res = run_train_policy(load_world_config(p["world"]), load_task(p["task"]), run_dir,
                               representation=p["representation"],
                               conditions=Path(p["conditions"]) if p["conditions"] else None,
                               experiences=p["experiences"], seed=p["seed"], console=quiet,
                               progress=False)
        last = res.curve[-1]
        return {"final_return": last.eval_return, "states_visited": last.states_visited,
                "splits": len(res.splits)}
    raise AffordError(f"unknown job kind {job.kind!r}")


# ---------------------------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------------------------
def rep_dirname(rep: str) -> str:
    """Folder name of a representation spec (``discretized:10`` -> ``discretized-10``,
    ``acquired@5000`` -> ``acquired@5000``)."""
    return rep.replace(":", "-")


def labelled_name(row: int | str) -> str:
    """The row of ``acquired`` over the conditions of a labelling (:attr:`LabellingConfig.row`:
    the exploration log's size, or the labelling's name)."""
    return f"acquired@{row}"


def _labellings(cfg: ExperimentConfig, full: bool) -> list[LabellingConfig]:
    """The extra labellings; one whose log differs from the main exploration log only by a
    size equal to it is the ``acquired`` row itself and is left out (as a repeated row)."""
    labs = cfg.full.labellings if full and cfg.full.labellings is not None else cfg.labellings
    main = (cfg.full.exploration_experiences if full else None) or cfg.exploration.experiences
    out: list[LabellingConfig] = []
    for lab in labs:
        if not (lab.same_log and lab.experiences == main) and lab.row not in [
                x.row for x in out]:
            out.append(lab)
    return out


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
    sparse: Job | None
    sparse_conditions: Job | None

    @property
    def jobs(self) -> list[Job]:
        return [j for s in self.stages for j in s]


def plan_experiment(cfg: ExperimentConfig, run_dir: Path, seeds: int | None = None,
                    full: bool = False) -> Plan:
    """The jobs of ``cfg`` in ``run_dir`` (nothing is run)."""
    from afford.tasks import load_task

    f = cfg.full if full else FullConfig()
    n_seeds = seeds if seeds is not None else (f.seeds or cfg.seeds)
    if n_seeds < 1:
        raise AffordError(f"--seeds: expected >= 1, got {n_seeds}")
    jobs_dir = Path(run_dir).resolve() / "jobs"
    expl = Job("simulate", "exploration", str(jobs_dir / "exploration"), {
        "world": str(cfg.world), "task": str(cfg.exploration.task),
        "policy": cfg.exploration.policy, "seed": cfg.exploration.seed,
        "experiences": f.exploration_experiences or cfg.exploration.experiences})
    cond = Job("conditions", "conditions", str(jobs_dir / "conditions"), {
        "config": str(cfg.conditions), "log": str(expl.path / "experiences.mcap"),
        "convergence": False, "after": expl.params})
    stages: list[list[Job]] = [[expl], [cond], []]
    sp: Job | None = None
    sparse_cond: Job | None = None
    if cfg.figure1.enabled:
        sp = Job("simulate", "sparse", str(jobs_dir / "sparse"), {
            "world": str(cfg.figure1.world), "task": str(cfg.exploration.task),
            "policy": "random", "seed": cfg.figure1.seed,
            "experiences": f.figure1_experiences or cfg.figure1.experiences})
        sparse_cond = Job("conditions", "sparse-conditions", str(jobs_dir / "sparse-conditions"),
                          {"config": str(cfg.conditions), "log": str(sp.path / "experiences.mcap"),
                           "convergence": True, "after": sp.params})
        stages[0].append(sp)
        stages[2].append(sparse_cond)
    labellings = _labellings(cfg, full)
    lab_conds: dict[tuple[str, str | None], Job] = {}  # (row, task name of an own log) -> job

    def lab_jobs(lab: LabellingConfig, task: str | None, task_file: Path | None) -> None:
        at = f"{lab.row}" if task is None else f"{lab.row}/{task}"
        params = {**expl.params, "experiences": lab.experiences}
        if lab.world is not None:
            params["world"] = str(lab.world)
        if task_file is not None:
            params["task"] = str(task_file)
        lx = Job("simulate", f"exploration@{at}", str(jobs_dir / f"exploration@{at}"), params)
        lc = Job("conditions", f"conditions@{at}", str(jobs_dir / f"conditions@{at}"), {
            "config": str(cfg.conditions), "log": str(lx.path / "experiences.mcap"),
            "convergence": False, "after": lx.params})
        stages[0].append(lx)
        stages[1].append(lc)
        lab_conds[(lab.row, task)] = lc

    for lab in labellings:
        if not lab.own:
            lab_jobs(lab, None, None)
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
        for lab in labellings:
            if lab.tasks is not None and task.name not in lab.tasks:
                continue
            if lab.own:  # the task's own log and conditions
                lab_jobs(lab, task.name, tpath)
            lc = lab_conds[(lab.row, task.name if lab.own else None)]
            rep = labelled_name(lab.row)
            for s in seed_list:
                j = Job("train", f"{task.name}/{rep}/seed-{s}",
                        str(jobs_dir / "train" / task.name / rep_dirname(rep) / f"seed-{s}"), {
                            "world": str(cfg.world), "task": str(tpath),
                            "representation": "acquired",
                            "conditions": str(lc.path / "conditions.yaml"),
                            "experiences": n, "seed": s, "after": lc.params})
                train[(task.name, rep, s)] = j
                stages[2].append(j)
    # the convergence run and the acquired runs are the slowest: submit them first (stable)
    stages[2].sort(key=lambda j: not (j.kind == "conditions"
                                      or j.params.get("representation") == "acquired"))
    return Plan(seeds=seed_list, experiences=exps, task_files=files, stages=stages, train=train,
                exploration=expl, conditions=cond, sparse=sp, sparse_conditions=sparse_cond)


def experiment_conditions(cfg: ExperimentConfig, run_dir: Path, experiences: int | None = None,
                          full: bool = False) -> Path:
    """Learn the conditions exactly as the experiment does, in ``run_dir/jobs/...``: its
    exploration and conditions jobs (or, with ``experiences`` other than the main log's, a
    labelling's ``exploration@N`` / ``conditions@N`` jobs, as :func:`plan_experiment` makes them),
    run in this process and skipped when finished. For benches: same config, same bytes.
    Returns the ``conditions.yaml``."""
    main = (cfg.full.exploration_experiences if full else None) or cfg.exploration.experiences
    if experiences is not None and experiences != main:
        lab = [LabellingConfig(experiences=experiences)]
        cfg = cfg.model_copy(update={"labellings": lab,
                                     "full": cfg.full.model_copy(update={"labellings": lab})})
    plan = plan_experiment(cfg.model_copy(update={"figure1": Figure1Config(enabled=False)}),
                           run_dir, seeds=1, full=full)
    name = "conditions" if experiences in (None, main) else f"conditions@{experiences}"
    cond = next(j for j in plan.stages[1] if j.name == name)
    expl = next(j for j in plan.stages[0] if j.path / "experiences.mcap" == Path(
        cond.params["log"]))
    for job in (expl, cond):
        if not is_done(job):
            r = run_job(job)
            if not r.ok:
                raise AffordError(f"{job.name}: {r.error} (traceback in "
                                  f"{job.path / 'error.txt'})")
    return cond.path / "conditions.yaml"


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


def write_index(plan: Plan, run_dir: Path, finished: set[Path] | None = None,
                cache: dict[TrainRun, TrainEntry] | None = None) -> Path:
    """The results index (``results.json`` / ``results.csv``, each rewritten atomically) of the
    experiment's jobs whose folders are in ``finished`` (None: every job), the others listed as
    ``pending``; ``cache`` keeps the finished train runs' numbers between calls."""
    root = Path(run_dir).resolve()

    def rel(j: Job) -> str:
        return j.path.resolve().relative_to(root).as_posix()

    def entry(j: Job) -> JobEntry:
        return JobEntry(kind=j.kind, run_dir=rel(j), params=portable_params(j))

    def done(j: Job) -> bool:
        return finished is None or j.path in finished

    return write_results_index(
        Path(run_dir), plan.seeds, plan.experiences, entry(plan.exploration),
        entry(plan.conditions), None if plan.sparse is None else entry(plan.sparse),
        None if plan.sparse_conditions is None else entry(plan.sparse_conditions),
        [TrainRun(task, rep, seed, rel(j), int(j.params["experiences"]))
         for (task, rep, seed), j in plan.train.items() if done(j)],
        pending=[rel(j) for j in plan.jobs if not done(j)], cache=cache)


def _finished_table(rows: list[JobResult], total: int) -> Table:
    """The live table of the jobs this sweep finished (the latest :data:`TABLE_ROWS`)."""
    t = Table(title=f"finished jobs: {len(rows)} run of {total}", title_justify="left",
              caption=f"... and {len(rows) - TABLE_ROWS} earlier"
              if len(rows) > TABLE_ROWS else None, caption_justify="left")
    for col in ("job", "status", "seconds", "final return", "states", "splits"):
        t.add_column(col, justify="left" if col in ("job", "status") else "right")
    for r in rows[-TABLE_ROWS:]:
        info = r.info or {}
        ret = info.get("final_return")
        t.add_row(r.job.name, "ok" if r.ok else "FAILED", f"{r.seconds:.1f}",
                  "" if ret is None else f"{ret:.3f}", str(info.get("states_visited", "")),
                  str(info.get("splits", "")))
    return t


def run_experiment(cfg: ExperimentConfig, run_dir: Path, workers: int | None = None,
                   seeds: int | None = None, full: bool = False, console: Console | None = None,
                   backend: Backend | str | Callable[[], Backend] | None = None,
                   progress: bool = True, started: float | None = None) -> ExperimentResult:
    """Run (or resume) the experiment in ``run_dir``; then write the results index and, through
    :func:`afford.report.run_report`, the figures, summary.md and summary.csv.

    ``backend`` is a :class:`Backend` (left open for the caller to close), a backend name for
    :func:`afford.backends.make_backend`, a function that makes one (called, and its backend
    closed, only when a job is left to run, before anything is written: a sweep whose jobs
    have all finished starts no Ray) or None: ``serial`` when ``workers == 1``, else ``local``.
    The results index is written at the start and rewritten (atomically) as each job finishes,
    its unfinished jobs listed as ``pending``. ``started``: the ``time.perf_counter()`` the
    command started at (default: now), for the wall time printed at the end. While it runs,
    a live table (rich) shows the finished jobs above the progress bar.
    One experiment at a time writes into a folder (:func:`afford.runs.folder_lock`: a second
    one fails at once, before writing anything).
    """
    check_resumable_dir(Path(run_dir), "experiment.yaml")
    with folder_lock(run_dir, "afford experiment"):
        return _run_experiment(cfg, Path(run_dir), workers, seeds, full, console, backend,
                               progress, started)


def _run_experiment(cfg: ExperimentConfig, run_dir: Path, workers: int | None, seeds: int | None,
                    full: bool, console: Console | None,
                    backend: Backend | str | Callable[[], Backend] | None, progress: bool,
                    started: float | None) -> ExperimentResult:
    console = console or Console()
    t0 = time.perf_counter() if started is None else started
    run_dir = Path(run_dir)
    plan = plan_experiment(cfg, run_dir, seeds=seeds, full=full)
    check_resumable_dir(run_dir, "experiment.yaml")  # new, empty, or an experiment to resume
    finished = {j.path for j in plan.jobs if is_done(j)}
    left = len(finished) < len(plan.jobs)
    own_backend = True
    if backend is None or isinstance(backend, str):
        name = backend or ("serial" if workers == 1 else "local")
        be = make_backend(name, workers) if left or name != "ray" else SerialBackend()
    elif callable(backend) and not hasattr(backend, "map"):
        be = backend() if left else SerialBackend()
    else:
        be, own_backend = backend, False
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        for name in (RESULTS_JSON, RESULTS_CSV):  # until the index below describes this plan
            (run_dir / name).unlink(missing_ok=True)
        write_yaml(run_dir / "experiment.yaml",
                   {"experiment": dump_config(cfg), "resolved": {
                       "seeds": plan.seeds, "experiences": plan.experiences, "full": full}},
                   header="# resolved config of this afford experiment run")
        cache: dict[TrainRun, TrainEntry] = {}
        write_index(plan, run_dir, finished, cache)
        results, failed = _sweep(plan, be, run_dir, finished, cache, console, progress,
                                 cfg.name)
    finally:
        if own_backend:
            be.close()
    if failed:
        first = failed[0]
        raise AffordError(f"{len(failed)} experiment job(s) failed; first: {first.job.name}: "
                          f"{first.error} (traceback in {first.job.path / 'error.txt'}); "
                          f"re-run with --out {run_dir} to resume")
    index = write_index(plan, run_dir, cache=cache)
    summary = run_report(run_dir, console=console)
    secs = time.perf_counter() - t0
    res = ExperimentResult(run_dir, plan, results, secs, summary)
    console.print(f"{res.ran} job(s) run, {res.skipped} skipped (finished earlier); "
                  f"{secs:.1f} s wall; results index {index}")
    return res


def _sweep(plan: Plan, be: Backend, run_dir: Path, finished: set[Path],
           cache: dict[TrainRun, TrainEntry], console: Console, progress: bool, label: str
           ) -> tuple[list[JobResult], list[JobResult]]:
    """Run the plan's unfinished jobs stage by stage; the index is rewritten as each job
    finishes. Returns (every job's result, the failed ones)."""
    results: list[JobResult] = []
    failed: list[JobResult] = []
    ran: list[JobResult] = []
    todo_total = len(plan.jobs) - len(finished)
    prog = progress_bar("experiment {task.description}", console, progress, field="info",
                        transient=False, above=lambda: _finished_table(ran, todo_total))
    with prog:
        bar = prog.add_task(label, total=len(plan.jobs), info="")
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
                ran.append(r)
                if r.ok:
                    finished.add(r.job.path)
                    write_index(plan, run_dir, finished, cache)
                else:
                    failed.append(r)
                prog.advance(bar)
                prog.update(bar, info=f"{r.job.name} {'ok' if r.ok else 'FAILED'} "
                                      f"({r.seconds:.1f} s)")
    return results, failed


__all__ = ["DONE", "Backend", "ExpectedSplit", "ExperimentConfig", "ExperimentResult", "Job",
           "JobResult", "LocalProcessBackend", "Plan", "SerialBackend", "is_done",
           "experiment_conditions", "load_experiment", "make_backend", "plan_experiment", "rep_dirname", "run_experiment",
           "run_job", "write_index"]
