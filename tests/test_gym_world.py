"""afford.worlds.gym: a plain Gymnasium env with Python skills is a world (FrozenLake-v1 here);
docs/worlds.md runs the whole tutorial (tests/test_docs_worlds.py)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from afford.conditions.features import Feature
from afford.errors import AffordError
from afford.worlds.check import check_world
from afford.worlds.gym import Control, GymSnapshot, gym_world

pytest.importorskip("gymnasium.envs.toy_text", reason="gymnasium's toy_text envs are missing")


def _right(ctl: Control) -> bool:
    before = ctl.record["pos"]
    ctl.step(2)
    return ctl.record["pos"] != before


def _spin(ctl: Control) -> bool:
    while True:  # never finishes on its own: cut off at max_steps
        ctl.step(0)


def _down_all(ctl: Control) -> bool:
    while not ctl.done:
        ctl.step(1)
    return ctl.terminated


KIND = gym_world(
    "lake-test", make_env=lambda cfg: gymnasium.make("FrozenLake-v1", is_slippery=False),
    skills={"right": _right, "spin": _spin, "down_all": _down_all},
    features=[Feature("pos", "num", "cell index"), Feature("start", "bool", "on the start")],
    observe=lambda env, obs: {"pos": int(obs), "start": int(obs) == 0}, max_steps=7)


def test_passes_check_world() -> None:
    verdicts = check_world(KIND)
    assert all(v.passed for v in verdicts), [v.line() for v in verdicts]


def test_results_carry_the_envs_steps_reward_and_end() -> None:
    w = KIND.make(KIND.config())
    s0 = w.reset(np.random.default_rng(0))
    assert s0 == GymSnapshot(0.0, (("pos", 0), ("start", True)))
    r = w.run_skill("right")
    assert (r.outcome, r.steps, r.t_start, r.t_end) == ("success", 1, 0.0, 1.0)
    assert w.snapshot()["pos"] == 1
    r = w.run_skill("spin")
    assert r.outcome == "failure" and r.steps == 7 and w.physics_steps == 8
    r = w.run_skill("down_all")  # column 0 from the top: the hole at row 3 ends it, reward 0
    assert r.world_terminated and r.world_reward == 0.0 and r.outcome == "success"
    assert KIND.config().kind == "lake-test" and KIND.world_reward


def test_starting_holding_is_a_one_line_error() -> None:
    w = KIND.make(KIND.config())
    with pytest.raises(AffordError, match=r"^start_holding: the lake-test world starts as its "
                                          r"Gymnasium env resets"):
        w.reset(np.random.default_rng(0), start_holding=0.25)


def test_unknown_skill() -> None:
    w = KIND.make(KIND.config())
    w.reset(np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"skill: expected one of \['right', 'spin', 'down_all'\]"):
        w.run_skill("jump")
