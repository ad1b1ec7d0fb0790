"""``afford.policy.explore``: the exploration rules (rmax, posterior sampling, MBIE-EB)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from afford.errors import ConfigError
from afford.policy.agent import Agent
from afford.policy.explore import MBIEExplorer, PosteriorExplorer, RMaxExplorer, make_explorer
from afford.policy.mdp import TableCache, solve, tables
from afford.policy.model import Model
from afford.policy.states import build_representation
from afford.policy.value_iteration import value_iteration
from afford.tasks import TaskConfig, load_task
from afford.types import Experience
from afford.worlds.foraging import KIND
from afford.worlds.foraging.config import ForagingConfig

ROOT = Path(__file__).resolve().parent.parent
FORAGE = ROOT / "configs" / "tasks" / "forage.yaml"


def _agent(foraging: ForagingConfig, explorer: str, seed: int = 0, **learning: object) -> Agent:
    task = load_task(FORAGE).model_copy(deep=True)
    task.learning.explorer = explorer  # type: ignore[assignment]
    task.learning.epsilon = 0.0
    for k, v in learning.items():
        setattr(task.learning, k, v)
    rep = build_representation("expert", KIND, foraging)
    return Agent(rep, task, np.random.default_rng(seed), KIND.skills)


def _near_tie(agent: Agent, n_find: int, n_goto: int) -> None:
    """State s: find succeeds (reward 1, ends) 80% of the time, goto 74%: a near-tie, with
    find tried far less often than goto; pick and drop are clearly worse (reward 0, stay)."""
    m = agent.model
    for n, a, p in ((n_find, "find", 0.8), (n_goto, "goto", 0.74)):
        k = round(n * p)
        for i in range(n):
            m.add("s", a, 1.0 if i < k else 0.0, "end" if i < k else "s", i < k)
    for a in ("pick", "drop"):
        for _ in range(30):
            m.add("s", a, 0.0, "s", False)
    agent.plan()


def test_solve_matches_value_iteration() -> None:
    m = Model(("a", "b"))
    rng = np.random.default_rng(3)
    for _ in range(200):
        s, a, d = rng.choice(["x", "y", "z"]), rng.choice(["a", "b"]), rng.choice(["x", "y", "z"])
        m.add(str(s), str(a), float(rng.random()), str(d), bool(rng.random() < 0.2))
    t = tables(m)
    n = np.maximum(t.n, 1.0)
    q = solve(t.r_sum / n, t.rows, t.cols, t.cnt / n[t.rows], len(t.states), 2, 0.9,
              fixed=t.n == 0, fixed_q=7.0, tol=1e-10)
    ref = value_iteration(m, 0.9, unknown_q=7.0, tol=1e-10)
    for i, s in enumerate(t.states):
        np.testing.assert_allclose(q[i], ref[s], atol=1e-8)


@pytest.mark.parametrize("states", [3, 40, 150])
def test_policy_iteration_and_value_iteration_agree(states: int) -> None:
    """Small models are solved by dense policy iteration, large ones by value iteration: both
    give eq. 9's Q (here every model size is solved both ways)."""
    import afford.policy.mdp as explore

    rng = np.random.default_rng(states)
    n_a, pairs = 4, states * 4
    rows = np.repeat(np.arange(pairs), 3)
    cols = rng.integers(states, size=rows.size)  # repeated destinations included
    w = rng.random(rows.size)
    end = rng.random(pairs)  # share of each pair's mass that ends the episode
    probs = w / np.bincount(rows, weights=w)[rows] * (1.0 - end[rows])
    reward = rng.normal(size=pairs)
    fixed = rng.random(pairs) < 0.1
    out = {}
    for dense in (0, 10_000):
        saved = explore.DENSE_STATES
        explore.DENSE_STATES = dense
        try:
            out[dense] = solve(reward, rows, cols, probs, states, n_a, 0.9, fixed=fixed,
                               fixed_q=3.0, tol=1e-10)
        finally:
            explore.DENSE_STATES = saved
    np.testing.assert_allclose(out[0], out[10_000], atol=1e-7)
    assert np.all(out[10_000][fixed.reshape(states, n_a)] == 3.0)


def test_merged_tables_are_the_tables_of_the_merged_labels() -> None:
    """tables(model, merge) (a split's review, afford.policy.splitter) gives the model built with
    the merged labels: the same states, counts and transitions, and the same solved Q."""
    rng = np.random.default_rng(11)
    acts = ("a", "b", "c")
    names = ["p:0", "p:1", "q", "r"]
    merge = {"p:0": "p", "p:1": "p"}
    split, merged = Model(acts), Model(acts)
    for _ in range(300):
        s, d = str(rng.choice(names)), str(rng.choice(names))
        a, r, end = str(rng.choice(acts)), float(rng.random()), bool(rng.random() < 0.2)
        split.add(s, a, r, d, end)
        merged.add(merge.get(s, s), a, r, merge.get(d, d), end)
    got, ref = tables(split, merge), tables(merged)
    assert got.states == ref.states == ["p", "q", "r"] and got.index == ref.index
    for name in ("n", "r_sum", "term"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), err_msg=name)
    dense = {}
    for t in (got, ref):
        p = np.zeros((t.n.size, len(t.states)))
        np.add.at(p, (t.rows, t.cols), t.cnt)
        dense[id(t)] = p
    np.testing.assert_array_equal(dense[id(got)], dense[id(ref)])
    qs = []
    for t in (got, ref):
        n = np.maximum(t.n, 1.0)
        qs.append(solve(t.r_sum / n, t.rows, t.cols, t.cnt / n[t.rows], 3, 3, 0.9,
                        fixed=t.n == 0, tol=1e-10))
    np.testing.assert_allclose(qs[0], qs[1], atol=1e-9)


class _Exp:
    def __init__(self, action: str, reward: float, terminated: bool) -> None:
        self.action, self.reward, self.terminated = action, reward, terminated


def test_table_cache_is_tables_of_the_model() -> None:
    """The incremental tables are tables(model) exactly (same entry order, same sums), after
    every experience and across a clear() with relabelled experiences."""
    rng = np.random.default_rng(5)
    acts = ("find", "goto", "pick")
    m = Model(acts)

    class View:
        model = m
        exps: list[_Exp] = []
        src_labels: list[str] = []
        dest_labels: list[str] = []

    cache = TableCache()
    names = [f"s{i}" for i in (7, 2, 9, 4, 11, 0)]  # first appearance != sorted order
    for step in range(400):
        if step == 250:  # a split: relabel everything, rebuild the model
            View.src_labels = [s + ":1" if s == "s2" else s for s in View.src_labels]
            View.dest_labels = [s + ":0" if s == "s9" else s for s in View.dest_labels]
            m.clear()
            for e, s, d in zip(View.exps, View.src_labels, View.dest_labels, strict=True):
                m.add(s, e.action, e.reward, d, e.terminated)
        k = min(len(names), 2 + step // 20)
        s, d = names[int(rng.integers(k))], names[int(rng.integers(k))]
        e = _Exp(acts[int(rng.integers(3))], float(rng.random() < 0.3) * 0.7, rng.random() < 0.2)
        View.exps.append(e)
        View.src_labels.append(s)
        View.dest_labels.append(d)
        m.add(s, e.action, e.reward, d, e.terminated)
        if step % 7 and step < 390:
            continue  # several experiences between draws, too
        got, ref = cache.get(View()), tables(m)  # type: ignore[arg-type]
        assert got.states == ref.states and got.index == ref.index
        for name in ("n", "r_sum", "term", "rows", "cols", "cnt"):
            np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)


def test_rmax_is_todays_rule(foraging: ForagingConfig) -> None:
    """The rmax explorer chooses as the agent did before explorers were options: optimistic Q
    plus the count bonus; an untried pair (worth R_max / (1 - gamma)) wins."""
    agent = _agent(foraging, "rmax")
    assert isinstance(agent.explorer, RMaxExplorer)
    _near_tie(agent, 12, 107)
    assert agent.act("s") == "find"  # the count bonus 0.3 / sqrt(12) > 0.3 / sqrt(107) ...
    agent.model.add("t", "goto", 0.0, "s", False)
    agent.plan()
    assert agent.act("t") == "find"  # untried find in t is worth 10
    assert agent.act("never-seen") == "find"  # skills[0]


def test_posterior_samples_both_sides_of_a_near_tie(foraging: ForagingConfig) -> None:
    """With find tried 12 times and goto 107, the posterior keeps choosing find a fair share of
    the time (its estimate is uncertain), and the worse pick / drop less often (they return to s
    with reward 0, worth gamma * V(s) ~ 0.72, and their never-observed outcomes carry prior
    mass: close enough that a draw sometimes prefers them)."""
    agent = _agent(foraging, "posterior")  # resample: step
    assert isinstance(agent.explorer, PosteriorExplorer)
    _near_tie(agent, 12, 107)
    counts: Counter[str] = Counter()
    for _ in range(300):
        agent.model.add("u", "drop", 0.0, "u", False)  # a new experience: a new draw
        counts[agent.act("s")] += 1
    assert counts["find"] > counts["pick"] and counts["find"] > counts["drop"], counts
    assert counts["find"] >= 0.15 * 300 and counts["goto"] >= 0.15 * 300, counts


def test_posterior_draws_once_per_episode(foraging: ForagingConfig) -> None:
    agent = _agent(foraging, "posterior", posterior=type(load_task(FORAGE).learning.posterior)(
        resample="episode"))
    _near_tie(agent, 12, 107)
    first = agent.act("s")
    key = agent.explorer._key  # type: ignore[attr-defined]
    agent.model.add("u", "drop", 0.0, "u", False)  # mid-episode: the draw is kept
    assert agent.act("s") == first and agent.explorer._key == key  # type: ignore[attr-defined]
    agent.split_version += 1  # a split relabels the model: a new draw
    agent.act("s")
    assert agent.explorer._key != key  # type: ignore[attr-defined]


def test_posterior_untried_pairs_are_prior_draws(foraging: ForagingConfig) -> None:
    """An untried pair is worth a draw from the prior, not R_max / (1 - gamma): its sampled Q
    stays within the reward range over one step plus the discounted values of known states."""
    agent = _agent(foraging, "posterior")
    _near_tie(agent, 12, 107)
    agent.model.add("t", "goto", 0.0, "s", False)
    agent.act("t")
    q = agent.explorer._q["t"]  # type: ignore[attr-defined]
    assert np.all(q < agent.q_opt_value)


def test_mbie_propagates_the_bonus(foraging: ForagingConfig) -> None:
    """MBIE-EB: a state whose only exit leads to an uncertain pair is worth more than with a
    decision-time bonus; an untried pair is worth (R_max + beta * range) / (1 - gamma)."""
    agent = _agent(foraging, "mbie")
    assert isinstance(agent.explorer, MBIEExplorer)
    _near_tie(agent, 12, 107)
    assert agent.act("s") == "find"
    agent.model.add("t", "goto", 0.0, "s", False)
    assert agent.act("t") == "find"  # untried
    q = agent.explorer._q["t"]  # type: ignore[attr-defined]
    beta = agent.task.learning.mbie.beta
    assert q[0] == pytest.approx((1.0 + beta) / 0.1)
    # goto from t (tried once) carries t's bonus plus the discounted bonus-laden value of s
    v_s = float(np.max(agent.explorer._q["s"]))  # type: ignore[attr-defined]
    assert q[1] == pytest.approx(beta + 0.9 * v_s, rel=1e-4)


def test_posterior_optimistic_untried(foraging: ForagingConfig) -> None:
    """untried: optimistic keeps rmax's value for untried pairs and samples the tried ones."""
    agent = _agent(foraging, "posterior", posterior=type(load_task(FORAGE).learning.posterior)(
        untried="optimistic"))
    _near_tie(agent, 12, 107)
    agent.model.add("t", "goto", 0.0, "s", False)
    assert agent.act("t") == "find"
    q = agent.explorer._q["t"]  # type: ignore[attr-defined]
    assert q[0] == pytest.approx(agent.q_opt_value) and q[1] < agent.q_opt_value
    assert agent.act("never-seen") == "find"


@pytest.mark.parametrize("explorer", ["rmax", "posterior", "mbie"])
def test_explorers_are_deterministic_per_seed(foraging: ForagingConfig, explorer: str) -> None:
    def actions(seed: int) -> list[str]:
        agent = _agent(foraging, explorer, seed=seed, epsilon=0.2)
        _near_tie(agent, 12, 20)
        out = []
        for i in range(40):
            agent.model.add("s", "goto", 0.0, "s", i % 5 == 4)
            agent.exps.append(_Ended(i % 5 == 4))  # type: ignore[arg-type]
            agent.plan()
            out.append(agent.act("s"))
        return out

    assert actions(1) == actions(1)


class _Ended:
    """The two fields of an experience that Agent.episode_ended reads."""

    def __init__(self, ended: bool) -> None:
        self.terminated = ended
        self.truncated = False


def test_make_explorer_names() -> None:
    lc = TaskConfig().learning
    assert type(make_explorer(lc)).__name__ == "PosteriorExplorer"  # forage's shipped explorer
    assert load_task(FORAGE).learning.explorer == "posterior"
    for name, cls in (("rmax", RMaxExplorer), ("posterior", PosteriorExplorer),
                      ("mbie", MBIEExplorer)):
        assert isinstance(make_explorer(lc.model_copy(update={"explorer": name})), cls)


@pytest.mark.parametrize("text, match", [
    ("learning:\n  explorer: thompson\n", r"key 'learning\.explorer'"),
    ("learning:\n  posterior: {prior_count: 0}\n", r"key 'learning\.posterior\.prior_count'"),
    ("learning:\n  posterior: {resample: always}\n", r"key 'learning\.posterior\.resample'"),
    ("learning:\n  mbie: {beta: -1}\n", r"key 'learning\.mbie\.beta'"),
])
def test_bad_explorer_config_is_a_one_line_error(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "t.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match) as e:
        load_task(p)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("prior, low, high", [("beta", 0.45, 0.55), ("pooled", 0.0, 0.03)])
def test_pooled_reward_prior_follows_the_task_s_reward_rate(foraging: ForagingConfig, prior: str,
                                                            low: float, high: float) -> None:
    """reward_prior: pooled centres an untried pair's reward draw on the pooled rate of every
    experience (here 2 rewards in 200, rescaled), where Beta(1, 1) draws around 1/2."""
    agent = _agent(foraging, "posterior", posterior=type(load_task(FORAGE).learning.posterior)(
        reward_prior=prior))
    for i in range(200):
        agent.model.add("s" if i % 2 else "t", "goto", 1.0 if i in (3, 150) else 0.0, "s", False)
    agent.exps.extend(_Ended(False) for _ in range(200))  # type: ignore[misc]
    agent.plan()
    agent.act("s")  # draws an MDP: the pooled statistics of this model
    ex = agent.explorer
    assert isinstance(ex, PosteriorExplorer)
    draws = ex._rewards(agent, np.zeros(4000), np.zeros(4000))
    assert low <= float(np.mean(draws)) <= high


def _learned(agent: Agent) -> None:
    """pick pays 1 in s and stays there (worth ~10); every other skill ends with 0."""
    for skill in agent.skills:
        for _ in range(20):
            if skill == "pick":
                _step(agent, "s", skill, "s", reward=1.0)
            else:
                _step(agent, "s", skill, "end", ended=True)


def _step(agent: Agent, state: str, action: str, dest: str, reward: float = 0.0,
          ended: bool = False) -> None:
    agent.add(Experience(episode=0, step=len(agent.exps), action=action, outcome="success",
                         degree=1.0, reward=reward, src=None, dest=None, t_start=0.0, t_end=0.0,
                         terminated=ended, truncated=False, src_state=state, dest_state=dest),
              None, None)
    agent.plan()


@pytest.mark.parametrize("explorer", ["posterior", "rmax", "mbie"])
def test_a_skill_is_taken_once_per_target_in_an_episode(foraging: ForagingConfig,
                                                        explorer: str) -> None:
    """learning.once_per_target: in one episode, a skill taken from a state on one target
    object is not taken there on it again while another skill is left; another target, a new
    episode, or a snapshot without a target (None) may take it again. Without the rule the
    explorer repeats its choice: pick pays in s every time."""
    agent = _agent(foraging, explorer)
    off = _agent(foraging, explorer, once_per_target=False)
    for a in (agent, off):
        _learned(a)
    assert [off.act("s", 5) for _ in range(3)] == ["pick"] * 3
    assert agent.act("s", 5) == "pick"
    _step(agent, "s", "pick", "s", reward=1.0)
    second = agent.act("s", 5)
    assert second != "pick"
    _step(agent, "s", second, "s")
    third = agent.act("s", 5)
    assert third not in ("pick", second)
    assert agent.act("s", 7) == "pick"  # another object
    assert agent.act("s", None) == "pick"  # no target: no unit to count
    _step(agent, "s", "find", "end", ended=True)  # the episode ends
    assert agent.act("s", 5) == "pick"


def test_every_skill_taken_on_a_target_leaves_the_choice_to_the_explorer(
        foraging: ForagingConfig) -> None:
    agent = _agent(foraging, "rmax")
    _learned(agent)
    taken = [agent.act("s", 3) for _ in range(len(agent.skills) + 1)]
    assert sorted(taken[:4]) == sorted(agent.skills)
    assert taken[4] == "pick"  # all four taken on it: the explorer's own choice again
