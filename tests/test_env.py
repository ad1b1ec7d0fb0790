from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import afford  # noqa: F401  (registers the env)


def test_check_env() -> None:
    env = gym.make("afford/Foraging-v0")
    check_env(env.unwrapped, skip_render_check=True)


def test_seeded_resets_reproduce() -> None:
    def rollout(seed: int) -> list[tuple]:
        env = gym.make("afford/Foraging-v0")
        obs, _ = env.reset(seed=seed)
        out = [tuple(obs)]
        rng = np.random.default_rng(0)
        for _ in range(25):
            obs, r, term, trunc, info = env.step(int(rng.integers(4)))
            out.append((tuple(obs), r, term, trunc, info["outcome"]))
            if term or trunc:
                obs, _ = env.reset()
                out.append(tuple(obs))
        return out

    assert rollout(3) == rollout(3)
    assert rollout(3) != rollout(4)


def test_terminated_when_holding() -> None:
    env = gym.make("afford/Foraging-v0").unwrapped
    from afford.worlds.foraging.expert import expert_action

    obs, info = env.reset(seed=1)
    for _ in range(20):
        a = ("find", "goto", "pick", "drop").index(expert_action(info["snapshot"], env.cfg))
        obs, r, term, trunc, info = env.step(a)
        if term:
            assert r == 1.0 and info["snapshot"].holding
            return
    raise AssertionError("expert never picked up an object")


def test_make_takes_shipped_names_and_files() -> None:
    from afford.resources import config_path

    env = gym.make("afford/Foraging-v0", world="world/sparse", task="tasks/forage-red")
    assert env.unwrapped.cfg.objects.count == 3 and env.unwrapped.task.name == "forage-red"
    env = gym.make("afford/Foraging-v0", world=config_path("world/sparse"))
    assert env.unwrapped.cfg.objects.count == 3 and env.unwrapped.task.name == "forage"
    import pytest

    from afford.errors import ConfigError

    with pytest.raises(ConfigError, match=r"world/nope") as e:
        gym.make("afford/Foraging-v0", world="world/nope")
    assert "\n" not in str(e.value)


def test_pickled_and_copied_envs_continue_as_the_original() -> None:
    """Vector envs with the spawn start method pickle the env; tools deep-copy it: before the
    first reset and mid-episode, a copy steps exactly as the original."""
    import copy
    import pickle

    env = gym.make("afford/Foraging-v0", world="world/sparse")
    fresh = pickle.loads(pickle.dumps(env))
    assert fresh.reset(seed=5)[0].tobytes() == env.reset(seed=5)[0].tobytes()
    rng = np.random.default_rng(0)
    for _ in range(6):
        env.step(int(rng.integers(4)))
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    actions = [int(a) for a in rng.integers(0, 4, 30)]

    def rollout(e: gym.Env) -> list[tuple]:
        out = []
        for a in actions:
            obs, r, term, trunc, info = e.step(a)
            out.append((obs.tobytes(), r, term, trunc, info["outcome"]))
            if term or trunc:
                obs, _ = e.reset()
                out.append(obs.tobytes())
        return out

    want = rollout(env)
    assert [rollout(c) for c in copies] == [want, want]
