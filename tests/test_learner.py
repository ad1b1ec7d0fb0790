"""Online task learning (agent, splitter, train-policy): splits, relabelling, determinism, errors, CLI.

The split tests build an :class:`Agent` and its :class:`Splitter` over a hand-made :class:`Conditions` whose base states
are fixed by three simple conditions (visible, distance <= 100, holding), and feed synthetic
experiences whose value or reward depends on a property the base states do not see.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import EXPLORE  # noqa: E402
from typer.testing import CliRunner

from afford.cli import app
from afford.conditions.gaconfig import GAConfig
from afford.conditions.learn import (
    Condition,
    Conditions,
    ConditionsConfig,
    Scores,
    condition_names,
    learn_conditions,
)
from afford.conditions.rules import Rule, RuleList, make_test
from afford.errors import AffordError, ConfigError
from afford.learn_conditions import save_conditions
from afford.logs import read_log
from afford.policy.agent import Agent
from afford.policy.splitter import Splitter
from afford.policy.states import AcquiredRepresentation
from afford.tasks import TrainConfig, load_task
from afford.train_policy import run_train_policy
from afford.types import Experience
from afford.worlds.foraging import KIND
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.language import SNAPSHOT_SPACE
from afford.worlds.foraging.types import COLORS, HeldObject, Pose, SeenObject, Snapshot

ROOT = Path(__file__).resolve().parent.parent
FORAGE_TASK = ROOT / "configs" / "tasks" / "forage.yaml"
runner = CliRunner()

CONDITION_NAMES = condition_names(KIND.skills)


class Learner(Agent):
    """An agent with its splitter attached, as train-policy builds them (test convenience)."""

    def __init__(self, rep: object, task: TrainConfig, rng: np.random.Generator) -> None:
        super().__init__(rep, task, rng, KIND.skills)  # type: ignore[arg-type]
        self.splitter = Splitter(self) if self.acquired else None

    @property
    def splits(self) -> list:
        return self.splitter.splits if self.splitter is not None else []

    def search_split(self, n: int) -> object:
        return self.splitter.search_split(n) if self.splitter is not None else None

    def refine_splits(self) -> bool:
        return self.splitter.refine_splits() if self.splitter is not None else False


# ---------------------------------------------------------------------------------------------
# hand-made conditions and synthetic experiences
# ---------------------------------------------------------------------------------------------
def _rule(feature: str, op: str, value: float) -> RuleList:
    test = make_test(SNAPSHOT_SPACE, SNAPSHOT_SPACE.index(feature), op, value)
    return RuleList((Rule((test,), "success"),), "failure", SNAPSHOT_SPACE)


def hand_conditions() -> Conditions:
    """find.pre = visible(x), pick.pre = distance(x) <= 100, drop.pre = holding(x), rest constant.

    Base states: FAR (visible, far), NEAR (visible, distance <= 100), NONE (nothing visible),
    HOLD (holding, nothing visible).
    """
    rls = {n: RuleList((), "success", SNAPSHOT_SPACE) for n in CONDITION_NAMES}
    rls["find.pre"] = _rule("visible", "==", 1.0)
    rls["pick.pre"] = _rule("distance", "<=", 100.0)
    rls["drop.pre"] = _rule("holding", "==", 1.0)
    sc = Scores(0, None, 0.0, 0.0)
    return Conditions({n: Condition(n, rl, sc, sc) for n, rl in rls.items()}, KIND.skills,
                      KIND.language, KIND.name)


def snap(size: float | None = None, dist: float = 1000.0, color: str = "red",
         holding: bool = False) -> Snapshot:
    vis = () if size is None else (SeenObject(0, color, "circle", float(size), float(dist), 0.0),)
    held = HeldObject(1, color, "circle", 150.0) if holding else None
    return Snapshot(0.0, Pose(0.0, 0.0, 0.0), (1000.0,) * 8, holding, held, vis)


def feed(learner: Learner, exp: Experience) -> None:
    """Label an experience under the learner's representation and add it (as run_train_policy)."""
    src, xs = learner.label(exp.src)
    dest, xd = learner.label(exp.dest)
    e = Experience(exp.episode, exp.step, exp.action, exp.outcome, exp.degree, exp.reward,
                   exp.src, exp.dest, exp.t_start, exp.t_end, exp.terminated, exp.truncated,
                   src_state=src, dest_state=dest)
    learner.add(e, xs, xd)


def exp(episode: int, step: int, action: str, reward: float, src: Snapshot, dest: Snapshot,
        terminated: bool = False) -> Experience:
    return Experience(episode, step, action, "success", 1.0, reward, src, dest, 0.0, 1.0,
                      terminated, False)


@pytest.fixture()
def rep() -> AcquiredRepresentation:
    return AcquiredRepresentation(hand_conditions())


def goto_episode(learner: Learner, ep: int, size: float, color: str, reaches: bool) -> None:
    """One episode from FAR: goto an object of ``size`` / ``color``; if it ``reaches`` NEAR, a
    pick there earns 1 and ends the episode, else goto ends in NONE (nothing in view)."""
    src = snap(size, 1000.0, color)
    if reaches:
        near = snap(size, 50.0, color)
        feed(learner, exp(ep, 0, "goto", 0.0, src, near))
        feed(learner, exp(ep, 1, "pick", 1.0, near, snap(None, holding=True), terminated=True))
    else:
        feed(learner, exp(ep, 0, "goto", 0.0, src, snap(None)))


def size_learner(rep: AcquiredRepresentation, seed: int, n: int = 40) -> tuple[Learner, list[float]]:
    """goto from FAR leads to NEAR (where pick earns 1) iff the object's size <= 250, else to
    NONE (value 0): the value of goto in FAR depends on a size the base state does not see."""
    learner = Learner(rep, TrainConfig(), np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 100)
    sizes = []
    for ep in range(n):
        size = float(rng.uniform(100, 400))
        color = COLORS[int(rng.integers(4))]
        sizes.append(size)
        goto_episode(learner, ep, size, color, reaches=size <= 250)
    learner.plan()
    return learner, sizes


def test_hand_conditions_states(rep: AcquiredRepresentation) -> None:
    labels = {rep.label(snap(200)), rep.label(snap(200, 50)), rep.label(snap(None)),
              rep.label(snap(None, holding=True))}
    assert len(labels) == 4
    assert rep.label(snap(150)) == rep.label(snap(350))  # size is invisible to the base states


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_value_split_on_hidden_size(rep: AcquiredRepresentation, seed: int) -> None:
    learner, _ = size_learner(rep, seed)
    far = rep.label(snap(200))
    rec = learner.search_split(len(learner.exps))
    assert rec is not None
    assert (rec.state, rec.action, rec.kind) == (far, "goto", "value")
    assert rec.children == (f"{far}:0", f"{far}:1")
    assert "size(x)" in rec.rule
    thresholds = [float(t) for t in re.findall(r"size\(x\) (?:<=|>) ([0-9.]+)", rec.rule)]
    assert thresholds and all(abs(t - 250) <= 0.15 * 250 for t in thresholds), rec.rule
    assert rec.coverage >= learner.task.learning.split.coverage
    # children by size: the higher-value block (small objects) is ':1'
    for size in (110, 180, 230):
        assert rep.label(snap(size)) == f"{far}:1"
    for size in (290, 330, 390):
        assert rep.label(snap(size)) == f"{far}:0"
    # other states are unaffected
    assert rep.label(snap(200, 50)) == rep.label(snap(350, 50)) == learner.label(snap(120, 50))[0]
    assert ":" not in rep.label(snap(200, 50))


def _split_task(test: str) -> TrainConfig:
    task = TrainConfig().model_copy(deep=True)
    task.learning.split.test = test  # type: ignore[assignment]
    return task


def test_grouped_test_still_splits_on_hidden_size(rep: AcquiredRepresentation) -> None:
    """split.test: grouped (the GA rule list, episode-grouped out-of-fold) finds the same split."""
    learner = Learner(rep, _split_task("grouped"), np.random.default_rng(0))
    rng = np.random.default_rng(100)
    for ep in range(40):
        size = float(rng.uniform(100, 400))
        goto_episode(learner, ep, size, "red", reaches=size <= 250)
    learner.plan()
    rec = learner.search_split(len(learner.exps))
    assert rec is not None and rec.action == "goto" and "size(x)" in rec.rule
    assert rec.p_value is None and "p_value" not in rec.to_dict()


def _obj_snap(obj: int, size: float, dist: float = 1000.0) -> Snapshot:
    return Snapshot(0.0, Pose(0.0, 0.0, 0.0), (1000.0,) * 8, False, None,
                    (SeenObject(obj, "red", "circle", size, dist, 0.0),))


@pytest.mark.parametrize("spread", [False, True])
def test_repeats_of_one_object_count_once(rep: AcquiredRepresentation, spread: bool) -> None:
    """Six high-value gotos to one small object in one episode are one unit: no split (test
    paper). The same six gotos to six small objects in six episodes do split."""
    learner = Learner(rep, _split_task("paper"), np.random.default_rng(0))
    rng = np.random.default_rng(7)
    for k in range(6):
        ep, obj = (100 + k, k) if spread else (100, 99)
        size = 120.0 + 10 * k if spread else 150.0
        near = _obj_snap(obj, size, 50.0)
        feed(learner, exp(ep, 2 * k, "goto", 0.0, _obj_snap(obj, size), near))
        feed(learner, exp(ep, 2 * k + 1, "pick", 1.0, near, snap(None, holding=True),
                          terminated=True))
    for ep in range(30):
        feed(learner, exp(ep, 0, "goto", 0.0, _obj_snap(ep, float(rng.uniform(260, 400))),
                          snap(None)))
    learner.plan()
    far = rep.label(snap(200))
    rec = learner.search_split(len(learner.exps))
    if spread:
        assert rec is not None and (rec.state, rec.action) == (far, "goto")
        assert "size(x)" in rec.rule and rec.units == 36 and rec.p_value is not None
        assert rec.p_value <= learner.task.learning.split.alpha
    else:
        assert rec is None or rec.state != far, rec


def test_relabel_after_split(rep: AcquiredRepresentation) -> None:
    learner, _ = size_learner(rep, 0)
    far = rep.label(snap(200))
    n_goto = sum(e.action == "goto" for e in learner.exps)
    assert learner.model.count(far, "goto") == n_goto
    v = learner.split_version
    rec = learner.search_split(len(learner.exps))
    assert rec is not None and learner.split_version == v + 1
    # every past experience's labels are recomputed
    for e, s, d in zip(learner.exps, learner.src_labels, learner.dest_labels, strict=True):
        assert s == learner.label(e.src)[0]
        assert d == learner.label(e.dest)[0]
        if e.action == "goto":
            small = e.src.closest.size <= 250  # type: ignore[union-attr]
            assert s == f"{far}:{int(small)}"
    # the model is rebuilt: no counts under the old label, the children hold them all
    assert far not in learner.model.states()
    assert not learner.model.tried(far, "goto")
    c0, c1 = learner.model.count(f"{far}:0", "goto"), learner.model.count(f"{far}:1", "goto")
    assert c0 + c1 == n_goto and c0 > 0 and c1 > 0
    # re-planned over the new states: the small-object child is worth more
    assert np.max(learner.Q[f"{far}:1"]) > np.max(learner.Q[f"{far}:0"]) + 0.5


def test_reinforcement_split_on_colour(rep: AcquiredRepresentation) -> None:
    """eq. 14: pick in NEAR gives +1 for a red object, -1 otherwise -> split by color(x) == red."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0},
                                {"event": "picked", "reward": -1.0}])
    learner = Learner(rep, task, np.random.default_rng(3))
    rng = np.random.default_rng(4)
    for ep in range(40):
        color = COLORS[ep % 4] if ep < 8 else COLORS[int(rng.integers(4))]
        src = snap(float(rng.uniform(100, 250)), 50.0, color)
        r = 1.0 if color == "red" else -1.0
        feed(learner, exp(ep, 0, "pick", r, src, snap(None, holding=True, color=color),
                          terminated=True))
    learner.plan()
    near = rep.label(snap(200, 50))
    rec = learner.search_split(len(learner.exps))
    assert rec is not None
    assert (rec.state, rec.action, rec.kind) == (near, "pick", "reinforcement")
    assert "color(x)" in rec.rule and "red" in rec.rule, rec.rule
    assert rep.label(snap(200, 50, "red")) == f"{near}:1"
    for c in ("green", "blue", "yellow"):
        assert rep.label(snap(200, 50, c)) == f"{near}:0"
    assert learner.model.R(f"{near}:1", "pick") == pytest.approx(1.0)
    assert learner.model.R(f"{near}:0", "pick") == pytest.approx(-1.0)


def test_no_split_without_evidence(rep: AcquiredRepresentation) -> None:
    """goto always leads to NEAR: no value difference, no split; fewer than min_experiences
    experiences are never examined."""
    learner = Learner(rep, TrainConfig(), np.random.default_rng(0))
    for ep in range(5):
        feed(learner, exp(ep, 0, "goto", 0.0, snap(100 + 60 * ep), snap(100, 50)))
    learner.plan()
    assert learner.search_split(5) is None
    for ep in range(5, 30):
        feed(learner, exp(ep, 0, "goto", 0.0, snap(100 + 10 * ep), snap(100, 50)))
    learner.plan()
    assert learner.search_split(30) is None
    assert learner.splits == [] and learner.split_version == 0


# ---------------------------------------------------------------------------------------------
# whole runs
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def conditions_file(tmp_path_factory: pytest.TempPathFactory, foraging: ForagingConfig) -> Path:
    """Conditions learned quickly from a short random-policy log."""
    from afford.simulate import run_simulate

    d = tmp_path_factory.mktemp("cond")
    run_simulate(foraging, EXPLORE, d / "sim", experiences=400, seed=5, progress=False)
    exps = read_log(d / "sim").experiences
    cfg = ConditionsConfig(ga=GAConfig(population=30, generations=40, patience=10))
    conds = learn_conditions(exps, cfg, np.random.default_rng(0), KIND.skills, KIND.language,
                             world=KIND.name)
    return save_conditions(conds, d / "conditions.yaml")


@pytest.fixture(scope="module")
def small_task() -> TrainConfig:
    task = load_task(FORAGE_TASK).model_copy(deep=True)
    task.evaluation.episodes = 3
    task.evaluation.every = 20
    return task


def _state_space(d: Path) -> dict:
    ss = json.loads((d / "state_space.json").read_text())
    ss.pop("timing")
    return ss


@pytest.mark.parametrize(("representation", "n", "seed"), [("expert", 40, 11),
                                                            ("acquired", 90, 11)])  # seed 11 splits at 75 (the one default learner)
def test_run_is_deterministic(tmp_path: Path, foraging: ForagingConfig, small_task: TrainConfig,
                              conditions_file: Path, representation: str, n: int,
                              seed: int) -> None:
    dirs = [tmp_path / "a", tmp_path / "b"]
    results = [run_train_policy(foraging, small_task, d, representation=representation,
                                conditions=conditions_file, experiences=n, seed=seed,
                                progress=False, log_experiences=True) for d in dirs]
    if representation == "acquired":
        assert results[0].splits, "this seed splits: determinism covers the split search too"
    a, b = dirs
    for name in ("learning_curve.csv", "policy.yaml", "config.yaml"):
        assert (a / name).read_text() == (b / name).read_text(), name
    assert _state_space(a) == _state_space(b)
    ea, eb = read_log(a).experiences, read_log(b).experiences
    assert len(ea) == n
    assert [e.to_dict() for e in ea] == [e.to_dict() for e in eb]
    assert [r.to_dict() for r in results[0].splits] == [r.to_dict() for r in results[1].splits]
    # a different seed gives a different run
    c = tmp_path / "c"
    run_train_policy(foraging, small_task, c, representation=representation,
                     conditions=conditions_file, experiences=n, seed=seed + 1, progress=False)
    assert [e.to_dict() for e in read_log(c).experiences] != [e.to_dict() for e in ea]


def test_terminal_experiences_end_episodes(tmp_path: Path, foraging: ForagingConfig,
                                           small_task: TrainConfig) -> None:
    run_train_policy(foraging, small_task, tmp_path, representation="expert", experiences=80,
                     seed=2, progress=False)
    exps = read_log(tmp_path).experiences
    assert len(exps) == 80
    rewarded = [e for e in exps if e.reward == 1.0]
    assert rewarded, "the expert representation should pick something in 80 experiences"
    last_step: dict[int, int] = {}
    for e in exps:
        last_step[e.episode] = max(last_step.get(e.episode, -1), e.step)
    for e in rewarded:
        assert e.terminated and not e.truncated
        assert e.step == last_step[e.episode], (e.episode, e.step)
    # forage: termination == holding an object == the pick reward
    for e in exps:
        assert e.terminated == (e.reward == 1.0) == e.dest.holding
    # episodes are consecutive and steps count from 0 in each
    prev = None
    for e in exps:
        if prev is not None and e.episode != prev.episode:
            assert e.episode == prev.episode + 1 and e.step == 0
            assert prev.terminated or prev.truncated
        prev = e


def test_curve_and_outputs_consistent(tmp_path: Path, foraging: ForagingConfig,
                                      small_task: TrainConfig) -> None:
    res = run_train_policy(foraging, small_task, tmp_path, representation="discretized:50",
                           experiences=45, seed=0, progress=False)
    assert [c.experiences for c in res.curve] == [0, 20, 40, 45]
    assert res.splits == []  # baselines never split
    ss = json.loads((tmp_path / "state_space.json").read_text())
    assert ss["representation"] == "discretized:50"
    assert set(ss["timing"]) == {"simulation_s", "learning_s", "evaluation_s"}
    exps = read_log(tmp_path).experiences
    visits = {s["label"]: s["visits"] for s in ss["states"]}
    for e in exps:
        assert e.src_state in visits and e.dest_state in visits
    assert sum(visits.values()) == len(exps)


# ---------------------------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------------------------
def test_acquired_needs_conditions(tmp_path: Path, foraging: ForagingConfig,
                                   small_task: TrainConfig) -> None:
    with pytest.raises(AffordError, match="--conditions: required for representation 'acquired'"):
        run_train_policy(foraging, small_task, tmp_path / "r", representation="acquired",
                         experiences=5, progress=False)


def test_conditions_of_other_action_set(tmp_path: Path, foraging: ForagingConfig,
                                        small_task: TrainConfig, conditions_file: Path) -> None:
    data = yaml.safe_load(conditions_file.read_text())
    conds = data["conditions"]
    data["conditions"] = {("jump.pre" if k == "drop.pre" else k): v for k, v in conds.items()}
    bad = tmp_path / "conditions.yaml"
    bad.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(AffordError, match=r"jump\.pre") as ei:
        run_train_policy(foraging, small_task, tmp_path / "r", representation="acquired",
                         conditions=bad, experiences=5, progress=False)
    msg = str(ei.value)
    assert "\n" not in msg and str(bad) in msg
    # an action list that is not afford's
    data = yaml.safe_load(conditions_file.read_text())
    data["actions"] = ["find", "goto", "pick", "jump"]
    bad.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(AffordError, match="key 'actions'") as ei:
        run_train_policy(foraging, small_task, tmp_path / "r2", representation="acquired",
                         conditions=bad, experiences=5, progress=False)
    assert "\n" not in str(ei.value)


def _task_with_rule(tmp_path: Path, rule: dict) -> Path:
    data = yaml.safe_load(FORAGE_TASK.read_text())
    data["rewards"] = [rule]
    p = tmp_path / "task.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_task_unknown_rule_key(tmp_path: Path) -> None:
    p = _task_with_rule(tmp_path, {"event": "picked", "reward": 1.0, "colour": "red"})
    with pytest.raises(ConfigError, match="colour") as ei:
        load_task(p, KIND)
    assert "\n" not in str(ei.value) and "task.yaml" in str(ei.value)


def test_task_unknown_event(tmp_path: Path) -> None:
    p = _task_with_rule(tmp_path, {"event": "grasped", "reward": 1.0})
    with pytest.raises(ConfigError, match="event") as ei:
        load_task(p, KIND)
    assert "\n" not in str(ei.value)


def test_task_unknown_colour_and_learning_key(tmp_path: Path) -> None:
    p = _task_with_rule(tmp_path, {"event": "picked", "reward": 1.0, "color": "pink"})
    with pytest.raises(ConfigError, match="color"):
        load_task(p, KIND)
    data = yaml.safe_load(FORAGE_TASK.read_text())
    data["learning"]["split"] = {"epsilonn": 0.1}  # an ablation's override, misspelt
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ConfigError, match="epsilonn"):
        load_task(p, KIND)


def test_forage_task_file_loads() -> None:
    task = load_task(FORAGE_TASK)
    assert task.rewards[0].event == "picked" and task.gamma == 0.9
    assert task.learning.split.coverage == 0.85


@pytest.mark.parametrize("spec", ["discrete:10", "discretized:0", "discretized:-5",
                                  "discretized:x", "expert:3", ""])
def test_bad_representation(tmp_path: Path, foraging: ForagingConfig, small_task: TrainConfig,
                            spec: str) -> None:
    with pytest.raises(AffordError, match="representation: expected") as ei:
        run_train_policy(foraging, small_task, tmp_path / "r", representation=spec,
                         experiences=5, progress=False)
    assert "\n" not in str(ei.value)
    assert not (tmp_path / "r").exists()  # nothing written for a bad spec


def test_bad_experiences(tmp_path: Path, foraging: ForagingConfig, small_task: TrainConfig) -> None:
    with pytest.raises(AffordError, match="--experiences"):
        run_train_policy(foraging, small_task, tmp_path / "r", representation="expert",
                         experiences=0, progress=False)


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
@pytest.fixture()
def task_file(tmp_path: Path) -> Path:
    data = yaml.safe_load(FORAGE_TASK.read_text())
    data["evaluation"]["episodes"] = 2
    p = tmp_path / "small_task.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_cli_train_policy_smoke(tmp_path: Path, task_file: Path) -> None:
    out = tmp_path / "run"
    r = runner.invoke(app, ["train-policy", "--representation", "expert", "--experiences", "20",
                            "--out", str(out), "--task", str(task_file)])
    assert r.exit_code == 0, r.output
    for name in ("config.yaml", "experiences.mcap", "learning_curve.csv", "policy.yaml",
                 "state_space.json"):
        assert (out / name).is_file(), name
    exps = read_log(out).experiences
    assert len(exps) == 20
    assert all(e.src_state is not None and e.dest_state is not None for e in exps)
    with (out / "learning_curve.csv").open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["experiences", "states_visited", "eval_return", "eval_ci_low",
                       "eval_ci_high", "splits", "primitive_steps", "eval_success"]
    assert rows[1][0] == "0" and rows[-1][0] == "20"
    assert rows[1][6] == "0" and int(rows[-1][6]) > 0  # physics steps of the 20 experiences
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["train"]["representation"] == "expert"
    assert cfg["task"]["evaluation"]["episodes"] == 2
    pol = yaml.safe_load((out / "policy.yaml").read_text())
    assert pol["representation"] == "expert"
    assert set(pol["policy"]) <= {"nothing_visible", "large_visible", "small_far", "small_reach",
                                  "holding"}


def test_cli_train_policy_bad_representation(tmp_path: Path, task_file: Path) -> None:
    r = runner.invoke(app, ["train-policy", "--representation", "discretised:10",
                            "--experiences", "5", "--out", str(tmp_path / "x"),
                            "--task", str(task_file)])
    assert r.exit_code == 2
    assert "Traceback" not in r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1, r.output
    assert "representation: expected" in lines[0] and "'discretised:10'" in lines[0]


def test_cli_train_policy_acquired_without_conditions(tmp_path: Path, task_file: Path) -> None:
    r = runner.invoke(app, ["train-policy", "--representation", "acquired", "--experiences", "5",
                            "--out", str(tmp_path / "x"), "--task", str(task_file)])
    assert r.exit_code == 2
    assert "--conditions" in r.output and "Traceback" not in r.output


def test_code_defaults_match_the_shipped_task_file() -> None:
    """A task file that omits a learning key gets the value documented in configs/tasks."""
    assert TrainConfig().learning == load_task(FORAGE_TASK).learning


@pytest.mark.parametrize("kind", ["count", "ucb"])
def test_exploration_bonus_retries_a_penalised_action(foraging: ForagingConfig, kind: str) -> None:
    """In state s, find (reward 0) was tried many times and pick (reward -1) three times.
    The count bonus never brings pick back; the UCB bonus does once N(s) is large enough,
    because its bonus grows with ln N(s) while find's shrinks with n(s, find)."""
    from afford.policy.states import build_representation
    from afford.worlds.foraging import KIND

    task = load_task(ROOT / "configs" / "tasks" / "ablations" / "forage-red-rmax.yaml"
                     ).model_copy(deep=True)
    assert task.learning.explorer == "rmax"
    task.learning.epsilon = 0.0
    task.learning.bonus_kind = kind  # type: ignore[assignment]
    task.learning.bonus = 0.6
    rep = build_representation("expert", KIND, foraging)
    choices = {}
    for n_find in (50, 100):
        learner = Learner(rep, task, np.random.default_rng(0))
        assert learner.r_range == 2.0  # rewards +1 / -1 (and 0 when no rule matches)
        for _ in range(n_find):
            learner.model.add("s", "find", 0.0, "s", False)
        for _ in range(3):
            learner.model.add("s", "pick", -1.0, "s", False)
        for a in ("goto", "drop"):
            for _ in range(n_find):
                learner.model.add("s", a, 0.0, "s", False)
        learner.plan()
        choices[n_find] = learner.act("s")
    if kind == "count":
        assert choices == {50: "find", 100: "find"}
    else:
        assert choices == {50: "find", 100: "pick"}


@pytest.mark.parametrize("grow", [True, False])
def test_paper_test_grows_the_symbol_only_when_needed(rep: AcquiredRepresentation,
                                                      grow: bool) -> None:
    """High value iff small *and* red: the best one-test symbol is significant but short of
    coverage, so (grow: true) the GA's rule list makes the split; with grow: false, no split."""
    task = _split_task("paper")
    task.learning.split.grow = grow
    learner = Learner(rep, task, np.random.default_rng(0))
    rng = np.random.default_rng(11)
    for ep in range(80):
        # a quarter each of small/large x red/green: each single test covers 0.833 < 0.85
        size = float(rng.uniform(100, 245) if ep % 4 < 2 else rng.uniform(255, 400))
        color = COLORS[ep % 2]
        goto_episode(learner, ep, size, color, reaches=size <= 250 and color == "red")
    learner.plan()
    rec = learner.search_split(len(learner.exps))
    if grow:
        assert rec is not None and rec.action == "goto", rec
        assert "size(x)" in rec.rule and "color(x)" in rec.rule, rec.rule
        assert rec.coverage >= task.learning.split.coverage
    else:
        assert rec is None


@pytest.mark.parametrize("seed", [0, 1])
def test_one_row_labels_are_the_vectorised_labels(rep: AcquiredRepresentation, seed: int) -> None:
    """The learner labels one snapshot per experience by the per-row path
    (``label_of_row`` / ``RuleList.region_of_row``); it gives the vectorised labels, with splits,
    missing values (NaN: nothing visible or held) and every operator, relational ones included."""
    learner, _ = size_learner(rep, seed)
    assert learner.search_split(len(learner.exps)) is not None
    space = SNAPSHOT_SPACE
    held = make_test(space, space.index("held_color"), "!=", 0.0)
    rel = make_test(space, space.index("color"), "==", 0.0, other=space.index("held_color"))
    rel_ne = make_test(space, space.index("color"), "!=", 0.0, other=space.index("held_color"))
    odd = RuleList((Rule((held,), 1), Rule((rel,), 0), Rule((rel_ne,), 1)), 0, space)
    rep.add_split(rep.label(snap(None, holding=True)), odd)
    rng = np.random.default_rng(seed)
    snaps = []
    for _ in range(300):
        size = None if rng.random() < 0.2 else float(rng.uniform(100, 400))
        snaps.append(snap(size, float(rng.uniform(10, 1000)), COLORS[int(rng.integers(4))],
                          holding=bool(rng.random() < 0.4)))
    X = rep.features(snaps)
    assert np.isnan(X).any()
    want = rep.labels_of_features(X)
    assert [rep.label_of_row(x) for x in X] == want
    assert len(set(want)) >= 5
    for rl in [odd] + [c.rule_list for c in rep.conditions.conditions.values()]:
        assert [rl.region_of_row(x.tolist()) for x in X] == rl.regions(X).tolist()


@pytest.mark.parametrize("memory", ["none", "episode", "loops"])
def test_evaluation_cache_equals_fresh_evaluations(tmp_path: Path, foraging: ForagingConfig,
                                                   small_task: TrainConfig,
                                                   conditions_file: Path,
                                                   monkeypatch: pytest.MonkeyPatch,
                                                   memory: str) -> None:
    """The evaluator re-simulates an episode only when a greedy action it took changed or a
    split since touched a state it passed through; every cached evaluation must equal a fresh
    one (all episodes re-simulated), before and after splits, whatever the greedy memory."""
    from afford.evaluate import Evaluator

    task = small_task.model_copy(deep=True)
    task.learning.greedy.memory = memory
    task.evaluation.every = 10
    task.evaluation.episodes = 6
    cached = Evaluator.evaluate
    seen: list[tuple[int, int, int]] = []

    def checked(self: Evaluator, agent: Agent) -> tuple[float, float, float]:
        got = cached(self, agent)
        fresh = cached(Evaluator(self.world, self.task), agent)
        assert got == fresh
        seen.append((agent.split_version, self.episodes_simulated, len(agent.exps)))
        return got

    monkeypatch.setattr(Evaluator, "evaluate", checked)
    run_train_policy(foraging, task, tmp_path / "r", representation="acquired",
                     conditions=conditions_file, experiences=300, seed=6, progress=False,
                     log_experiences=False)
    assert seen[-1][0] >= 1  # a split happened (seed 6 splits at 140; evaluations after
    # it keep episodes that never passed the split state: without that check this test fails)
    assert seen[-1][1] < 6 * len(seen)  # and the cache did spare episodes


@pytest.mark.parametrize("pooled", [False, True])
def test_pooled_reward_split_over_aliased_states(rep: AcquiredRepresentation, pooled: bool) -> None:
    """pick gives +1 for a red object, 0 otherwise, both empty-handed (NEAR) and holding
    something (its own base state), 7 experiences each: fewer than min_experiences (8), so
    neither state is examined alone. ``split.pooled`` tests the 14 together, and the one
    symbol splits both states."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0}])
    task.learning.split.pooled = pooled
    learner = Learner(rep, task, np.random.default_rng(3))
    colors = ["red", "green", "red", "blue", "yellow", "red", "green"]
    ep = 0
    for holding in (False, True):
        for c in colors:
            src = snap(200.0, 50.0, c, holding=holding)
            feed(learner, exp(ep, 0, "pick", float(c == "red"), src,
                              snap(None, holding=True, color=c), terminated=True))
            ep += 1
    learner.plan()
    near, near_holding = rep.label(snap(200, 50)), rep.label(snap(200, 50, holding=True))
    assert near != near_holding
    rec = learner.search_split(len(learner.exps))
    if not pooled:
        assert rec is None and learner.splits == []
        return
    assert rec is not None and rec.kind == "reinforcement" and rec.action == "pick"
    assert [r.state for r in learner.splits] == sorted([near, near_holding])
    assert all(r.pooled == tuple(sorted([near, near_holding])) for r in learner.splits)
    assert "color(x)" in rec.rule and "red" in rec.rule, rec.rule
    for holding, state in ((False, near), (True, near_holding)):
        assert rep.label(snap(200, 50, "red", holding=holding)) == f"{state}:1"
        assert rep.label(snap(200, 50, "blue", holding=holding)) == f"{state}:0"
    assert learner.split_version == 1 and learner.split_parents[-1] == tuple(sorted([near, near_holding]))


@pytest.mark.parametrize("then", ["off", "confirmed", "merged"])
def test_provisional_split_is_confirmed_or_merged_back(rep: AcquiredRepresentation,
                                                       then: str) -> None:
    """pick pays +1 for red in NEAR, one episode (one unit) each: 3 red of 8 units can give p
    no lower than 2 / C(8, 3) = 0.036, so alpha 0.01 cannot split yet; ``provisional_alpha``
    0.1 splits at once. Two more episodes that keep the colour rule confirm it (p <= 0.01 at
    10 units, 5 red); two where red does not pay merge it back."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0}])
    task.learning.split.provisional_alpha = 0.0 if then == "off" else 0.1
    learner = Learner(rep, task, np.random.default_rng(3))

    def pick(ep: int, color: str, reward: float) -> None:
        feed(learner, exp(ep, 0, "pick", reward, snap(200.0, 50.0, color),
                          snap(None, holding=True, color=color), terminated=True))

    for ep, c in enumerate(["red", "green", "red", "blue", "yellow", "red", "green", "blue"]):
        pick(ep, c, float(c == "red"))
    learner.plan()
    near = rep.label(snap(200, 50))
    rec = learner.search_split(8)
    if then == "off":
        assert rec is None and learner.splits == []
        return
    assert rec is not None and rec.provisional and rec.action == "pick"
    assert rec.p_value is not None and 0.01 < rec.p_value <= 0.1 and "red" in rec.rule
    assert rep.label(snap(200, 50, "red")) == f"{near}:1"
    for ep, c in ((8, "red"), (9, "red")):
        pick(ep, c, 1.0 if then == "confirmed" else 0.0)
    learner.plan()
    assert learner.splitter is not None
    changed = learner.splitter.review_provisional(10)
    if then == "confirmed":
        assert not changed and not rec.provisional and rec.confirmed == 10
        assert rec.p_value is not None and rec.p_value <= 0.01
        assert learner.splits == [rec] and learner.splitter.merged == []
        return
    assert changed and learner.splits == [] and rep.splits == []
    assert learner.splitter.merged == [rec] and rec.merged == 10 and not rec.provisional
    assert rep.label(snap(200, 50, "red")) == near  # the parent state again
    assert learner.search_split(10) is None  # not examined again before it grows


@pytest.mark.parametrize("other", [0.0, 0.5])
def test_decisive_merges_back_a_split_no_greedy_action_depends_on(rep: AcquiredRepresentation,
                                                                   other: float) -> None:
    """pick in NEAR pays +1 for red and ``other`` for any other colour, one episode each, and
    the colour split is made. With ``other`` 0 the non-red child is better off not picking (an
    untried skill is worth 0, the first skill wins the tie): the split changes a greedy action
    and the review keeps it. With 0.5, pick is best in both children as in the parent: the
    review merges it back (``merged_by`` decision), the parent's label returns, and the same
    split is not made again while it still decides nothing; ``decisive: false`` keeps it."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0},
                                {"event": "picked", "reward": 0.5}])
    learner = Learner(rep, task, np.random.default_rng(3))
    colors = ["red", "green", "red", "blue", "yellow", "red", "green", "blue", "red", "yellow",
              "green", "red", "blue", "green"]
    for ep, c in enumerate(colors):
        feed(learner, exp(ep, 0, "pick", 1.0 if c == "red" else other, snap(200.0, 50.0, c),
                          snap(None, holding=True, color=c), terminated=True))
    learner.plan()
    near = rep.label(snap(200, 50))
    rec = learner.search_split(len(colors))
    assert rec is not None and rec.action == "pick" and "red" in rec.rule and not rec.provisional
    assert learner.splitter is not None
    splitter = learner.splitter
    assert not splitter.review_decisions(len(colors))  # not due before its experiences grow
    for ep, c in enumerate(["red", "blue", "green", "red"], start=len(colors)):
        feed(learner, exp(ep, 0, "pick", 1.0 if c == "red" else other, snap(200.0, 50.0, c),
                          snap(None, holding=True, color=c), terminated=True))
    learner.plan()
    n = len(learner.exps)
    if other == 0.0:
        assert not splitter.review_decisions(n) and learner.splits == [rec]
        return
    off = task.model_copy(deep=True)
    off.learning.split.decisive = False
    learner.task = off
    assert not splitter.review_decisions(n) and learner.splits == [rec]
    learner.task = task
    assert splitter.review_decisions(n)
    assert learner.splits == [] and rep.splits == [] and splitter.merged == [rec]
    assert rec.merged == n and rec.merged_by == "decision"
    assert rec.to_dict()["merged_by"] == "decision"
    assert rep.label(snap(200, 50, "red")) == near
    for ep, c in enumerate(["red", "blue", "green", "red", "yellow"], start=n):
        feed(learner, exp(ep, 0, "pick", 1.0 if c == "red" else other, snap(200.0, 50.0, c),
                          snap(None, holding=True, color=c), terminated=True))
    learner.plan()
    assert learner.search_split(len(learner.exps)) is None  # grown, significant, still no decision
    assert learner.splits == [] and rep.splits == []


def test_a_pooled_split_merged_by_decision_is_not_made_again(rep: AcquiredRepresentation) -> None:
    """As the pooled test above, but pick pays 0.5 for the other colours: the pooled colour split
    is made in both states, pick stays best in every child, so the reviews merge both back, and
    the pooled test, significant again once the experiences grew, splits neither again."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0},
                                {"event": "picked", "reward": 0.5}])
    learner = Learner(rep, task, np.random.default_rng(3))
    ep = 0

    def picks(colors: list[str]) -> None:
        nonlocal ep
        for holding in (False, True):
            for c in colors:
                feed(learner, exp(ep, 0, "pick", 1.0 if c == "red" else 0.5,
                                  snap(200.0, 50.0, c, holding=holding),
                                  snap(None, holding=True, color=c), terminated=True))
                ep += 1
        learner.plan()

    picks(["red", "green", "red", "blue", "yellow", "red", "green"])
    rec = learner.search_split(len(learner.exps))
    assert rec is not None and rec.pooled and len(learner.splits) == 2
    assert learner.splitter is not None
    splitter = learner.splitter
    picks(["red", "blue"])
    n = len(learner.exps)
    assert splitter.review_decisions(n) and splitter.review_decisions(n)  # one merge per look
    assert learner.splits == [] and [r.merged_by for r in splitter.merged] == ["decision"] * 2
    picks(["red", "green", "blue"])
    assert learner.search_split(len(learner.exps)) is None and learner.splits == []
    splitter._indecisive.clear()  # without the record of the merges, the same split returns
    assert learner.search_split(len(learner.exps)) is not None and len(learner.splits) == 2


def test_pooled_split_leaves_states_below_a_provisional_split_alone(
        rep: AcquiredRepresentation) -> None:
    """The pooled test (as in the test above) skips the states below a provisional split: a
    merge must be able to undo it without leaving splits of its children behind."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0}])
    learner = Learner(rep, task, np.random.default_rng(3))
    colors = ["red", "green", "red", "blue", "yellow", "red", "green"]
    for ep, (holding, c) in enumerate((h, c) for h in (False, True) for c in colors):
        feed(learner, exp(ep, 0, "pick", float(c == "red"), snap(200.0, 50.0, c, holding=holding),
                          snap(None, holding=True, color=c), terminated=True))
    learner.plan()
    assert learner.splitter is not None
    near = rep.label(snap(200, 50))
    assert learner.splitter._pooled_split(14, held=(near,)) is None  # one state left: no pool
    assert learner.splits == []
    assert learner.splitter._pooled_split(14) is not None and len(learner.splits) == 2


@pytest.mark.parametrize("evidence", [True, False])
def test_pooled_split_counts_states_where_the_action_always_succeeded(
        rep: AcquiredRepresentation, evidence: bool) -> None:
    """pick pays +1 for red in NEAR, 7 experiences (fewer than min_experiences, and one state:
    no pool of mixed states). Holding something, every pick succeeded on a red object and paid:
    evidence for the colour symbol, so the pooled test takes its experiences and splits NEAR,
    and the evidence state too (the symbol predicts all of its picks), whose non-red child
    starts empty. A state where pick failed (its outcome indicator) stays out of the pool: the
    vocabulary already says why it paid nothing there. Without ``split.pooled_evidence`` NEAR is
    alone and nothing is split."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0}])
    task.learning.split.pooled_evidence = evidence
    learner = Learner(rep, task, np.random.default_rng(3))
    ep = 0
    for c in ["red", "green", "red", "blue", "yellow", "red", "green"]:
        feed(learner, exp(ep, 0, "pick", float(c == "red"), snap(200.0, 50.0, c),
                          snap(None, holding=True, color=c), terminated=True))
        ep += 1
    for _ in range(5):
        feed(learner, exp(ep, 0, "pick", 1.0, snap(200.0, 50.0, "red", holding=True),
                          snap(None, holding=True, color="red"), terminated=True))
        ep += 1
    far = snap(200.0, 1000.0, "red")
    for _ in range(4):
        failed = dataclasses.replace(exp(ep, 0, "pick", 0.0, far, far), outcome="failure")
        feed(learner, failed)
        ep += 1
    learner.plan()
    near, near_holding = rep.label(snap(200, 50)), rep.label(snap(200, 50, holding=True))
    assert learner.splitter is not None
    mixed, succeeded = learner.splitter._pool()
    if not evidence:
        assert mixed["pick"] == [near] and succeeded == {}
        assert learner.search_split(len(learner.exps)) is None and learner.splits == []
        return
    assert mixed["pick"] == [near] and succeeded["pick"] == [near_holding]
    assert rep.label(far) not in succeeded["pick"]
    rec = learner.search_split(len(learner.exps))
    assert rec is not None and rec.pooled == (near, near_holding) and "red" in rec.rule, rec
    assert [r.state for r in learner.splits] == [near, near_holding]
    assert learner.splits[1].sizes == (0, 5)  # the evidence state's non-red child is empty
    assert rep.label(snap(200, 50, "red")) == f"{near}:1"
    assert rep.label(snap(200, 50, "red", holding=True)) == f"{near_holding}:1"
    assert rep.label(snap(200, 50, "blue", holding=True)) == f"{near_holding}:0"
    assert rep.label(far) == rep.label(snap(200.0, 1000.0, "blue"))  # the failed state: not split


@pytest.mark.parametrize("then", ["confirmed", "merged"])
def test_a_provisional_pooled_split_is_confirmed_or_merged_back_together(
        rep: AcquiredRepresentation, then: str) -> None:
    """The pooled test (two aliased states, 4 picks each, 3 of the 8 red: p >= 2 / C(8, 3) =
    0.036) is short of alpha but within ``provisional_alpha``: both states are split
    provisionally, as one split. Picks that keep the colour rule confirm both; picks where red no
    longer pays merge both back."""
    task = TrainConfig(rewards=[{"event": "picked", "color": "red", "reward": 1.0}])
    task.learning.split.provisional_alpha = 0.1
    learner = Learner(rep, task, np.random.default_rng(3))
    ep = 0

    def picks(near: list[str], holding_one: list[str], red_pays: bool = True) -> None:
        nonlocal ep
        for holding, colors in ((False, near), (True, holding_one)):
            for c in colors:
                feed(learner, exp(ep, 0, "pick", float(c == "red" and red_pays),
                                  snap(200.0, 50.0, c, holding=holding),
                                  snap(None, holding=True, color=c), terminated=True))
                ep += 1
        learner.plan()

    picks(["red", "green", "red", "blue"], ["red", "green", "yellow", "blue"])
    rec = learner.search_split(len(learner.exps))
    assert rec is not None and rec.pooled and rec.provisional and len(learner.splits) == 2
    assert rec.p_value is not None and 0.01 < rec.p_value <= 0.1
    assert all(r.provisional for r in learner.splits)
    assert learner.splitter is not None
    if then == "confirmed":
        picks(["red", "green", "red"], ["red", "blue", "red"])
        assert not learner.splitter.review_provisional(len(learner.exps))
        assert len(learner.splits) == 2
        assert all(not r.provisional and r.confirmed == len(learner.exps) for r in learner.splits)
        return
    picks(["red", "red", "green"], ["red", "red", "blue"], red_pays=False)
    assert learner.splitter.review_provisional(len(learner.exps))
    assert learner.splits == [] and rep.splits == []
    assert [r.merged_by for r in learner.splitter.merged] == ["evidence"] * 2
    near = rep.label(snap(200, 50))
    assert rep.label(snap(200, 50, "red")) == near
