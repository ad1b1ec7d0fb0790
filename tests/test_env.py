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


# ---------------------------------------------------------------- every world is an env (#23)
def test_minigrid_worlds_are_envs_through_their_feature_row() -> None:
    """Minigrid declares no observation encoder: the observation is its feature row, and the
    task the world's own (DoorKey's, Fetch's)."""
    import pytest

    pytest.importorskip("minigrid", reason="the minigrid extra is not installed")
    from afford.envs import SkillEnv
    from afford.worlds import get_kind

    lang = get_kind("minigrid").language
    for world, task in (("world/minigrid-doorkey", "minigrid-doorkey"),
                        ("world/minigrid-fetch", "minigrid-fetch")):
        env = SkillEnv(world)
        assert env.task.name == task
        nullable = sum(f.kind != "bool" for f in lang.space.features)
        assert env.observation_space.shape == (lang.space.dim + nullable,)
        check_env(env, skip_render_check=True)
        obs, info = env.reset(seed=0)
        row = lang.featurize([info["snapshot"]])[0]
        assert np.array_equal(obs[:lang.space.dim], np.nan_to_num(row, nan=0.0).astype(np.float32))
        assert env.observation_space.contains(obs)


def test_a_world_without_encoder_drawing_or_task() -> None:
    import pytest
    fake_world = pytest.importorskip("fake_world")
    from afford import worlds
    from afford.envs import SkillEnv
    from afford.tasks import TaskConfig

    worlds.register(fake_world.KIND)
    with pytest.raises(ValueError, match=r"^task: the corridor world ships no task"):
        SkillEnv(fake_world.CorridorConfig())
    task = TaskConfig(name="grab", rewards=[{"event": "grabbed", "reward": 1.0}])
    env = SkillEnv(fake_world.CorridorConfig(), task)
    check_env(env, skip_render_check=True)
    with pytest.raises(ValueError, match=r"^render_mode: the corridor world declares no drawing"):
        SkillEnv(fake_world.CorridorConfig(), task, render_mode="rgb_array")
    with pytest.raises(ValueError, match=r"^render_mode: expected None or 'rgb_array'"):
        SkillEnv(fake_world.CorridorConfig(), task, render_mode="human")


def test_rgb_array_draws_the_scene_as_it_is_now() -> None:
    """The picked object leaves the drawing; a pickled copy mid-episode draws the same picture."""
    import pickle

    from afford.worlds.foraging.expert import expert_action

    env = gym.make("afford/Foraging-v0", render_mode="rgb_array").unwrapped
    assert env.render_mode == "rgb_array"
    _, info = env.reset(seed=1)
    first = env.render()
    assert first.dtype == np.uint8 and first.shape == (480, 480, 3)
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 10  # walls, objects, robot
    n = len(env._scene.records())
    _, _, _, _, info = env.step(0)  # find
    assert np.array_equal(pickle.loads(pickle.dumps(env)).render(), env.render())
    for _ in range(20):
        a = ("find", "goto", "pick", "drop").index(expert_action(info["snapshot"], env.cfg))
        _, _, term, _, info = env.step(a)
        if term:
            break
    assert term and len(env._scene.records()) == n - 1
    now = env.render()
    assert not np.array_equal(now, first)
    check_env(gym.make("afford/Foraging-v0", render_mode="rgb_array").unwrapped)
