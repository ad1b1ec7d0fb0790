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
