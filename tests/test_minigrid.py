"""The Minigrid world (afford/worlds/minigrid): skills' outcomes against Minigrid's ground truth
on scripted layouts and on random play, the feature language, seeding and determinism, and a
tiny simulate -> learn-conditions -> train-policy -> replay run.

Skipped as a whole without the optional extra (``pip install 'afford[minigrid]'``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("minigrid", reason="the minigrid world needs the optional extra: "
                                       "pip install 'afford[minigrid]'")

import gymnasium  # noqa: E402
from minigrid.core.grid import Grid  # noqa: E402
from minigrid.core.mission import MissionSpace  # noqa: E402
from minigrid.core.world_object import Ball, Box, Door, Goal, Key, Wall  # noqa: E402
from minigrid.minigrid_env import MiniGridEnv  # noqa: E402

from afford.errors import AffordError, ConfigError  # noqa: E402
from afford.tasks import load_task  # noqa: E402
from afford.worlds import kind_of, load_world_config, validate_world_config  # noqa: E402
from afford.worlds.minigrid import KIND  # noqa: E402
from afford.worlds.minigrid.config import MinigridConfig  # noqa: E402
from afford.worlds.minigrid.planning import RIGHT  # noqa: E402
from afford.worlds.minigrid.skills import Execution  # noqa: E402
from afford.worlds.minigrid.types import Snapshot  # noqa: E402
from afford.worlds.minigrid.world import MinigridWorld, StartHoldingError  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
EXPLORE = CONFIGS / "tasks" / "minigrid-explore.yaml"


# ---------------------------------------------------------------------------------------------
# Scripted layouts: a Minigrid env drawn from a text map
# ---------------------------------------------------------------------------------------------
class Layout(MiniGridEnv):
    """A fixed layout from rows of characters: ``#`` wall, ``.`` floor, ``>v<^`` the agent and
    its direction, ``K`` yellow key, ``k`` red key, ``L`` locked yellow door, ``D`` closed
    yellow door, ``O`` open yellow door, ``B`` blue ball, ``X`` purple box holding a green key,
    ``G`` goal."""

    def __init__(self, layout: str = "#####\n#>.B#\n#####", **kwargs: object) -> None:
        self.rows = layout.split("/") if "/" in layout else layout.splitlines()
        super().__init__(mission_space=MissionSpace(mission_func=lambda: "scripted"),
                         width=len(self.rows[0]), height=len(self.rows), max_steps=200,
                         **kwargs)

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        make = {"#": Wall, "K": lambda: Key("yellow"), "k": lambda: Key("red"),
                "L": lambda: Door("yellow", is_locked=True), "D": lambda: Door("yellow"),
                "O": lambda: Door("yellow", is_open=True), "B": lambda: Ball("blue"),
                "X": lambda: Box("purple", contains=Key("green")), "G": Goal}
        for r, line in enumerate(self.rows):
            for c, ch in enumerate(line):
                if ch in ">v<^":
                    self.agent_pos, self.agent_dir = (c, r), ">v<^".index(ch)
                elif ch in make:
                    self.put_obj(make[ch](), c, r)
        self.mission = "scripted"


LAYOUT_ID = "AffordTest-Layout-v0"
if LAYOUT_ID not in gymnasium.registry:
    gymnasium.register(id=LAYOUT_ID, entry_point=Layout)


def scripted(layout: str, **skills: object) -> MinigridWorld:
    cfg = MinigridConfig(env=LAYOUT_ID, options={"layout": layout},
                         skills={"goto_timeout": 40, **skills})
    world = MinigridWorld(cfg)
    world.reset(np.random.default_rng(0))
    return world


def run(world: MinigridWorld, *skills: str) -> list[str]:
    return [world.run_skill(s).outcome for s in skills]


def front_object(world: MinigridWorld) -> object:
    fc, fr = world.base.front_pos
    return world.base.grid.get(int(fc), int(fr))


# ---------------------------------------------------------------------------------------------
# Skills against Minigrid's ground truth
# ---------------------------------------------------------------------------------------------
LOCKED = "#######/#K.>L.#/#######"
WRONG_KEY = "#######/#k.>L.#/#######"


def test_a_locked_door_cannot_be_opened_without_a_key() -> None:
    w = scripted(LOCKED)
    door = front_object(w)
    assert door.type == "door" and door.is_locked
    res = w.run_skill("toggle")
    assert res.outcome == "failure" and res.events == ()
    assert door.is_locked and not door.is_open  # Minigrid agrees: still locked
    assert w.snapshot().closest.state == "locked"


def test_a_locked_door_cannot_be_opened_with_a_key_of_another_colour() -> None:
    w = scripted(WRONG_KEY)
    door = front_object(w)
    # turn to the red key, fetch it, turn back to the door
    assert run(w, "find", "goto", "pick") == ["success", "success", "success"]
    assert w.base.carrying.type == "key" and w.base.carrying.color == "red"
    assert run(w, "find", "goto", "toggle") == ["success", "success", "failure"]
    assert front_object(w) is door and door.is_locked


def test_the_matching_key_unlocks_and_opens_the_door() -> None:
    w = scripted(LOCKED)
    door = front_object(w)
    assert run(w, "find", "goto", "pick", "find", "goto") == ["success"] * 5
    res = w.run_skill("toggle")
    assert res.outcome == "success" and door.is_open and not door.is_locked
    assert [e.kind for e in res.events] == ["toggled"]
    assert res.events[0].object["state"] == "open" and res.events[0].object["color"] == "yellow"
    x = w.snapshot().closest
    assert x.in_front and x.state == "open"
    # toggling again closes it: the door changed, but the skill (opening) failed
    res = w.run_skill("toggle")
    assert res.outcome == "failure" and not door.is_open and res.events[0].object["state"] == "closed"


def test_pickup_fails_when_something_is_held() -> None:
    w = scripted("#######/#.K>B.#/#######")
    ball = front_object(w)
    res = w.run_skill("pick")
    assert res.outcome == "success" and w.base.carrying is ball
    assert res.events[0].kind == "picked" and res.events[0].object["type"] == "ball"
    assert run(w, "find", "goto") == ["success", "success"]
    key = front_object(w)
    assert key.type == "key"
    res = w.run_skill("pick")
    assert res.outcome == "failure" and res.events == ()
    assert w.base.carrying is ball and front_object(w) is key  # Minigrid agrees: nothing changed
    assert w.held_object()["type"] == "ball"


def test_pick_fails_on_a_door_and_on_nothing() -> None:
    w = scripted(LOCKED)
    assert w.run_skill("pick").outcome == "failure" and w.base.carrying is None
    w = scripted("#####/#>..#/#####")
    assert w.run_skill("pick").outcome == "failure"


def test_drop_needs_a_held_object_and_a_free_cell() -> None:
    w = scripted("#######/#.K>B.#/#######")
    assert w.run_skill("drop").outcome == "failure"  # nothing held
    assert w.run_skill("pick").outcome == "success"
    assert run(w, "find", "goto") == ["success", "success"]  # facing the key
    assert w.run_skill("drop").outcome == "failure" and w.base.carrying is not None
    w.act(RIGHT, Execution())  # a primitive turn: facing north, a wall
    assert front_object(w).type == "wall" and w.snapshot().ahead == "wall"
    assert w.run_skill("drop").outcome == "failure"
    # the key (beside the agent) stays the closest object all the way round
    assert run(w, "find") == ["failure"] and w.base.agent_dir == 3
    w2 = scripted("#######/#..>B.#/#######")
    assert w2.run_skill("pick").outcome == "success"
    res = w2.run_skill("drop")  # the ball's cell is free again
    assert res.outcome == "success" and w2.base.carrying is None
    assert front_object(w2).type == "ball"
    assert res.events[0].kind == "dropped" and res.events[0].object["x"] == 4.0


def test_goto_faces_the_closest_object_along_a_shortest_path() -> None:
    w = scripted("########/#>.....#/#......#/#....B.#/########")
    assert w.snapshot().closest.type == "ball" and w.snapshot().closest.distance == 6
    res = w.run_skill("goto")
    assert res.outcome == "success" and front_object(w).type == "ball"
    assert res.t_end - res.t_start == 6  # 3 forward, turn, 1 forward ... a shortest plan
    assert res.trace[0][0] == res.t_start and len(res.trace) == 7
    # trace rows: (step, column, -row, heading)
    assert res.trace[0][1:] == (1.0, -1.0, 0.0)
    assert w.snapshot().closest.in_front


def test_goto_fails_without_a_path_or_a_target_or_in_time() -> None:
    # the ball is seen through the wall (see_through_walls) but cannot be reached
    cfg = MinigridConfig(env=LAYOUT_ID, options={"layout": "#######/#>.#B.#/#######",
                                                  "see_through_walls": True})
    w = MinigridWorld(cfg)
    w.reset(np.random.default_rng(0))
    assert w.snapshot().closest.type == "ball"
    res = w.run_skill("goto")
    assert res.outcome == "failure" and res.t_end == res.t_start
    w = scripted("#####/#>..#/#####")  # nothing to go to
    assert w.run_skill("goto").outcome == "failure"
    w = scripted("########/#>....B#/########", goto_timeout=2)
    res = w.run_skill("goto")
    assert res.outcome == "failure" and res.t_end - res.t_start == 2


def test_goto_enters_the_goal_and_reports_minigrids_reward() -> None:
    w = scripted("######/#>..G#/######")
    res = w.run_skill("goto")
    assert res.outcome == "success" and res.world_terminated and res.world_reward > 0
    assert tuple(w.base.agent_pos) == (4, 1)


def test_goto_walks_into_an_open_doorway() -> None:
    w = scripted("#######/#>.O..#/#######")
    res = w.run_skill("goto")
    assert res.outcome == "success" and tuple(w.base.agent_pos) == (3, 1)


def test_find_turns_until_another_object_is_closest() -> None:
    w = scripted("#######/#.K>B.#/#######")
    assert w.snapshot().closest.type == "ball"
    res = w.run_skill("find")
    assert res.outcome == "success" and w.snapshot().closest.type == "key"
    assert res.t_end - res.t_start == 1  # one left turn: the key is beside the agent
    w = scripted("#####/#>.B#/#####")  # only one object: a full turn, back where it was
    res = w.run_skill("find")
    assert res.outcome == "failure" and res.t_end - res.t_start == 4
    assert w.snapshot().closest.type == "ball" and w.base.agent_dir == 0


def test_toggle_opens_a_box() -> None:
    w = scripted("######/#>X..#/######")
    res = w.run_skill("toggle")
    assert res.outcome == "success" and front_object(w).type == "key"
    assert res.events[0].object["type"] == "box" and res.events[0].object.get("opened")


def test_outcomes_match_minigrid_over_random_play() -> None:
    """Every pick / drop / toggle / goto outcome of random play agrees with the simulator."""
    cfg = load_world_config(CONFIGS / "world" / "minigrid-doorkey.yaml")
    cfg.env = "MiniGrid-DoorKey-6x6-v0"
    w = MinigridWorld(cfg)
    rng = np.random.default_rng(7)
    counts = {"success": 0, "failure": 0}
    for episode in range(25):
        w.reset(np.random.default_rng(episode))
        for _ in range(30):
            skill = KIND.skills[int(rng.integers(5))]
            b = w.base
            carrying = b.carrying
            front = front_object(w)
            state = None if front is None or front.type != "door" else (front.is_open, front.is_locked)
            x = w.snapshot().closest
            res = w.run_skill(skill)
            ok = res.outcome == "success"
            counts[res.outcome] += 1
            if skill == "pick":
                assert ok == (carrying is None and b.carrying is not None and b.carrying is front)
            elif skill == "drop":
                assert ok == (carrying is not None and b.carrying is None)
            elif skill == "toggle":
                opened = state is not None and not state[0] and front.is_open
                assert ok == opened
            elif skill == "goto" and ok:
                now = front_object(w)
                on = b.grid.get(*b.agent_pos)
                assert (now is not None and now.type == x.type and now.color == x.color) \
                    or (on is not None and on.type == x.type)
            if res.world_terminated:
                break
    assert counts["success"] > 50 and counts["failure"] > 50


# ---------------------------------------------------------------------------------------------
# Seeding, config, language, declaration
# ---------------------------------------------------------------------------------------------
def test_reset_draws_the_env_seed_from_the_generator() -> None:
    cfg = load_world_config(CONFIGS / "world" / "minigrid-doorkey.yaml")
    w = MinigridWorld(cfg)
    a = w.reset(np.random.default_rng(3)).to_dict()
    grid_a = w.base.pprint_grid()
    b = w.reset(np.random.default_rng(3)).to_dict()
    assert a == b and w.base.pprint_grid() == grid_a
    w.reset(np.random.default_rng(4))
    assert w.base.pprint_grid() != grid_a


@pytest.mark.parametrize("start", [True, 0.25, 1.0])
def test_start_holding_is_rejected(start: object) -> None:
    w = MinigridWorld(load_world_config(CONFIGS / "world" / "minigrid-doorkey.yaml"))
    with pytest.raises(ValueError, match="cannot start an episode holding") as e:
        w.reset(np.random.default_rng(0), start_holding=start)
    assert isinstance(e.value, StartHoldingError) and isinstance(e.value, AffordError)
    w.reset(np.random.default_rng(0), start_holding=0.0)  # no chance: fine
    w.reset(np.random.default_rng(0), start_holding=False)


def test_config_errors_are_one_line() -> None:
    with pytest.raises(ConfigError, match=r"w\.yaml: key 'env': expected a registered Minigrid "
                                          r"environment id .*got 'MiniGrid-Nope-v0'$"):
        validate_world_config({"kind": "minigrid", "env": "MiniGrid-Nope-v0"}, "w.yaml")
    with pytest.raises(ConfigError, match=r"w\.yaml: key 'env': expected a Minigrid environment"):
        validate_world_config({"kind": "minigrid", "env": "CartPole-v1"}, "w.yaml")
    with pytest.raises(ConfigError, match=r"w\.yaml: key 'options': .*cannot be built with "
                                          r"\{'colour': 3\}.*unexpected keyword"):
        validate_world_config({"kind": "minigrid", "options": {"colour": 3}}, "w.yaml")
    with pytest.raises(ConfigError, match=r"key 'options.render_mode'"):
        validate_world_config({"kind": "minigrid", "options": {"render_mode": "human"}}, "w.yaml")
    with pytest.raises(ConfigError, match=r"goto_timeout"):
        validate_world_config({"kind": "minigrid", "skills": {"goto_timeout": 0}}, "w.yaml")
    with pytest.raises(ConfigError, match=r"find_turn"):
        validate_world_config({"kind": "minigrid", "skills": {"find_turn": "up"}}, "w.yaml")


def test_shipped_configs_load() -> None:
    for name in ("minigrid-doorkey", "minigrid-fetch"):
        cfg = load_world_config(CONFIGS / "world" / f"{name}.yaml")
        assert kind_of(cfg) is KIND and cfg.name == name
    for name in ("minigrid-explore", "minigrid-doorkey", "minigrid-fetch"):
        task = load_task(CONFIGS / "tasks" / f"{name}.yaml", KIND)
        assert task.start_holding is False


def test_language_features_of_a_snapshot() -> None:
    w = scripted(LOCKED)
    run(w, "find", "goto", "pick", "find", "goto")
    s = w.snapshot()
    X = KIND.language.featurize([s])
    f = dict(zip(KIND.language.names, X[0], strict=True))
    assert f["visible"] == 1 and f["in_front"] == 1 and f["distance"] == 1
    assert f["type"] == 0 and f["color"] == 4 and f["state"] == 2  # door, yellow, locked
    assert f["holding"] == 1 and f["held_type"] == 1 and f["held_color"] == 4  # a yellow key
    assert f["same_color"] == 1 and f["clear_ahead"] == 0
    empty = scripted("#####/#>..#/#####").snapshot()
    g = dict(zip(KIND.language.names, KIND.language.featurize([empty])[0], strict=True))
    assert g["visible"] == 0 and np.isnan(g["type"]) and np.isnan(g["distance"])
    assert g["clear_ahead"] == 1 and g["holding"] == 0 and g["same_color"] == 0


def test_snapshot_round_trips_through_json() -> None:
    import json

    w = scripted("#######/#.K>B.#/#######")
    w.run_skill("pick")
    s = w.snapshot()
    back = Snapshot.from_dict(json.loads(json.dumps(s.to_dict())))
    assert back == s and back.held.type == "ball"


def test_representations_and_expert() -> None:
    w = scripted(LOCKED)
    s = w.snapshot()
    sym = KIND.representations["symbolic"]("1", None)
    assert sym.label(s) == "h=-|x=door,yellow,locked,d1,front|blocked"
    assert KIND.representations["symbolic"]("3", None).label(s).endswith("d0,front|blocked")
    with pytest.raises(ValueError):
        KIND.representations["symbolic"]("0", None)
    assert KIND.representations["view"](None, None).label(s).startswith("0:")
    assert s.unexplored  # behind the agent was never seen
    assert KIND.expert(s) == "explore"  # a locked door without its key: look for the key
    run(w, "find")
    assert KIND.expert(w.snapshot()) == "goto"


def test_drawing_of_a_layout() -> None:
    w = scripted(LOCKED)
    lay = w.layout()
    d = KIND.drawing
    assert d.extent(w.cfg, lay) == (-0.5, -2.5, 6.5, 0.5)
    assert len(d.scenery(w.cfg, lay)) == len(lay["walls"]) == 16
    door = next(o for o in lay["objects"] if o["type"] == "door")
    assert door["x"] == 4.0 and door["y"] == -1.0 and d.color(door) == (255, 255, 0)
    assert d.outline(door).shape[1] == 2 and d.pose(w.snapshot()) == (3.0, -1.0, 0.0)


# ---------------------------------------------------------------------------------------------
# The pipeline, end to end, and determinism
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pipeline(tmp_path_factory: pytest.TempPathFactory) -> dict:
    from afford.conditions.gaconfig import GAConfig
    from afford.conditions.learn import ConditionsConfig
    from afford.learn_conditions import load_conditions, run_learn_conditions
    from afford.replay import run_replay
    from afford.simulate import run_simulate
    from afford.train_policy import run_train_policy

    out = tmp_path_factory.mktemp("minigrid")
    world = load_world_config(CONFIGS / "world" / "minigrid-fetch.yaml")
    world.env = "MiniGrid-Fetch-5x5-N2-v0"
    explore = load_task(EXPLORE, KIND)
    sim = run_simulate(world, explore, out / "sim", experiences=400, seed=1, progress=False)
    cfg = ConditionsConfig(ga=GAConfig(population=30, generations=40, patience=10))
    run_learn_conditions(cfg, [out / "sim"], out / "sim" / "conditions.yaml", console=None)
    task = load_task(CONFIGS / "tasks" / "minigrid-fetch.yaml", KIND)
    task.evaluation.every, task.evaluation.episodes = 40, 10
    acq = run_train_policy(world, task, out / "acq", conditions=out / "sim" / "conditions.yaml",
                           experiences=120, seed=0, progress=False)
    sym = run_train_policy(world, task, out / "sym", representation="symbolic:1",
                           experiences=40, seed=0, progress=False)
    rrd = run_replay(out / "acq", progress=False)
    return {"out": out, "sim": sim, "conds": load_conditions(out / "sim" / "conditions.yaml"),
            "acq": acq, "sym": sym, "rrd": rrd, "world": world, "explore": explore}


def test_pipeline_simulates_learns_and_trains(pipeline: dict) -> None:
    sim, conds, acq = pipeline["sim"], pipeline["conds"], pipeline["acq"]
    assert sim.skills == KIND.skills and sim.physics_steps > sim.experiences
    assert sim.outcomes[("pick", "success")] > 0 and sim.outcomes[("pick", "failure")] > 0
    assert conds.world == "minigrid"
    pick_pre = " ".join(conds.conditions["pick.pre"].rule_list.lines())
    assert "in_front(x)" in pick_pre
    assert conds.conditions["pick.pre"].held_out.accuracy >= 0.9  # ~15 held out of 400
    assert conds.conditions["goto.pre"].held_out.accuracy >= 0.95
    # a pick either changes the gripper or changes nothing: its indicator is exact
    assert conds.conditions["pick.ind"].held_out.accuracy == 1.0
    assert acq.curve[-1].states_visited >= 3 and acq.curve[-1].eval_return > 0
    assert pipeline["sym"].curve[-1].states_visited >= 3
    assert Path(pipeline["rrd"].path).stat().st_size > 0 and pipeline["rrd"].experiences == 120


def _same_log(a: Path, b: Path) -> None:
    """Two logs hold the same messages. (Their bytes can differ only in where the log writer cut
    chunks: it also flushes after every second of wall time, afford.logs.writer.)"""
    from afford.logs import read_log

    la, lb = read_log(a), read_log(b)
    assert la.experiences == lb.experiences and la.trajectories == lb.trajectories
    assert la.episodes == lb.episodes and la.metadata == lb.metadata


def test_simulate_is_identical_for_a_seed(pipeline: dict) -> None:
    from afford.simulate import run_simulate

    out = pipeline["out"]
    run_simulate(pipeline["world"], pipeline["explore"], out / "again", experiences=400, seed=1,
                 progress=False)
    _same_log(out / "again", out / "sim")
    assert (out / "again" / "config.yaml").read_bytes() == (out / "sim" / "config.yaml").read_bytes()


def test_train_policy_is_identical_for_a_seed(pipeline: dict) -> None:
    import json

    from afford.train_policy import run_train_policy

    out = pipeline["out"]
    task = load_task(CONFIGS / "tasks" / "minigrid-fetch.yaml", KIND)
    task.evaluation.every, task.evaluation.episodes = 40, 10
    run_train_policy(pipeline["world"], task, out / "acq-again",
                     conditions=out / "sim" / "conditions.yaml", experiences=120, seed=0,
                     progress=False)
    for name in ("learning_curve.csv", "policy.yaml", "config.yaml"):
        assert (out / "acq-again" / name).read_bytes() == (out / "acq" / name).read_bytes(), name
    _same_log(out / "acq-again", out / "acq")
    a, b = (json.loads((out / d / "state_space.json").read_text()) for d in ("acq", "acq-again"))
    a.pop("timing"), b.pop("timing")
    assert a == b


# ---------------------------------------------------------------------------------------------
# Memory of the last skill, attention, explore, truncation (docs/minigrid.md)
# ---------------------------------------------------------------------------------------------
def _features(w: MinigridWorld) -> dict[str, float]:
    from afford.worlds.minigrid.language import FEATURES, row

    return dict(zip([f.name for f in FEATURES], row(w.snapshot()), strict=True))


def test_a_no_op_pick_or_drop_is_told_from_a_success_by_memory() -> None:
    """Destination snapshots of a successful pick and of a pick while holding look the same
    (holding, floor ahead); ``unchanged`` tells them apart, so pick's indicator is determined."""
    ok = scripted("#####/#>B.#/#####")
    assert not ok.snapshot().unchanged  # after a reset
    assert run(ok, "pick") == ["success"]
    f_ok = _features(ok)
    assert f_ok["holding"] == 1 and f_ok["clear_ahead"] == 1 and f_ok["unchanged"] == 0
    assert run(ok, "pick") == ["failure"]  # pickup fails when something is held
    f_noop = _features(ok)
    assert f_noop["holding"] == 1 and f_noop["clear_ahead"] == 1 and f_noop["unchanged"] == 1
    assert run(ok, "drop") == ["success"] and _features(ok)["unchanged"] == 0
    assert run(ok, "drop") == ["failure"] and _features(ok)["unchanged"] == 1
    assert ok.base.carrying is None  # Minigrid agrees: nothing held
    assert run(ok, "find") == ["failure"] and _features(ok)["unchanged"] == 1  # full circle


def test_find_attends_to_another_object_even_when_a_closer_one_stays_in_view() -> None:
    """Key and door both in view, the door closer from every direction: find turns to the key
    (x is the attended object), goto then goes to it; new(x) marks the change."""
    w = scripted("#########/#K......#/#.......#/#..>L...#/#########")
    assert w.snapshot().closest.type == "door"
    res = w.run_skill("find")
    s = w.snapshot()
    assert res.outcome == "success" and s.closest.type == "key" and not s.unchanged
    assert any(v.type == "door" and v.distance < s.closest.distance for v in s.visible)
    assert run(w, "goto", "pick") == ["success", "success"]
    assert w.base.carrying.type == "key"


def test_explore_walks_to_unseen_cells_and_fails_when_all_is_seen() -> None:
    w = scripted("#######/#.....#/#.....#/#..^..#/#######")
    assert w.snapshot().unexplored
    outcomes = []
    for _ in range(30):
        res = w.run_skill("explore")
        outcomes.append(res.outcome)
        assert (res.outcome == "success") == (not w.snapshot().unchanged)
        if res.outcome == "failure":
            break
    assert outcomes[0] == "success" and outcomes[-1] == "failure"
    assert not w.snapshot().unexplored  # the whole room has been seen
    assert w.cells.known().all()


def test_max_steps_is_a_world_truncation_and_steps_are_counted() -> None:
    cfg = MinigridConfig(env="MiniGrid-Empty-5x5-v0", options={"max_steps": 3})
    w = MinigridWorld(cfg)
    w.reset(np.random.default_rng(0))
    res = w.run_skill("find")  # turns 3 times (only the goal to see), then the env truncates
    assert res.steps == 3 and w.physics_steps == 3
    assert res.world_truncated and not res.world_terminated


def test_simulate_defaults_to_the_worlds_exploration_task() -> None:
    from afford.resources import config_path
    from afford.simulate import exploration_task
    from afford.tasks import world_task

    cfg = load_world_config(CONFIGS / "world" / "minigrid-doorkey.yaml")
    assert exploration_task(cfg) == config_path("tasks/minigrid-explore")
    assert world_task(cfg) == config_path("tasks/minigrid-doorkey")
    fetch = load_world_config(CONFIGS / "world" / "minigrid-fetch.yaml")
    assert world_task(fetch) == config_path("tasks/minigrid-fetch")


def test_cli_simulate_without_task_runs_the_worlds_exploration_task(tmp_path: Path) -> None:
    import subprocess

    import yaml
    from conftest import afford_command, cli_env

    out = tmp_path / "mg"
    r = subprocess.run([*afford_command(), "simulate", "--world",
                        str(CONFIGS / "world" / "minigrid-doorkey.yaml"), "--experiences", "30",
                        "--out", str(out)], capture_output=True, text=True, env=cli_env(),
                       timeout=120)
    assert r.returncode == 0, r.stderr
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["task"]["name"] == "minigrid-explore" and cfg["task"]["start_holding"] is False
