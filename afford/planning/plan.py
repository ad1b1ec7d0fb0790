"""``afford plan``: solve a goal over the learned symbols with Fast Downward, closed loop.

The domain is :mod:`afford.planning.export`'s (the RUN's vocabulary and the transitions its log
shows, all-outcomes determinization by default), grounded to one STRIPS operator per
(operator, source state) (:func:`afford.planning.export.grounded_steps`, built as
unified-planning objects), handed to Fast Downward through unified-planning
(``up-fast-downward``; the optional extra ``planning``). Each episode of the task's fixed
evaluation layouts (``evaluation.seed`` + i, as train-policy's evaluations) runs closed loop:

1. the current snapshot's atoms (the vocabulary applied to it; ``reward`` once a step of this
   episode was rewarded); stop when the goal holds there;
2. plan from them when there is no plan, or when the last outcome differed from the one the
   domain predicted (a *replan*); the same (atoms, reward, excluded effects) always gives the
   same plan, so a plan is asked of the planner once per distinct start and reused
   (``planner_calls``); an operator whose outcome was not the predicted one :data:`RETRIES`
   times from the same atoms is not counted on from there for the rest of the episode;
3. run the plan's next skill in the world (the engine's episode step), log the experience with
   its atoms as ``src_state`` / ``dest_state``.

An episode also ends when the planner finds no plan (the reason is recorded), or as the task
ends it. Writes ``experiences.mcap``, ``episodes.csv`` (one row per episode),
``learning_curve.csv`` (one row, at zero task experiences, train-policy's columns; its
``states_visited`` is the number of distinct source states in RUN's log) and
``config.yaml`` into the run folder, which appears when finished.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from afford.errors import AffordError
from afford.planning.export import Export, load_export
from afford.planning.symbols import REWARD, goal_holds, goal_text

PLANNER = "fast-downward"
#: Seconds one Fast Downward call may take (the run stops with a one-line error past it).
PLANNER_TIMEOUT = 120
#: An operator whose outcome was not the predicted one this many times from the same atoms in
#: one episode is not counted on from there for the rest of the episode (the planner gets the
#: domain without that effect): an aliased state (e.g. "visible, not pickable" for a large
#: object) otherwise repeats the same failing skill until max_actions, and all-outcomes plans
#: that count on a rare outcome (find showing a red object) repeat it.
RETRIES = 2


def _up() -> Any:
    try:
        import unified_planning.io  # noqa: F401
        import unified_planning.shortcuts as shortcuts
        import up_fast_downward  # noqa: F401
    except ImportError:
        raise AffordError("plan needs unified-planning and up-fast-downward: pip install "
                          "'afford[planning]'") from None
    shortcuts.get_environment().credits_stream = None  # no banner on stdout
    return shortcuts


class Planner:
    """Fast Downward on the export's grounded domain (:func:`afford.planning.export.grounded_steps`),
    built once as unified-planning objects (fluents, one action per (operator, source state),
    the goal): no PDDL text is parsed, which on Minigrid's domain took most of a run (about 14 s
    per parse on the loaded machine, one per new set of excluded effects). A problem per set of
    excluded effects shares those actions; each call sets its initial state."""

    def __init__(self, export: Export) -> None:
        from afford.planning.export import grounded_steps
        from afford.planning.symbols import pddl_name

        up = _up()
        self.export = export
        vocab = export.vocabulary
        self._fluents = {s.pddl: up.Fluent(s.pddl) for s in vocab.symbols}
        self._fluents[REWARD] = up.Fluent(REWARD)
        self._steps = grounded_steps(export)
        self.back: dict[str, tuple[str, str]] = {}  # grounded operator -> (operator, atoms)
        self._next: dict[tuple[str, str], tuple[str, bool]] = {}  # (op, atoms) -> (dest, reward)
        self._actions: dict[str, Any] = {}
        for name, op, src, dest, reward in self._steps:
            self.back[name] = (op, src)
            self._next[(op, src)] = (dest, reward)
            act = up.InstantaneousAction(name)
            for sym, c, d in zip(vocab.symbols, src, dest, strict=True):
                f = self._fluents[sym.pddl]
                act.add_precondition(f if c == "1" else up.Not(f))
                if c != d:
                    act.add_effect(f, d == "1")
            if reward:
                act.add_effect(self._fluents[REWARD], True)
            self._actions[name] = act

        def expr(g: Any) -> Any:
            if g[0] == "atom":
                return self._fluents[pddl_name(g[1])]
            if g[0] == "not":
                return up.Not(expr(g[1]))
            parts = [expr(x) for x in g[1:]]
            return up.And(*parts) if g[0] == "and" else up.Or(*parts)

        self._goal = expr(export.goal)
        self.problems: dict[frozenset[tuple[str, str]], Any] = {}
        self.engine = up.OneshotPlanner(name=PLANNER)
        self.cache: dict[tuple[str, bool, frozenset[tuple[str, str]]], list[str] | None] = {}
        self.calls = 0
        self.seconds: list[float] = []

    def close(self) -> None:
        self.engine.__exit__(None, None, None)

    def _problem(self, exclude: frozenset[tuple[str, str]]) -> Any:
        """The unified-planning problem of the grounded domain without ``exclude``'s effects."""
        if exclude not in self.problems:
            up = _up()
            p = up.Problem("afford-grounded")
            for f in self._fluents.values():
                p.add_fluent(f, default_initial_value=False)
            for name, op, src, _, _ in self._steps:
                if (op, src) not in exclude:
                    p.add_action(self._actions[name])
            p.add_goal(self._goal)
            self.problems[exclude] = p
        return self.problems[exclude]

    def _solve(self, p: Any) -> Any:
        """One Fast Downward call, in a folder of its own: its driver writes ``output.sas``
        into the working folder, so two runs in one folder read each other's tasks."""
        import os
        import tempfile

        old = os.getcwd()
        with tempfile.TemporaryDirectory(prefix="afford-fd-") as d:
            os.chdir(d)
            try:
                return self.engine.solve(p, timeout=PLANNER_TIMEOUT)
            finally:
                os.chdir(old)

    def plan(self, atoms: str, rewarded: bool,
             exclude: frozenset[tuple[str, str]] = frozenset()) -> list[str] | None:
        """Operator names from ``atoms`` to the goal, or None when there is none; ``exclude``:
        (operator, atoms) pairs the planner may not count on (they failed in this episode)."""
        key = (atoms, rewarded, exclude)
        if key in self.cache:
            hit = self.cache[key]
            return list(hit) if hit is not None else None
        p = self._problem(exclude)
        vocab = self.export.vocabulary
        for s, c in zip(vocab.symbols, atoms, strict=True):
            p.set_initial_value(self._fluents[s.pddl], c == "1")
        p.set_initial_value(self._fluents[REWARD], rewarded)
        t0 = time.perf_counter()
        res = self._solve(p)
        self.seconds.append(time.perf_counter() - t0)
        self.calls += 1
        status = res.status.name
        if status == "TIMEOUT":
            raise AffordError(f"{PLANNER}: no plan from {atoms} within {PLANNER_TIMEOUT} s")
        if res.plan is None and status not in ("UNSOLVABLE_PROVEN", "UNSOLVABLE_INCOMPLETELY"):
            log = " ".join(m.message for m in res.log_messages or [])[-300:]
            raise AffordError(f"{PLANNER}: {status.lower()} from {atoms}: {' '.join(log.split())}")
        plan = None
        if res.plan is not None:
            plan = [self.back[a.action.name][0] for a in res.plan.actions]
            # every suffix of the plan is a plan from the state the domain predicts there
            here, r = atoms, rewarded
            for i, op in enumerate(plan[:-1]):
                dest, rw = self._next[(op, here)]
                here, r = dest, r or rw
                self.cache.setdefault((here, r, exclude), plan[i + 1:])
        self.cache[key] = plan
        return list(plan) if plan is not None else None


@dataclass
class EpisodeReport:
    episode: int
    steps: int
    ret: float
    discounted: float
    success: bool  # discounted return > 0 (train-policy's eval_success)
    goal_reached: bool
    plans: int = 0  # plans followed (first one and replans)
    replans: int = 0
    reason: str = ""
    actions: list[str] = field(default_factory=list)


def _predicted(export: Export, op: str, atoms: str) -> str:
    hit = export.effects.get((op, atoms))
    return hit[0] if hit is not None else atoms


def run_episode_planned(world: Any, task: Any, export: Export, planner: Planner, index: int,
                        sinks: list[Any], max_replans: int = 50,
                        retries: int = RETRIES) -> EpisodeReport:
    from afford.episode import Episode, EpisodeEnd, Step
    from afford.seeds import episode_rng

    vocab = export.vocabulary
    ep = Episode(world, task, episode_rng(task.evaluation.seed, index), index)
    for s in sinks:
        s.episode_start(index, world, task.evaluation.seed)
    rewarded, plan, expected = False, None, None
    missed: dict[tuple[str, str], int] = {}  # (operator, atoms) -> outcomes not as predicted
    exclude: frozenset[tuple[str, str]] = frozenset()
    rep = EpisodeReport(index, 0, 0.0, 0.0, False, False)

    def reached(atoms: str) -> bool:
        true = set(vocab.true_names(atoms)) | ({REWARD} if rewarded else set())
        return goal_holds(export.goal, true)

    atoms = vocab.atoms([ep.snapshot])[0]
    while not ep.done:
        if reached(atoms):
            break
        if not plan or atoms != expected:
            if plan is not None:
                rep.replans += 1
            if rep.replans > max_replans:
                rep.reason = f"more than {max_replans} replans"
                break
            plan = planner.plan(atoms, rewarded, exclude)
            if plan is None:
                rep.reason = f"no plan from {atoms} ({' '.join(vocab.true_names(atoms))})"
                break
            rep.plans += 1
            if not plan:  # the goal holds in the planner's model but not here (cannot be)
                rep.reason = f"empty plan from {atoms}"
                break
        op = plan.pop(0)
        skill = export.op_skill[op]
        expected = _predicted(export, op, atoms)
        step = ep.step(skill)
        dest = vocab.atoms([step.experience.dest])[0]
        step = Step(replace(step.experience, src_state=atoms, dest_state=dest), step.result)
        rep.actions.append(skill)
        if step.experience.reward > 0:
            rewarded = True
        if dest != expected:
            missed[(op, atoms)] = missed.get((op, atoms), 0) + 1
            if missed[(op, atoms)] >= retries:
                exclude = exclude | {(op, atoms)}
        for s in sinks:
            s.step(step)
        atoms = dest
    rep.goal_reached = reached(atoms)
    end = EpisodeEnd(index, world.t, ep.step_index, ep.ret, ep.discounted, [])
    for s in sinks:
        s.episode_end(end)
    rep.steps, rep.ret, rep.discounted = ep.step_index, ep.ret, ep.discounted
    rep.success = ep.discounted > 0
    if not rep.goal_reached and not rep.reason:
        rep.reason = "episode ended (task's termination or max_actions) before the goal"
    return rep


@dataclass
class PlanResult:
    run_dir: Path
    episodes: list[EpisodeReport]
    planner_calls: int
    planner_seconds: list[float]
    goal: str

    @property
    def success(self) -> float:
        return sum(e.success for e in self.episodes) / len(self.episodes)

    @property
    def goal_rate(self) -> float:
        return sum(e.goal_reached for e in self.episodes) / len(self.episodes)


def run_plan(run_path: Path | str, world_cfg: Any, task: Any, run_dir: Path,
             goal: str | None = None, episodes: int | None = None, seed: int = 0,
             force: bool = False, console: Any = None,
             determinization: str = "all-outcomes") -> PlanResult:
    """Plan and act on the task's evaluation layouts; write the run folder (module docstring)."""
    from afford.config import dump_config
    from afford.episode import LogSink
    from afford.io import write_csv, write_yaml, yaml_text
    from afford.logs import LogWriter
    from afford.logs.foxglove import for_world
    from afford.runs import check_new_run_dir, run_metadata, staged_run_dir
    from afford.stats import mean_ci
    from afford.tasks import check_task
    from afford.worlds import kind_of

    _up()
    kind = kind_of(world_cfg)
    check_task(task, kind)
    check_new_run_dir(Path(run_dir), force)
    run, rows, export = load_export(run_path, goal, determinization)
    if run.vocabulary.conditions.world != kind.name:
        raise AffordError(f"{run_path}: conditions of world {run.vocabulary.conditions.world!r}, "
                          f"but --world is of kind {kind.name!r}")
    n_eps = task.evaluation.episodes if episodes is None else episodes
    resolved = {"world": dump_config(world_cfg), "task": dump_config(task),
                "plan": {"run": str(run.path), "run_kind": run.kind, "log_experiences": rows.n,
                         "goal": goal_text(export.goal), "planner": PLANNER,
                         "determinization": determinization, "episodes": n_eps,
                         "layouts": f"evaluation.seed {task.evaluation.seed} + episode"}}
    planner = Planner(export)
    world = kind.make(world_cfg)
    reports: list[EpisodeReport] = []
    try:
        with staged_run_dir(Path(run_dir), force=force) as tmp:
            write_yaml(tmp / "config.yaml", resolved, header="# resolved config of this plan run")
            metadata = run_metadata("plan", seed, kind.name, yaml_text(resolved, sort_keys=False),
                                    representation="symbols")
            log = LogWriter(tmp / "experiences.mcap", metadata=metadata,
                            snapshot_schema=kind.snapshot_schema, skills=kind.skills,
                            foxglove=for_world(world_cfg))
            try:
                sink = LogSink(log, discounted=True)
                for i in range(n_eps):
                    reports.append(run_episode_planned(world, task, export, planner, i, [sink]))
            finally:
                log.close()
            write_csv(tmp / "episodes.csv",
                      ["episode", "steps", "return", "discounted_return", "success",
                       "goal_reached", "plans", "replans", "actions", "reason"],
                      ([r.episode, r.steps, f"{r.ret:.6f}", f"{r.discounted:.6f}", int(r.success),
                        int(r.goal_reached), r.plans, r.replans, " ".join(r.actions), r.reason]
                       for r in reports))
            mean, lo, hi = mean_ci([r.discounted for r in reports])
            ok = sum(r.success for r in reports) / len(reports)
            n_states = len({src for _, src in export.observed.table})
            write_csv(tmp / "learning_curve.csv",
                      ["experiences", "states_visited", "eval_return", "eval_ci_low",
                       "eval_ci_high", "splits", "primitive_steps", "eval_success"],
                      [[0, n_states, f"{mean:.6f}", f"{lo:.6f}", f"{hi:.6f}",
                        len(run.vocabulary.splits), 0, f"{ok:.6f}"]])
    finally:
        planner.close()
    result = PlanResult(Path(run_dir), reports, planner.calls, planner.seconds,
                        goal_text(export.goal))
    if console is not None:
        console.print(summary_text(result), highlight=False)
    return result


def summary_text(r: PlanResult) -> str:
    import statistics

    secs = r.planner_seconds
    t = (f"planner time per plan: median {statistics.median(secs):.3f} s, max {max(secs):.3f} s "
         f"({r.planner_calls} calls)" if secs else "no planner call")
    reasons: dict[str, int] = {}
    for e in r.episodes:
        if not e.success:
            key = e.reason.split(" (")[0]
            reasons[key] = reasons.get(key, 0) + 1
    lines = [f"goal {r.goal}: success {r.success:.3f} (discounted return > 0), goal reached "
             f"{r.goal_rate:.3f}, over {len(r.episodes)} evaluation episodes", t,
             f"replans per episode: {sum(e.replans for e in r.episodes) / len(r.episodes):.2f}"]
    lines += [f"failed: {n} x {k}" for k, n in sorted(reasons.items())]
    lines.append(f"run folder: {r.run_dir}")
    return "\n".join(lines)
