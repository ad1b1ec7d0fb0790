"""``afford train-policy``: online task learning over an internal state space (paper, section 3).

The loop, once per experience (the episodes are the engine's, :mod:`afford.episode`):

1. the agent labels the source snapshot with its representation and chooses a skill by its
   exploration rule (:mod:`afford.policy.agent`); the world runs it;
2. the task gives the reward and termination; the agent labels the destination, adds the
   experience to its model (eq. 10-12) and re-plans (eq. 9);
3. every ``split.every`` experiences (acquired representation only) the splitter searches for
   task-specific splits and refits earlier ones (eq. 13-14, :mod:`afford.policy.splitter`);
4. the labelled experience goes to the log;
5. every ``evaluation.every`` experiences the greedy policy is evaluated on fixed episodes that
   are never learned from (:mod:`afford.evaluate`).

``learning_curve.csv`` has one row per evaluation: experiences (skill executions) learned from,
internal states visited, the evaluation's mean discounted return and its 95% CI, splits so far,
``primitive_steps`` (the world's primitive / physics steps of those experiences,
``SkillResult.steps``, so curves compare with learners over primitive actions) and
``eval_success`` (the share of evaluation episodes whose discounted return is > 0: the task was
achieved at least once).

Writes ``experiences.mcap`` (with ``src_state`` / ``dest_state``), ``learning_curve.csv``,
``policy.yaml``, ``state_space.json`` (states, transitions, split rules) and ``config.yaml``,
all into a hidden sibling ``.RUN.tmp-XXXXXXXX`` that is renamed to the run folder at the end
(:func:`afford.runs.staged_run_dir`: a failed or interrupted run leaves nothing, an existing
run is replaced whole only with ``force``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from afford.config import dump_config
from afford.episode import LogSink, SinkBase, Step, run_episode
from afford.errors import AffordError
from afford.evaluate import Evaluator
from afford.io import write_csv, write_json, write_text, write_yaml, yaml_text
from afford.logs import LogWriter
from afford.logs.foxglove import for_world
from afford.policy.agent import Agent
from afford.policy.model import Model
from afford.policy.splitter import SplitRecord, Splitter
from afford.policy.states import AcquiredRepresentation, Representation, build_representation
from afford.progress import progress_bar
from afford.runs import run_metadata, staged_run_dir
from afford.seeds import LEARNER_STREAM, episode_rng, stream_rng
from afford.tasks import TaskConfig, check_task
from afford.worlds import kind_of
from afford.worlds.base import target_of


@dataclass
class CurvePoint:
    experiences: int
    states_visited: int
    eval_return: float
    eval_ci_low: float
    eval_ci_high: float
    splits: int
    primitive_steps: int = 0
    eval_success: float = 0.0


@dataclass
class TrainResult:
    run_dir: Path
    representation: str
    curve: list[CurvePoint]
    splits: list[SplitRecord]
    Q: dict[str, np.ndarray]
    model: Model
    seconds_sim: float = 0.0
    seconds_learn: float = 0.0
    seconds_eval: float = 0.0
    agent: Agent | None = None  # the final agent (labels, Q): re-evaluate or inspect it
    merged: list[SplitRecord] = field(default_factory=list)  # splits merged back (merged_by)


def check_representation(spec: str, world_cfg: Any, conditions: Path | None) -> Representation:
    """Build the representation ``spec`` for the world (validates everything; writes nothing)."""
    from afford.learn_conditions import load_conditions
    from afford.policy.states import check_spec

    kind = kind_of(world_cfg)
    rkind, _ = check_spec(spec, kind)
    acquired = None
    if rkind == "acquired":
        if conditions is None:
            raise AffordError("--conditions: required for representation 'acquired' "
                              "(a conditions.yaml from afford learn-conditions)")
        conds = load_conditions(conditions)
        if conds.world != kind.name:
            raise AffordError(f"{conditions}: conditions of world {conds.world!r}, but the world "
                              f"config is of kind {kind.name!r}")
        acquired = AcquiredRepresentation(conds)
    return build_representation(spec, kind, world_cfg, acquired=acquired)


class _Explore:
    """The agent's exploration policy; reuses the destination label of the last step."""

    def __init__(self, agent: Agent, timer: list[float]) -> None:
        self.agent = agent
        self.timer = timer
        self.cached: tuple[Any, str, np.ndarray | None] | None = None
        self.last: tuple[str, np.ndarray | None] = ("", None)

    def act(self, snapshot: Any) -> str:
        t0 = time.perf_counter()
        if self.cached is not None and self.cached[0] is snapshot:
            self.last = (self.cached[1], self.cached[2])
        else:
            self.last = self.agent.label(snapshot)
        action = self.agent.act(self.last[0], target_of(snapshot))
        self.timer[0] += time.perf_counter() - t0
        return action


class _Learn(SinkBase):
    """Labels, learns from, splits on and evaluates after each experience."""

    def __init__(self, agent: Agent, splitter: Splitter | None, policy: _Explore,
                 task: TaskConfig, total: int, evaluate: Any, timer: list[float]) -> None:
        self.agent, self.splitter, self.policy, self.task = agent, splitter, policy, task
        self.total, self.evaluate, self.timer = total, evaluate, timer
        self.n = 0
        self.primitive_steps = 0

    def step(self, step: Step) -> None:
        t0 = time.perf_counter()
        self.primitive_steps += step.result.steps or 0
        agent = self.agent
        src_label, xs = self.policy.last
        dest_label, xd = agent.label(step.experience.dest)
        exp = replace(step.experience, src_state=src_label, dest_state=dest_label)
        step.experience = exp  # the log (next sink) writes the labelled experience
        agent.add(exp, xs, xd)
        self.n += 1
        agent.plan()
        relabelled = False
        if self.splitter is not None and self.n % self.task.learning.split.every == 0:
            relabelled = self.splitter.update(self.n)
        # after a split the destination's label may have changed: label it afresh
        self.policy.cached = None if relabelled else (exp.dest, dest_label, xd)
        self.timer[0] += time.perf_counter() - t0
        if self.n % self.task.evaluation.every == 0 or self.n == self.total:
            self.evaluate(self.n)


def _resolved(world: Any, task: TaskConfig, spec: str, conditions: Path | None,
              experiences: int, seed: int) -> dict[str, Any]:
    return {"world": dump_config(world), "task": dump_config(task),
            "train": {"representation": spec, "conditions": str(conditions) if conditions else None,
                      "experiences": experiences, "seed": seed}}


def run_train_policy(world: Any, task: TaskConfig, run_dir: Path,
                     representation: str = "acquired", conditions: Path | None = None,
                     experiences: int | None = None, seed: int = 0,
                     console: Console | None = None, progress: bool = True,
                     log_experiences: bool = True, force: bool = False) -> TrainResult:
    """Learn ``task`` online in ``world`` over ``representation``; write the run folder.

    ``run_dir`` must be new or empty, or hold a run to be replaced with ``force``; it appears
    only when the run has finished (see the module docstring)."""
    console = console or Console()
    kind = kind_of(world)
    n_total = task.learning.experiences if experiences is None else experiences
    if n_total < 1:
        raise AffordError(f"--experiences: expected >= 1, got {n_total}")
    if seed < 0:
        raise AffordError(f"--seed: expected >= 0, got {seed}")
    check_task(task, kind)
    rep = check_representation(representation, world, conditions)
    run_dir = Path(run_dir)
    with staged_run_dir(run_dir, force=force) as tmp:
        result = _train(world, task, tmp, rep, representation, conditions, n_total, seed,
                        console, progress, log_experiences)
    result.run_dir = run_dir
    if progress:
        console.print(summary_table(result))
    return result


def _train(world: Any, task: TaskConfig, run_dir: Path, rep: Representation,
           representation: str, conditions: Path | None, n_total: int, seed: int,
           console: Console, progress: bool, log_experiences: bool) -> TrainResult:
    kind = kind_of(world)
    resolved = _resolved(world, task, representation, conditions, n_total, seed)
    write_yaml(run_dir / "config.yaml", resolved, header="# resolved config of this train-policy run")
    if conditions is not None and isinstance(rep, AcquiredRepresentation):
        src = Path(conditions)
        src = src / "conditions.yaml" if src.is_dir() else src
        write_text(run_dir / "conditions.yaml", src.read_text(encoding="utf-8"))

    agent = Agent(rep, task, stream_rng(seed, LEARNER_STREAM), kind.skills)
    split_on = isinstance(rep, AcquiredRepresentation) and task.learning.split.enabled
    splitter = Splitter(agent) if split_on else None
    evaluator = Evaluator(kind.make(world), task)
    sim = kind.make(world)
    curve: list[CurvePoint] = []
    t_learn = [0.0]
    t_eval = 0.0
    metadata = run_metadata("train-policy", seed, kind.name,
                            yaml_text(resolved, sort_keys=False), representation=rep.name)
    log = (LogWriter(run_dir / "experiences.mcap", metadata=metadata,
                     snapshot_schema=kind.snapshot_schema, skills=kind.skills,
                     foxglove=for_world(world))
           if log_experiences else None)
    prog = progress_bar(f"train {rep.name}", console, progress, field="info", remaining=True)
    bar = prog.add_task("train", total=n_total, info="")

    def n_splits() -> int:
        return len(splitter.splits) if splitter is not None else 0

    def evaluate(n: int) -> None:
        nonlocal t_eval
        t0 = time.perf_counter()
        mean, lo, hi = evaluator.evaluate(agent)
        t_eval += time.perf_counter() - t0
        eps = [evaluator.cache[i] for i in range(task.evaluation.episodes)]
        success = sum(e.discounted_return > 0 for e in eps) / len(eps)
        curve.append(CurvePoint(n, agent.states_visited(), mean, lo, hi, n_splits(),
                                learn.primitive_steps, success))
        prog.update(bar, completed=n, info=f"states {curve[-1].states_visited}  return "
                                           f"{curve[-1].eval_return:.3f}  splits {n_splits()}")

    policy = _Explore(agent, t_learn)
    learn = _Learn(agent, splitter, policy, task, n_total, evaluate, t_learn)
    sinks: list[Any] = [learn] + ([LogSink(log, discounted=True)] if log is not None else [])
    t_start = time.perf_counter()
    try:
        with prog:
            evaluate(0)
            episode = 0
            while learn.n < n_total:
                policy.cached = None
                run_episode(sim, task, policy, episode_rng(seed, episode), index=episode,
                            sinks=sinks, budget=n_total - learn.n, seed=seed)
                episode += 1
    finally:
        if log is not None:
            log.close()
    t_sim = time.perf_counter() - t_start - t_learn[0] - t_eval

    result = TrainResult(run_dir=run_dir, representation=rep.name, curve=curve,
                         splits=splitter.splits if splitter is not None else [], Q=agent.Q,
                         merged=splitter.merged if splitter is not None else [],
                         model=agent.model, seconds_sim=t_sim, seconds_learn=t_learn[0],
                         seconds_eval=t_eval, agent=agent)
    _write_outputs(result, agent, task, run_dir)
    return result


def _write_outputs(result: TrainResult, agent: Agent, task: TaskConfig, run_dir: Path) -> None:
    skills = agent.skills
    write_csv(run_dir / "learning_curve.csv",
              ["experiences", "states_visited", "eval_return", "eval_ci_low", "eval_ci_high",
               "splits", "primitive_steps", "eval_success"],
              ([c.experiences, c.states_visited, f"{c.eval_return:.6f}", f"{c.eval_ci_low:.6f}",
                f"{c.eval_ci_high:.6f}", c.splits, c.primitive_steps, f"{c.eval_success:.6f}"]
               for c in result.curve))

    model, Q = agent.model, agent.Q
    states = model.states()
    visits: dict[str, int] = {}
    for s in agent.src_labels:
        visits[s] = visits.get(s, 0) + 1
    # terminal: every experience that reached the state ended its episode there
    reached: dict[str, list[bool]] = {}
    for d, e in zip(agent.dest_labels, agent.exps, strict=True):
        reached.setdefault(d, []).append(e.terminated)
    terminal = {d for d, flags in reached.items() if all(flags)}
    pol = {}
    for s in states:
        q = Q.get(s, np.zeros(len(skills)))
        pol[s] = {"action": agent.greedy_action(s), "V": round(float(np.max(q)), 6),
                  "Q": {a: round(float(v), 6) for a, v in zip(skills, q, strict=True)},
                  "tried": [a for a in skills if model.tried(s, a)]}
    write_yaml(run_dir / "policy.yaml", {"representation": result.representation,
                                         "gamma": task.gamma, "policy": pol},
               header="# greedy policy (eq. 8) over the learned model: state -> action (on the "
                      "lower-confidence Q of learning.greedy), plain Q and V (eq. 9)")
    transitions = []
    for s in model.sources():
        for a in skills:
            if not model.tried(s, a):
                continue
            n = model.count(s, a)
            r = model.R(s, a)
            for d, p in sorted(model.F(s, a).items()):
                transitions.append({"src": s, "action": a, "dest": d, "count": round(p * n),
                                    "prob": round(p, 6), "mean_reward": round(r, 6)})
    ss = {
        "representation": result.representation,
        "actions": list(skills),
        "gamma": task.gamma,
        "states": [{"label": s, "visits": visits.get(s, 0), "greedy": pol[s]["action"],
                    "V": pol[s]["V"], "Q": pol[s]["Q"], "terminal": s in terminal}
                   for s in states],
        "transitions": transitions,
        "splits": [r.to_dict() for r in result.splits],
        **({"merged_splits": [r.to_dict() for r in result.merged]} if result.merged else {}),
        "timing": {"simulation_s": round(result.seconds_sim, 4),
                   "learning_s": round(result.seconds_learn, 4),
                   "evaluation_s": round(result.seconds_eval, 4)},
    }
    write_json(run_dir / "state_space.json", ss)


def summary_table(result: TrainResult) -> Table:
    t = Table(title=f"afford train-policy ({result.representation})")
    t.add_column("metric")
    t.add_column("value")
    last = result.curve[-1]
    t.add_row("experiences", str(last.experiences))
    t.add_row("internal states visited", str(last.states_visited))
    t.add_row("final evaluation return",
              f"{last.eval_return:.3f}  (95% CI {last.eval_ci_low:.3f} .. {last.eval_ci_high:.3f})")
    t.add_row("splits", str(len(result.splits)))
    for r in result.splits:
        t.add_row(f"  split @{r.experience}" + (" (provisional)" if r.provisional else ""),
                  f"{r.state} by {r.action} ({r.kind}, coverage {r.coverage:.2f}): {r.rule}")
    for r in result.merged:
        t.add_row(f"  merged back @{r.merged}",
                  f"{r.state} by {r.action} (made @{r.experience}, merged by "
                  f"{r.merged_by}): {r.rule}")
    t.add_row("run folder", str(result.run_dir))
    return t
