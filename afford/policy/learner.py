"""``afford train-policy``: online task learning over an internal state space (paper, section 3).

The loop, top to bottom, once per experience:

1. take the source snapshot and its internal state ``p`` under the representation;
2. choose an action by the exploration rule (below), run it in the simulator;
3. take the destination snapshot ``q``, the task reward and termination;
4. log the experience (with ``src_state`` / ``dest_state``) and add it to the model (eq. 10-12);
5. re-plan by value iteration (eq. 9) and act greedily next time (eq. 8);
6. every ``split_every`` experiences (acquired representation only) search for task-specific
   splits (eq. 13-14); after a split, every past experience is relabelled and the model rebuilt;
7. every ``evaluation.every`` experiences evaluate the current greedy policy on fixed
   evaluation episodes that are never learned from.

Exploration rule (the same for every representation): act greedily with respect to an
optimistic Q in which every untried (state, action) pair is worth ``R_max / (1 - gamma)``
(optimism in the face of uncertainty, R-max with one visit) and every tried pair gets a
count-based bonus ``bonus * R_max / sqrt(n(s, a))`` at decision time; with probability
``epsilon`` take a uniformly random action instead. A task may choose the UCB1-style bonus
``bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1))`` instead (``bonus_kind: ucb``), which
keeps retrying an action whose rewards are mostly negative but sometimes positive. Evaluation uses
the plain estimate (untried pairs 0).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from afford import __version__
from afford.conditions.features import SNAPSHOT_SPACE, featurize
from afford.conditions.ga import GAConfig, evolve
from afford.config import StrictModel, WorldConfig, dump_config, load_config
from afford.errors import AffordError
from afford.io import write_csv, write_json, write_text, write_yaml
from afford.logs import SCHEMA_VERSION, LogWriter
from afford.policy.evaluate import Evaluator
from afford.policy.model import Model
from afford.policy.planning import greedy, optimistic_q, value_iteration
from afford.policy.splitting import best_bipartition, reinforcement_targets, value_targets
from afford.policy.states import (
    AcquiredRepresentation,
    Representation,
    parse_representation,
    parse_spec,
)
from afford.simulate import episode_rng
from afford.tasks import TaskConfig, is_terminal, reward_for
from afford.types import ACTIONS, Experience, Snapshot
from afford.world import World, run_action


class SplitConfig(StrictModel):
    """Task-specific state splitting (paper 3.2)."""

    enabled: bool = Field(True, description="search for splits (acquired representation only)")
    epsilon: float = Field(0.05, gt=0, description="bipartition threshold of eq. 13 / 14")
    min_experiences: int = Field(8, ge=2, description="|E_{a,s}| needed before (s, a) is examined")
    min_block: int = Field(3, ge=1, description="experiences each block must hold")
    coverage: float = Field(0.85, gt=0.5, le=1, description="classifier coverage needed to split")
    folds: int = Field(5, ge=2, description="cross-validation folds of the coverage estimate")
    every: int = Field(5, ge=1, description="search for splits every this many experiences")
    retry_growth: float = Field(1.25, ge=1, description="re-examine a rejected (s, a, kind) once "
                                                       "|E_{a,s}| grew by this factor")
    max_splits: int = Field(8, ge=0, description="upper bound on splits per run")
    ga: GAConfig = Field(default_factory=lambda: GAConfig(
        population=30, generations=30, patience=8, max_rules=2, max_tests=2, init_rules=2,
        rule_penalty=0.02, test_penalty=0.005, refine_every=10))


class LearningConfig(StrictModel):
    """Online learning settings."""

    experiences: int = Field(300, ge=1, description="task experiences per run")
    epsilon: float = Field(0.1, ge=0, le=1, description="share of uniformly random actions")
    bonus: float = Field(0.3, ge=0, description="scale of the exploration bonus (see bonus_kind)")
    bonus_kind: Literal["count", "ucb"] = Field(
        "count", description="count: bonus * R_max / sqrt(n(s, a)) on tried pairs; ucb: "
                             "bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1)) on every pair")
    split: SplitConfig = Field(default_factory=SplitConfig)


class TrainConfig(TaskConfig):
    """A task file: the task (rewards, termination, gamma, evaluation) and how it is learned."""

    learning: LearningConfig = Field(default_factory=LearningConfig)


def load_task(path: Path | str) -> TrainConfig:
    return load_config(TrainConfig, path)


# ---------------------------------------------------------------------------------------------
@dataclass
class SplitRecord:
    state: str
    action: str
    kind: str
    rule: str
    coverage: float
    experience: int
    children: tuple[str, str]
    sizes: tuple[int, int]
    rule_data: dict[str, Any] = field(default_factory=dict)
    refits: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"state": self.state, "action": self.action, "kind": self.kind, "rule": self.rule,
                "coverage": round(self.coverage, 4), "experience": self.experience,
                "children": list(self.children), "blocks": list(self.sizes),
                "refits": self.refits,
                "rule_data": self.rule_data}


@dataclass
class CurvePoint:
    experiences: int
    states_visited: int
    eval_return: float
    eval_ci_low: float
    eval_ci_high: float
    splits: int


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
    learner: Learner | None = None  # the final learner (labels, Q): re-evaluate or inspect it


class Learner:
    """Experiences, representation, model and Q of one online learning run."""

    def __init__(self, rep: Representation, task: TrainConfig, rng: np.random.Generator) -> None:
        self.rep = rep
        self.task = task
        self.rng = rng
        self.acquired = isinstance(rep, AcquiredRepresentation)
        self.exps: list[Experience] = []
        self.src_labels: list[str] = []
        self.dest_labels: list[str] = []
        # feature rows of sources / destinations (acquired only), grown by doubling
        self._Xs_buf = np.zeros((0, 0))
        self._Xd_buf = np.zeros((0, 0))
        self._nx = 0
        self.model = Model(ACTIONS)
        r_max = max([abs(r.reward) for r in task.rewards] + [1e-9])
        self.r_max = r_max
        rewards = [r.reward for r in task.rewards] + [0.0]  # no rule matched: reward 0
        self.r_range = max(rewards) - min(rewards)
        self.q_opt_value = optimistic_q(r_max, task.gamma)
        self.Q_opt: dict[str, np.ndarray] = {}
        self.Q: dict[str, np.ndarray] = {}
        self.splits: list[SplitRecord] = []
        self._rejected: dict[tuple[str, str, str], int] = {}
        self._fitted: dict[int, int] = {}  # split index -> |E| when its classifier was fitted
        self.split_version = 0

    # -- labels --------------------------------------------------------------------------------
    def label(self, snap: Snapshot) -> tuple[str, np.ndarray | None]:
        if self.acquired:
            x = featurize([snap])
            return self.rep.labels_of_features(x)[0], x[0]  # type: ignore[attr-defined]
        return self.rep.label(snap), None

    # -- acting --------------------------------------------------------------------------------
    def act(self, state: str) -> str:
        lc = self.task.learning
        if self.rng.random() < lc.epsilon:
            return ACTIONS[int(self.rng.integers(len(ACTIONS)))]
        q = self.Q_opt.get(state)
        if q is None:
            return ACTIONS[0]
        n = np.array([self.model.count(state, a) for a in ACTIONS], dtype=float)
        if lc.bonus_kind == "ucb":
            # UCB1-style: bonus * (R_hi - R_lo) * sqrt(ln(N(s) + 1) / (n(s, a) + 1)); grows with
            # the visits of s, so a pair whose first outcomes were bad is retried ever more
            # rarely but never abandoned (a -1 penalty cannot silence a rare +1 for good)
            bonus = lc.bonus * self.r_range * np.sqrt(np.log(n.sum() + 1.0) / (n + 1.0))
        else:
            # count-based bonus on tried pairs: bonus * R_max / sqrt(n(s, a))
            bonus = np.where(n > 0, lc.bonus * self.r_max / np.sqrt(np.maximum(n, 1.0)), 0.0)
        return greedy({state: q + bonus}, state, ACTIONS)

    def greedy_action(self, state: str) -> str:
        return greedy(self.Q, state, ACTIONS)

    # -- learning ------------------------------------------------------------------------------
    def add(self, exp: Experience, xs: np.ndarray | None, xd: np.ndarray | None) -> None:
        self.exps.append(exp)
        assert exp.src_state is not None and exp.dest_state is not None
        self.src_labels.append(exp.src_state)
        self.dest_labels.append(exp.dest_state)
        if xs is not None and xd is not None:
            if self._nx == self._Xs_buf.shape[0]:
                cap = max(64, 2 * self._nx)
                for name in ("_Xs_buf", "_Xd_buf"):
                    old = getattr(self, name)
                    new = np.zeros((cap, xs.shape[0]))
                    if self._nx:
                        new[: self._nx] = old[: self._nx]
                    setattr(self, name, new)
            self._Xs_buf[self._nx] = xs
            self._Xd_buf[self._nx] = xd
            self._nx += 1
        self.model.add(exp.src_state, exp.action, exp.reward, exp.dest_state, exp.terminated)

    def plan(self) -> None:
        g = self.task.gamma
        # tol 1e-6: far below every threshold that reads Q (epsilon 0.05, action gaps ~0.05)
        self.Q_opt = value_iteration(self.model, g, unknown_q=self.q_opt_value, init=self.Q_opt,
                                     tol=1e-6)
        self.Q = value_iteration(self.model, g, unknown_q=0.0, init=self.Q, tol=1e-6)

    def relabel(self) -> None:
        """After a split: recompute every experience's labels and rebuild the model."""
        Xs, Xd = self._Xs_buf[: self._nx], self._Xd_buf[: self._nx]
        self.src_labels = self.rep.labels_of_features(Xs)  # type: ignore[attr-defined]
        self.dest_labels = self.rep.labels_of_features(Xd)  # type: ignore[attr-defined]
        self.model.clear()
        for e, s, d in zip(self.exps, self.src_labels, self.dest_labels, strict=True):
            self.model.add(s, e.action, e.reward, d, e.terminated)
        self.Q_opt, self.Q = {}, {}
        self.plan()

    def states_visited(self) -> int:
        return len(set(self.src_labels) | set(self.dest_labels))

    # -- splitting (paper 3.2, eq. 13-14) ------------------------------------------------------
    def _coverage(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray,
                  rng: np.random.Generator) -> float:
        """Coverage of a classifier separating the blocks (paper 3.2), measured so that it
        cannot be gamed: out-of-fold (k-fold cross-validation, so a rule memorising a handful
        of experiences does not count; folds are whole episodes) and balanced (the mean over the two blocks of the share
        classified correctly, so predicting the larger block everywhere scores 0.5, not its
        share)."""
        sc = self.task.learning.split
        # Folds are whole episodes: experiences of one layout are not independent (repeated
        # finds in one spot cycle through the same objects), so a rule that only holds within
        # a layout must not be credited.
        eps_ids = np.unique(groups)
        k = min(sc.folds, eps_ids.size)
        if k < 2:
            return 0.0
        rank = {int(g): i for i, g in enumerate(rng.permutation(eps_ids))}
        fold = np.array([rank[int(g)] % k for g in groups], dtype=np.int64)
        pred = np.full(len(y), -1, dtype=np.int64)
        for f in range(k):
            test, train = fold == f, fold != f
            if not test.any() or np.unique(y[train]).size < 2:
                continue  # this fold cannot learn both blocks: counts as misclassified
            rl, _ = self._fit_blocks(X[train], y[train], rng)
            pred[test] = np.asarray(rl.predict(X[test])).astype(np.int64)
        return _balanced(pred, y)

    def _targets(self, kind: str, idx: list[int]) -> np.ndarray:
        """Per experience of E_{a,s}: r(e) (eq. 14) or max_b Q(dest(e), b) (eq. 13)."""
        if kind == "reinforcement":
            return reinforcement_targets([self.exps[i].reward for i in idx])
        return value_targets([self.dest_labels[i] for i in idx], self.Q,
                             [self.exps[i].terminated for i in idx], default=0.0)

    def _fit_blocks(self, X: np.ndarray, y: np.ndarray,
                    rng: np.random.Generator) -> tuple[Any, np.ndarray]:
        """A GA rule classifier over source snapshots separating block 0 from block 1."""
        sc = self.task.learning.split
        res = evolve(X, y, sc.ga, rng, space=SNAPSHOT_SPACE, tau=0.5, classes=[0, 1])
        return res.rule_list, np.asarray(res.rule_list.predict(X)).astype(np.int64)

    def refine_splits(self) -> bool:
        """Refit the classifier of every split on all experiences it now covers.

        A split is made as soon as the evidence suffices, often from a few dozen experiences,
        so its threshold is coarse. As E_{a,s} grows (by ``retry_growth``), the bipartition of
        the parent state's experiences is recomputed (eq. 13 / 14) and the symbol's classifier
        is retrained on all of them; the labels are then recomputed. Returns whether any
        split changed.
        """
        sc = self.task.learning.split
        if not self.splits:
            return False
        Xs = self._Xs_buf[: self._nx]
        changed = False
        rep: AcquiredRepresentation = self.rep  # type: ignore[assignment]
        for i, rec in enumerate(self.splits):
            before = rep.labels_of_features(Xs, upto=i)
            idx = [j for j, (lab, e) in enumerate(zip(before, self.exps, strict=True))
                   if lab == rec.state and e.action == rec.action]
            if len(idx) < self._fitted.get(i, 0) * sc.retry_growth:
                continue
            self._fitted[i] = len(idx)
            bp = best_bipartition(self._targets(rec.kind, idx), sc.epsilon, kind=rec.kind)
            if bp is None or min(bp.sizes) < sc.min_block:
                continue
            y = (~bp.mask).astype(np.int64)
            rng = np.random.default_rng(int(self.rng.integers(2**31)))
            rl, pred = self._fit_blocks(Xs[idx], y, rng)
            cov = _balanced(pred, y)
            if cov < sc.coverage or cov <= rec.coverage - 0.02:
                continue  # keep the current symbol unless the refit is at least as good
            rep.replace_split(i, rl)
            rec.rule = "; ".join(rl.lines())
            rec.rule_data = rl.to_dict()
            rec.coverage = cov
            rec.refits += 1
            changed = True
        if changed:
            self.split_version += 1
            self.relabel()
        return changed

    def search_split(self, n: int) -> SplitRecord | None:
        sc = self.task.learning.split
        if not self.acquired or not sc.enabled or len(self.splits) >= sc.max_splits:
            return None
        groups: dict[tuple[str, str], list[int]] = {}
        for i, (s, e) in enumerate(zip(self.src_labels, self.exps, strict=True)):
            groups.setdefault((s, e.action), []).append(i)
        Xs = self._Xs_buf[: self._nx]
        best: tuple[float, float, SplitRecord, Any] | None = None
        for (s, a), idx in sorted(groups.items()):
            if len(idx) < sc.min_experiences:
                continue
            for kind in ("reinforcement", "value"):
                key = (s, a, kind)
                if key in self._rejected and len(idx) < self._rejected[key] * sc.retry_growth:
                    continue
                bp = best_bipartition(self._targets(kind, idx), sc.epsilon, kind=kind)
                if bp is None or min(bp.sizes) < sc.min_block:
                    self._rejected[key] = len(idx)
                    continue
                # classifier over the source snapshots separating the blocks; 1 = higher block
                y = (~bp.mask).astype(np.int64)
                X = Xs[idx]
                rng = np.random.default_rng(int(self.rng.integers(2**31)))
                # the classifier on all of E_{a,s}; its in-sample coverage bounds the
                # out-of-fold one, so most hopeless candidates stop here (one GA run)
                rl, pred = self._fit_blocks(X, y, rng)
                coverage = _balanced(pred, y)
                if coverage >= sc.coverage:
                    groups_ = np.array([self.exps[i].episode for i in idx])
                    coverage = min(coverage, self._coverage(X, y, groups_, rng))
                n1 = int(np.sum(pred == 1))
                if (coverage < sc.coverage or min(n1, len(idx) - n1) < sc.min_block):
                    self._rejected[key] = len(idx)
                    continue
                rec = SplitRecord(state=s, action=a, kind=kind, rule="; ".join(rl.lines()),
                                  coverage=coverage, experience=n, children=(f"{s}:0", f"{s}:1"),
                                  sizes=(len(idx) - n1, n1), rule_data=rl.to_dict())
                # prefer the better-separated candidate; among equals, reinforcement splits
                # (eq. 14: the immediate outcome differs) before value splits (eq. 13)
                score = (round(coverage, 2) + (0.005 if kind == "reinforcement" else 0.0),
                         -bp.sum_var)
                if best is None or score > best[:2]:
                    best = (score[0], score[1], rec, rl)
        if best is None:
            return None
        rec, rl = best[2], best[3]
        self.rep.add_split(rec.state, rl)  # type: ignore[attr-defined]
        self.splits.append(rec)
        self._fitted[len(self.splits) - 1] = len(groups[(rec.state, rec.action)])
        self._rejected.clear()
        self.split_version += 1
        self.relabel()
        return rec


def _balanced(pred: np.ndarray, y: np.ndarray) -> float:
    """Mean over the two blocks of the share of the block classified correctly."""
    return float(np.mean([np.mean(pred[y == b] == b) for b in (0, 1)]))


# ---------------------------------------------------------------------------------------------
def build_representation(spec: str, world: WorldConfig, conditions: Path | None) -> Representation:
    kind, _ = parse_spec(spec)
    acquired = None
    if kind == "acquired":
        if conditions is None:
            raise AffordError("--conditions: required for representation 'acquired' "
                              "(a conditions.yaml from afford learn-conditions)")
        from afford.conditions.learn import Conditions

        acquired = AcquiredRepresentation(Conditions.load(conditions))
    return parse_representation(spec, world, acquired=acquired)


def _resolved(world: WorldConfig, task: TrainConfig, spec: str, conditions: Path | None,
              experiences: int, seed: int) -> dict[str, Any]:
    return {"world": dump_config(world), "task": dump_config(task),
            "train": {"representation": spec, "conditions": str(conditions) if conditions else None,
                      "experiences": experiences, "seed": seed}}


def run_train_policy(world: WorldConfig, task: TrainConfig, run_dir: Path,
                     representation: str = "acquired", conditions: Path | None = None,
                     experiences: int | None = None, seed: int = 0,
                     console: Console | None = None, progress: bool = True,
                     log_experiences: bool = True) -> TrainResult:
    """Learn ``task`` online in ``world`` over ``representation``; write the run folder."""
    console = console or Console()
    n_total = task.learning.experiences if experiences is None else experiences
    if n_total < 1:
        raise AffordError(f"--experiences: expected >= 1, got {n_total}")
    rep = build_representation(representation, world, conditions)
    run_dir.mkdir(parents=True, exist_ok=True)
    resolved = _resolved(world, task, representation, conditions, n_total, seed)
    write_yaml(run_dir / "config.yaml", resolved, header="# resolved config of this train-policy run")
    if conditions is not None and isinstance(rep, AcquiredRepresentation):
        write_text(run_dir / "conditions.yaml", Path(conditions).read_text(encoding="utf-8"))

    learner = Learner(rep, task, np.random.default_rng([seed, 7]))
    evaluator = Evaluator(world, task)
    sim = World(world)
    curve: list[CurvePoint] = []
    t_sim = t_learn = t_eval = 0.0
    metadata = {
        "afford": {"schema_version": SCHEMA_VERSION, "afford_version": __version__,
                   "kind": "train-policy", "seed": str(seed), "representation": rep.name},
        "config": {"yaml": yaml.safe_dump(resolved, sort_keys=False)},
    }
    log = LogWriter(run_dir / "experiences.mcap", metadata=metadata) if log_experiences else None
    prog = Progress(TextColumn(f"train {rep.name}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[info]}"), TimeRemainingColumn(), console=console,
                    disable=not progress, transient=True)

    def evaluate(n: int) -> None:
        nonlocal t_eval
        t0 = time.perf_counter()
        mean, lo, hi = evaluator.evaluate(learner)
        t_eval += time.perf_counter() - t0
        curve.append(CurvePoint(n, learner.states_visited(), mean, lo, hi, len(learner.splits)))

    try:
        with prog:
            bar = prog.add_task("train", total=n_total, info="")
            n = 0
            episode = 0
            evaluate(0)
            while n < n_total:
                t0 = time.perf_counter()
                snap = sim.reset(episode_rng(seed, episode), start_holding=task.start_holding)
                t_sim += time.perf_counter() - t0
                if log is not None:
                    log.episode({"episode": episode, "event": "start", "t": sim.t, "seed": seed,
                                 "layout": sim.layout()})
                src_label, xs = learner.label(snap)
                step, ret, disc = 0, 0.0, 0.0
                done = False
                while not done and n < n_total:
                    t0 = time.perf_counter()
                    action = learner.act(src_label)
                    t1 = time.perf_counter()
                    res = run_action(sim, action)
                    dest = sim.snapshot()
                    reward = reward_for(task, res, sim.objects, sim.held)
                    terminated = is_terminal(task, sim.held)
                    truncated = not terminated and step + 1 >= task.max_actions
                    t2 = time.perf_counter()
                    dest_label, xd = learner.label(dest)
                    exp = Experience(episode=episode, step=step, action=action,
                                     outcome=res.outcome, degree=res.degree, reward=reward,
                                     src=snap, dest=dest, t_start=res.t_start, t_end=res.t_end,
                                     terminated=terminated, truncated=truncated,
                                     src_state=src_label, dest_state=dest_label)
                    learner.add(exp, xs, xd)
                    n += 1
                    learner.plan()
                    relabelled = False
                    if n % task.learning.split.every == 0:
                        relabelled = (learner.search_split(n) is not None
                                      or learner.refine_splits())
                    t3 = time.perf_counter()
                    t_sim += t2 - t1
                    t_learn += (t1 - t0) + (t3 - t2)
                    if log is not None:
                        log.trajectory(episode, step, action, res.trace)
                        log.experience(exp)
                    ret += reward
                    disc += task.gamma**step * reward
                    step += 1
                    done = terminated or truncated
                    snap = dest
                    # after a split the current snapshot's label may have changed
                    src_label, xs = learner.label(dest) if relabelled else (dest_label, xd)
                    if n % task.evaluation.every == 0 or n == n_total:
                        evaluate(n)
                        prog.update(bar, completed=n,
                                    info=f"states {curve[-1].states_visited}  return "
                                         f"{curve[-1].eval_return:.3f}  splits {len(learner.splits)}")
                if log is not None:
                    log.episode({"episode": episode, "event": "end", "t": sim.t, "return": ret,
                                 "discounted_return": disc, "length": step})
                episode += 1
    finally:
        if log is not None:
            log.close()

    result = TrainResult(run_dir=run_dir, representation=rep.name, curve=curve,
                         splits=learner.splits, Q=learner.Q, model=learner.model,
                         seconds_sim=t_sim, seconds_learn=t_learn, seconds_eval=t_eval,
                         learner=learner)
    _write_outputs(result, learner, task, run_dir)
    if progress:
        console.print(summary_table(result))
    return result


# ---------------------------------------------------------------------------------------------
def _write_outputs(result: TrainResult, learner: Learner, task: TrainConfig, run_dir: Path) -> None:
    write_csv(run_dir / "learning_curve.csv",
              ["experiences", "states_visited", "eval_return", "eval_ci_low", "eval_ci_high",
               "splits"],
              ([c.experiences, c.states_visited, f"{c.eval_return:.6f}", f"{c.eval_ci_low:.6f}",
                f"{c.eval_ci_high:.6f}", c.splits] for c in result.curve))

    model, Q = learner.model, learner.Q
    states = model.states()
    visits: dict[str, int] = {}
    for s in learner.src_labels:
        visits[s] = visits.get(s, 0) + 1
    # terminal: every experience that reached the state ended its episode there
    reached: dict[str, list[bool]] = {}
    for d, e in zip(learner.dest_labels, learner.exps, strict=True):
        reached.setdefault(d, []).append(e.terminated)
    terminal = {d for d, flags in reached.items() if all(flags)}
    pol = {}
    for s in states:
        q = Q.get(s, np.zeros(len(ACTIONS)))
        pol[s] = {"action": greedy(Q, s, ACTIONS), "V": round(float(np.max(q)), 6),
                  "Q": {a: round(float(v), 6) for a, v in zip(ACTIONS, q, strict=True)},
                  "tried": [a for a in ACTIONS if model.tried(s, a)]}
    write_yaml(run_dir / "policy.yaml", {"representation": result.representation,
                                         "gamma": task.gamma, "policy": pol},
               header="# greedy policy (eq. 8) over the learned model: state -> action, Q, V")
    transitions = []
    for s in model.sources():
        for a in ACTIONS:
            if not model.tried(s, a):
                continue
            n = model.count(s, a)
            r = model.R(s, a)
            for d, p in sorted(model.F(s, a).items()):
                transitions.append({"src": s, "action": a, "dest": d, "count": round(p * n),
                                    "prob": round(p, 6), "mean_reward": round(r, 6)})
    ss = {
        "representation": result.representation,
        "actions": list(ACTIONS),
        "gamma": task.gamma,
        "states": [{"label": s, "visits": visits.get(s, 0), "greedy": pol[s]["action"],
                    "V": pol[s]["V"], "Q": pol[s]["Q"], "terminal": s in terminal}
                   for s in states],
        "transitions": transitions,
        "splits": [r.to_dict() for r in result.splits],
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
        t.add_row(f"  split @{r.experience}",
                  f"{r.state} by {r.action} ({r.kind}, coverage {r.coverage:.2f}): {r.rule}")
    t.add_row("run folder", str(result.run_dir))
    return t


__all__ = ["LearningConfig", "SplitConfig", "TrainConfig", "load_task", "run_train_policy",
           "Learner", "TrainResult"]
