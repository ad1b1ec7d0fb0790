"""The episode engine is the one loop: simulate, train-policy, evaluation and the Gymnasium env
all step their episodes through ``afford.episode.Episode``; its rules are the task's."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from conftest import EXPLORE

import afford.episode as engine
from afford.episode import Episode, SinkBase, Step, run_episode
from afford.evaluate import Evaluator
from afford.policy.agent import Agent
from afford.seeds import episode_rng
from afford.simulate import run_simulate
from afford.tasks import TaskConfig, load_task
from afford.train_policy import run_train_policy
from afford.worlds import kind_of
from afford.worlds.foraging import KIND, ForagingConfig
from afford.worlds.foraging.representations import ExpertRepresentation

ROOT = Path(__file__).resolve().parent.parent
FORAGE = load_task(ROOT / "configs" / "tasks" / "forage.yaml")


@pytest.fixture()
def steps(monkeypatch: pytest.MonkeyPatch) -> Counter[int]:
    """Counts Episode.step calls per world instance (id)."""
    calls: Counter[int] = Counter()
    real = Episode.step

    def counted(self: Episode, skill: str) -> Step:
        calls[id(self.world)] += 1
        return real(self, skill)

    monkeypatch.setattr(engine.Episode, "step", counted)
    return calls


def test_simulate_runs_on_the_engine(steps: Counter[int], foraging: ForagingConfig,
                                     tmp_path: Path) -> None:
    s = run_simulate(foraging, EXPLORE, tmp_path / "sim", experiences=45, seed=2, progress=False)
    assert s.experiences == 45 and sum(steps.values()) == 45 and len(steps) == 1


def test_train_policy_runs_on_the_engine(steps: Counter[int], foraging: ForagingConfig,
                                         tmp_path: Path) -> None:
    task = FORAGE.model_copy(deep=True)
    task.evaluation.episodes = 3
    task.evaluation.every = 10
    res = run_train_policy(foraging, task, tmp_path / "t", representation="expert",
                           experiences=30, seed=1, progress=False, log_experiences=False)
    assert res.curve[-1].experiences == 30
    counts = sorted(steps.values())
    # two worlds: the learner's (exactly its 30 experiences) and the evaluator's
    assert len(counts) == 2 and 30 in counts


def test_evaluation_runs_on_the_engine(steps: Counter[int], foraging: ForagingConfig) -> None:
    task = FORAGE.model_copy(deep=True)
    task.evaluation.episodes = 4
    agent = Agent(ExpertRepresentation(foraging), task, np.random.default_rng(0), KIND.skills)
    ev = Evaluator(KIND.make(foraging), task)
    mean, lo, hi = ev.evaluate(agent)
    assert ev.episodes_simulated == 4 and sum(steps.values()) >= 4
    assert lo <= mean <= hi


def test_gym_env_runs_on_the_engine(steps: Counter[int]) -> None:
    import afford.envs  # noqa: F401 - registers the env

    env = gym.make("afford/Foraging-v0")
    env.reset(seed=3)
    for a in (0, 1, 2):
        env.step(a)
    assert sum(steps.values()) == 3


class _Fixed:
    def __init__(self, skill: str) -> None:
        self.skill = skill

    def act(self, snapshot: Any) -> str:
        return self.skill


def test_truncation_budget_and_sinks(foraging: ForagingConfig) -> None:
    world = KIND.make(foraging)
    task = TaskConfig(max_actions=4, terminate_when=None)
    seen: list[str] = []

    class Sink(SinkBase):
        def episode_start(self, index: int, world: Any, seed: int) -> None:
            seen.append(f"start{index}")

        def step(self, step: Step) -> None:
            seen.append(step.experience.action)

        def episode_end(self, end: engine.EpisodeEnd) -> None:
            seen.append(f"end{end.length}")

    end = run_episode(world, task, _Fixed("find"), episode_rng(0, 0), sinks=[Sink()])
    assert end.length == 4 and seen == ["start0", "find", "find", "find", "find", "end4"]
    ep = Episode(world, task, episode_rng(0, 0))
    flags = [ep.step("find").experience.truncated for _ in range(4)]
    assert flags == [False, False, False, True] and ep.done
    with pytest.raises(RuntimeError):
        ep.step("find")
    short = run_episode(world, task, _Fixed("find"), episode_rng(0, 0), budget=2)
    assert short.length == 2


def test_termination_and_reward_are_the_tasks(foraging: ForagingConfig) -> None:
    """A pick of a small object in reach: reward 1 and terminated under forage, reward and no
    termination under explore; the discounted return is sum gamma^t r_t."""
    world = kind_of(foraging).make(foraging)
    from afford.worlds.foraging.expert import expert_action

    class Expert:
        def act(self, snapshot: Any) -> str:
            return expert_action(snapshot, foraging)

    for i in range(20):
        end = run_episode(world, FORAGE, Expert(), episode_rng(5, i), keep_steps=True)
        last = end.steps[-1].experience
        if last.terminated:
            assert last.action == "pick" and last.reward == 1.0
            assert end.discounted == pytest.approx(FORAGE.gamma ** (end.length - 1))
            assert [s.result.events[0].kind for s in end.steps if s.result.events] == ["picked"]
            break
    else:
        pytest.fail("the expert never picked an object in 20 episodes")
    explore = EXPLORE.model_copy(update={"start_holding": False})
    end = run_episode(world, explore, Expert(), episode_rng(5, i), keep_steps=True)
    picks = [s.experience for s in end.steps if s.experience.action == "pick"
             and s.experience.reward == 1.0]
    assert picks and not picks[0].terminated  # exploration goes on after a pick



def test_world_truncation_is_a_truncation_not_a_termination() -> None:
    """A world's own time limit (``SkillResult.world_truncated``) ends the episode as a
    truncation: the learner's model bootstraps from its last state (not absorbing)."""
    from fake_world import KIND as CORRIDOR
    from fake_world import CorridorConfig

    from afford.policy.model import Model

    world = CORRIDOR.make(CorridorConfig(time_limit=3))
    task = TaskConfig(max_actions=10, terminate_when=None, rewards=[])
    end = run_episode(world, task, _Fixed("look"), episode_rng(0, 0), keep_steps=True)
    flags = [(s.experience.terminated, s.experience.truncated) for s in end.steps]
    assert flags == [(False, False), (False, False), (False, True)]
    assert [s.result.steps for s in end.steps] == [1, 1, 1]  # filled from physics_steps
    model = Model(CORRIDOR.skills)
    last = end.steps[-1].experience
    model.add("a", last.action, last.reward, "a", last.terminated)
    assert model.continue_probs("a", "look") == {"a": 1.0}  # not absorbing


def test_learning_curve_counts_primitive_steps_and_success(tmp_path: Path) -> None:
    import fake_world

    import afford.worlds as worlds

    worlds.register(fake_world.KIND)
    task = TaskConfig(max_actions=5, terminate_when={},
                      rewards=[{"event": "grabbed", "reward": 1.0}],
                      evaluation={"every": 10, "episodes": 4})
    res = run_train_policy(fake_world.CorridorConfig(), task, tmp_path / "run",
                           representation="naive", experiences=20, progress=False)
    rows = (tmp_path / "run" / "learning_curve.csv").read_text().splitlines()
    assert rows[0].endswith(",splits,primitive_steps,eval_success")
    assert [c.primitive_steps for c in res.curve] == [0, 10, 20]  # one step per skill
    assert [r.split(",")[6] for r in rows[1:]] == ["0", "10", "20"]
    assert all(0.0 <= c.eval_success <= 1.0 for c in res.curve)
    assert res.curve[-1].eval_success == pytest.approx(
        sum(e.discounted_return > 0 for e in _evaluate_returns(res, task)) / 4)


def _evaluate_returns(res: Any, task: TaskConfig) -> list[Any]:
    import fake_world

    ev = Evaluator(fake_world.KIND.make(fake_world.CorridorConfig()), task)
    ev.evaluate(res.agent)
    return [ev.cache[i] for i in range(task.evaluation.episodes)]
