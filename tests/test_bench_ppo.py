"""bench/ppo.py, the Stable-Baselines3 PPO baseline (issue 21 item 4): a tiny PPO run end to end,
evaluated on the afford task's own evaluation layouts, and the task's reward rules."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

pytest.importorskip("minigrid", reason="needs the optional extra: pip install 'afford[minigrid]'")
pytest.importorskip("stable_baselines3",
                    reason="bench/ppo.py needs the optional extra: pip install 'afford[baselines]'")

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def ppo() -> ModuleType:
    spec = importlib.util.spec_from_file_location("afford_bench_ppo", ROOT / "bench" / "ppo.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["afford_bench_ppo"] = mod
    spec.loader.exec_module(mod)
    return mod


def _afford_layouts(task_name: str, ppo: ModuleType, n: int) -> list[bytes]:
    """The grids (and agent pose) afford's evaluator plays: episode i of the task's evaluation
    seed through the minigrid world's own reset."""
    from afford.seeds import episode_rng
    from afford.worlds import kind_of

    cfg, task = ppo.load(task_name)
    world = kind_of(cfg).make(cfg)
    out = []
    for i in range(n):
        world.reset(episode_rng(task.evaluation.seed, i))
        b = world.env.unwrapped
        out.append(b.grid.encode().tobytes() + bytes([*b.agent_pos, b.agent_dir]))
    return out


def _layout(env_seed: int, ppo: ModuleType, task_name: str) -> bytes:
    cfg, task = ppo.load(task_name)
    env = ppo.make_env(cfg, task)
    env.reset(seed=env_seed)
    b = env.unwrapped
    return b.grid.encode().tobytes() + bytes([*b.agent_pos, b.agent_dir])


def test_tiny_ppo_is_evaluated_on_the_tasks_layouts(ppo: ModuleType,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[list[int]] = []
    evaluate = ppo.evaluate

    def spy(act, cfg, task, seeds):  # noqa: ANN001, ANN202
        seen.append([int(s) for s in seeds])
        return evaluate(act, cfg, task, seeds)

    monkeypatch.setattr(ppo, "evaluate", spy)
    rows = ppo.train_ppo("fetch", 0, budget=512, every=256, episodes=3, n_envs=2)
    # the policy before learning, after the first update (2 envs x n_steps 128), at the end
    assert [r["primitive_steps"] for r in rows] == [0, 256, 512]
    assert all(0.0 <= r["success"] <= 1.0 and r["env"] == "MiniGrid-Fetch-8x8-N3-v0"
               for r in rows)
    assert len(seen) == 3 and seen[0] == seen[1] == seen[2]
    afford = _afford_layouts("fetch", ppo, 3)
    assert [_layout(s, ppo, "fetch") for s in seen[0]] == afford
    assert len(set(afford)) == 3  # three different layouts, so the check can fail


def test_fetch_pays_for_any_ball_not_the_mission_object(ppo: ModuleType) -> None:
    """The afford task's rule (+1 for a ball, 0 for a key), not Minigrid's mission reward."""
    from minigrid.core.world_object import Ball, Key

    cfg, task = ppo.load("fetch")
    paid = {}
    for obj in (Ball("red"), Key("red")):
        env = ppo.make_env(cfg, task)
        env.reset(seed=0)
        b = env.unwrapped
        b.targetType, b.targetColor = "key", "blue"  # Minigrid would pay neither
        b.grid.set(*b.front_pos, obj)
        _, r, term, _, _ = env.step(b.actions.pickup)
        assert term
        paid[obj.type] = r
    assert paid == {"ball": 1.0, "key": 0.0}


def test_doorkey_pays_minigrids_reward(ppo: ModuleType) -> None:
    from minigrid.core.world_object import Goal

    cfg, task = ppo.load("doorkey")
    env = ppo.make_env(cfg, task)
    env.reset(seed=0)
    b = env.unwrapped
    b.grid.set(*b.front_pos, Goal())
    _, r, term, _, _ = env.step(b.actions.forward)
    assert term and r == pytest.approx(1 - 0.9 * 1 / b.max_steps)
    assert ppo.first_reach([(0, 0.0), (100, 0.93), (200, 0.5)]) == 100
    assert ppo.first_reach([(0, 0.0), (100, 0.89)]) is None
    assert np.isfinite(r)


def test_tabular_q_on_the_tasks_reward(ppo: ModuleType) -> None:
    rows = ppo.train_q("fetch", 0, budget=250, every=100, episodes=3)
    assert [r["primitive_steps"] for r in rows] == [0, 100, 200, 250]
    assert all(r["method"] == "q-learning" and 0.0 <= r["success"] <= 1.0 for r in rows)
