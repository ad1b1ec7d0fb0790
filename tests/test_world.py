"""World semantics: the paper's phenomena must really happen in the simulator."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from afford.worlds.foraging.arena import Arena
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.expert import expert_action
from afford.worlds.foraging.objects import WorldObject
from afford.worlds.foraging.skills import run_action


def _random_rollout(cfg: ForagingConfig, seed: int, n: int):
    """Yield (src, result, dest, world) for n random actions over fresh episodes of 10 actions."""
    rng = np.random.default_rng(seed)
    world = Arena(cfg)
    k = 0
    while k < n:
        snap = world.reset(rng)
        for _ in range(10):
            a = ("find", "goto", "pick", "drop")[int(rng.integers(4))]
            res = run_action(world, a)
            dest = world.snapshot()
            yield snap, res, dest, world
            snap = dest
            k += 1


def test_find_always_succeeds_in_foraging(foraging: ForagingConfig) -> None:
    outcomes = [res.outcome for src, res, dest, _ in _random_rollout(foraging, 1, 600)
                if res.action == "find"]
    assert len(outcomes) > 100
    assert all(o == "success" for o in outcomes)


def test_find_fails_often_from_nothing_in_view_in_sparse(sparse: ForagingConfig) -> None:
    blind = [res.outcome for src, res, dest, _ in _random_rollout(sparse, 2, 800)
             if res.action == "find" and not src.visible]
    assert len(blind) >= 30
    share = sum(o == "failure" for o in blind) / len(blind)
    assert 0.2 <= share <= 0.95, share


def test_find_stops_on_a_new_object(foraging: ForagingConfig) -> None:
    for src, res, dest, _ in _random_rollout(foraging, 3, 300):
        if res.action == "find" and src.visible and dest.visible and res.t_end - res.t_start < 3.9:
            assert dest.visible[0].id != src.visible[0].id


def test_pick_respects_grip_limits(foraging: ForagingConfig) -> None:
    g = foraging.gripper
    n_ok = 0
    for src, res, dest, _ in _random_rollout(foraging, 4, 1500):
        if res.action != "pick" or src.holding:
            continue
        x = src.closest
        if res.outcome == "success":
            assert x is not None and x.size <= g.max_size and x.distance <= g.reach + 1e-6
            assert dest.holding and dest.held is not None and dest.held.id == x.id
            n_ok += 1
        elif x is not None and x.size <= g.max_size and x.distance <= g.reach - 1.0:
            pytest.fail(f"pick failed on a small object in reach: {x}")
    assert n_ok > 10


def test_large_objects_cannot_be_picked_even_when_reached(foraging: ForagingConfig) -> None:
    world = Arena(foraging)
    rng = np.random.default_rng(5)
    tried = 0
    for _ in range(60):
        world.reset(rng, start_holding=False)
        s = world.snapshot()
        if s.closest is None or s.closest.size <= foraging.gripper.max_size:
            continue
        if run_action(world, "goto").outcome != "success":
            continue
        assert world.snapshot().closest.distance <= foraging.actions.goto_stop_distance
        assert run_action(world, "pick").outcome == "failure"
        tried += 1
    assert tried >= 5


def test_pick_after_goto_succeeds_on_small(foraging: ForagingConfig) -> None:
    world = Arena(foraging)
    rng = np.random.default_rng(6)
    ok = tried = 0
    for _ in range(80):
        world.reset(rng, start_holding=False)
        s = world.snapshot()
        if s.closest is None or s.closest.size > foraging.gripper.max_size:
            continue
        if run_action(world, "goto").outcome != "success":
            continue
        tried += 1
        ok += run_action(world, "pick").outcome == "success"
    assert tried >= 10 and ok == tried


def test_drop_always_succeeds_and_puts_object_back(foraging: ForagingConfig) -> None:
    world = Arena(foraging)
    rng = np.random.default_rng(7)
    for _ in range(20):
        world.reset(rng, start_holding=True)
        n = len(world.objects)
        held = world.held
        assert held is not None
        res = run_action(world, "drop")
        assert res.outcome == "success" and world.held is None and len(world.objects) == n + 1
        assert res.dropped == held.id
        assert run_action(world, "drop").outcome == "success"  # nothing held: still success


def test_every_action_ends_within_its_timeout(foraging: ForagingConfig, sparse: ForagingConfig) -> None:
    for cfg in (foraging, sparse):
        ac = cfg.actions
        limit = {"find": min(ac.find_timeout, 2 * math.pi / cfg.robot.max_turn_rate),
                 "goto": ac.goto_timeout, "pick": ac.pick_duration, "drop": ac.drop_duration}
        for _, res, _, _ in _random_rollout(cfg, 8, 400):
            assert res.t_end - res.t_start <= limit[res.action] + 0.11, res


def test_walls_block_the_robot(foraging: ForagingConfig) -> None:
    cfg = foraging.model_copy(deep=True)
    cfg.objects.count = 0
    world = Arena(cfg)
    world.reset(np.random.default_rng(0), start_holding=False)
    world.place_robot(1500.0, 1500.0, 0.0)
    for _ in range(200):  # 20 s at full speed would cross the arena 2.7 times
        world.tick(cfg.robot.max_speed, 0.0)
    x = world.robot.position.x
    assert x <= cfg.arena.width - cfg.robot.radius + 10.0


def test_occlusion_hides_objects_behind_others(foraging: ForagingConfig) -> None:
    cfg = foraging.model_copy(deep=True)
    cfg.objects.count = 0
    world = Arena(cfg)
    world.reset(np.random.default_rng(0), start_holding=False)
    world.place_robot(500.0, 1500.0, 0.0)
    world._add_object(WorldObject(id=0, color="red", shape="square", size=400.0, x=1200.0, y=1500.0))
    world._add_object(WorldObject(id=1, color="blue", shape="circle", size=150.0, x=2200.0, y=1500.0))
    world._refresh_arrays()
    seen = world.camera()
    assert [o.id for o in seen] == [0]
    assert seen[0].distance == pytest.approx(1200.0 - 200.0 - 650.0, abs=1.0)


def _expert_pick_share(cfg: ForagingConfig, seed: int, episodes: int, max_actions: int) -> float:
    """Share of fresh episodes in which the scripted expert picks an object."""
    world = Arena(cfg)
    rng = np.random.default_rng(seed)
    picked = 0
    for _ in range(episodes):
        snap = world.reset(rng, start_holding=False)
        for _ in range(max_actions):
            res = run_action(world, expert_action(snap, cfg))
            snap = world.snapshot()
            if res.picked is not None:
                picked += 1
                break
    return picked / episodes


def test_expert_picks_in_almost_every_episode(foraging: ForagingConfig) -> None:
    assert _expert_pick_share(foraging, 9, 40, 15) >= 38 / 40


def test_expert_works_in_every_configured_world(foraging: ForagingConfig, sparse: ForagingConfig) -> None:
    for cfg, need in ((foraging, 0.9), (sparse, 0.3)):
        assert _expert_pick_share(cfg, 10, 30, 25) >= need, cfg.name


def test_snapshot_is_json_serialisable(foraging: ForagingConfig) -> None:
    import json

    from afford.worlds.foraging.types import Snapshot

    world = Arena(foraging)
    s = world.reset(np.random.default_rng(1), start_holding=True)
    d = json.loads(json.dumps(s.to_dict()))
    assert Snapshot.from_dict(d) == s
    assert -math.pi < s.pose.theta <= math.pi
    assert len(s.sonar) == foraging.sonar.count
    assert list(s.visible) == sorted(s.visible, key=lambda o: (o.distance, o.id))


def random_walk(world: Arena, seed: int, episodes: int, ticks: int,
                layouts: int) -> Iterator[None]:
    """Random commands, one per tick, over ``episodes`` layouts (seeds ``layouts + k``);
    yields after every tick."""
    rng = np.random.default_rng(seed)
    for ep in range(episodes):
        world.reset(np.random.default_rng(layouts + ep))
        for _ in range(ticks):
            world.tick(float(rng.uniform(-100, 400)), float(rng.uniform(-1.5, 1.5)))
            yield


@pytest.mark.parametrize("world_name", ["foraging", "sparse"])
def test_lazy_camera_queries_equal_the_full_camera(world_name: str, foraging: ForagingConfig,
                                                   sparse: ForagingConfig) -> None:
    """closest_visible() and observe() (the per-tick fast paths of find and goto) report
    exactly what camera() reports, in every pose a random walk reaches."""
    cfg = foraging if world_name == "foraging" else sparse
    world = Arena(cfg)
    checked = 0
    for _ in random_walk(world, seed=5, episodes=4, ticks=60, layouts=100):
        ids = list(world.objects)
        closest = world.closest_visible()  # before camera(): no cache to fall back on
        observed = {i: world.observe(i) for i in ids}
        seen = world.camera()
        assert closest == (seen[0] if seen else None)
        by_id = {o.id: o for o in seen}
        assert observed == {i: by_id.get(i) for i in ids}
        checked += len(seen)
    assert checked > 20, "the walk should see objects"


def _sonar_by_pymunk(world: Arena) -> tuple[float, ...]:
    """The sonar ring as plain pymunk segment queries against walls and objects."""
    import pymunk

    from afford.worlds.foraging.objects import CAT_OBJECT, CAT_WALL

    sc, r = world.cfg.sonar, world.cfg.robot.radius
    p, a0 = world.robot.position, world.robot.angle
    out = []
    for k in range(sc.count):
        a = a0 + 2.0 * math.pi * k / sc.count
        start = (p.x + r * math.cos(a), p.y + r * math.sin(a))
        end = (p.x + (r + sc.range) * math.cos(a), p.y + (r + sc.range) * math.sin(a))
        hit = world.space.segment_query_first(start, end, 0.0,
                                              pymunk.ShapeFilter(mask=CAT_OBJECT | CAT_WALL))
        out.append(sc.range * hit.alpha if hit is not None else sc.range)
    return tuple(out)


@pytest.mark.parametrize("world_name", ["foraging", "sparse"])
def test_sonar_equals_pymunk_queries(world_name: str, foraging: ForagingConfig,
                                     sparse: ForagingConfig) -> None:
    """The sonar's analytic walls and bounding-circle pre-test give pymunk's ranges."""
    cfg = foraging if world_name == "foraging" else sparse
    world = Arena(cfg)
    short = 0
    for _ in random_walk(world, seed=6, episodes=3, ticks=80, layouts=200):
        got, ref = world.sonar(), _sonar_by_pymunk(world)
        assert got == pytest.approx(ref, abs=2e-3)
        short += sum(d < cfg.sonar.range for d in got)
    assert short > 100, "beams should hit walls and objects"


def test_drive_holds_the_command_for_a_tick(foraging: ForagingConfig) -> None:
    """In free space a tick moves the robot along the chord of the commanded arc; the first
    physics step of a tick still carries the previous command (pymunk integrates positions
    before it solves the drive's joints)."""
    cfg = foraging.model_copy(deep=True)
    cfg.objects.count = 0
    world = Arena(cfg)
    world.reset(np.random.default_rng(0))
    world.place_robot(1500.0, 1500.0, 0.0)
    n, dt = world.steps_per_tick, cfg.physics.dt
    v, w = 300.0, 1.0
    world.tick(v, w)  # from rest: the first step does not move
    assert world.pose.theta == pytest.approx(w * dt * (n - 1), abs=1e-9)
    x0, y0, a0 = world.pose.x, world.pose.y, world.pose.theta
    world.tick(v, w)  # steady: one step of the previous command, then n - 1 of this one
    assert world.pose.theta - a0 == pytest.approx(w * world.tick_dt, abs=1e-9)
    assert math.hypot(world.pose.x - x0, world.pose.y - y0) == pytest.approx(
        v * world.tick_dt, rel=2e-3)
    world.tick(0.0, 0.0)
    x1, y1 = world.pose.x, world.pose.y
    world.tick(0.0, 0.0)  # at rest after one step
    assert (world.pose.x, world.pose.y) == pytest.approx((x1, y1), abs=1e-9)


def _find_turns(cfg: ForagingConfig, seed: int) -> list[float]:
    """Signed heading change of each of 40 finds from fresh layouts of one generator."""
    world = Arena(cfg)
    rng = np.random.default_rng(seed)
    turns = []
    for _ in range(8):
        world.reset(rng)
        for _ in range(5):
            res = run_action(world, "find")
            turn = sum(math.remainder(b[3] - a[3], 2 * math.pi)
                       for a, b in zip(res.trace, res.trace[1:], strict=False))
            turns.append(turn)
    return turns


def test_find_sweep_random_turns_both_ways_deterministically(foraging: ForagingConfig) -> None:
    ccw = _find_turns(foraging, 12)
    assert all(t > 0 for t in ccw)
    cfg = foraging.model_copy(update={"actions": foraging.actions.model_copy(
        update={"find_sweep": "random"})})
    rand = _find_turns(cfg, 12)
    assert sum(t < 0 for t in rand) >= 8 and sum(t > 0 for t in rand) >= 8
    assert rand == _find_turns(cfg, 12)  # same seed, same sweeps
    # the layouts do not depend on the option: the same objects in the same places
    a, b = Arena(foraging), Arena(cfg)
    a.reset(np.random.default_rng(3))
    b.reset(np.random.default_rng(3))
    assert a.layout() == b.layout()


def _per_step(cfg: ForagingConfig) -> ForagingConfig:
    out = cfg.model_copy(deep=True)
    out.actions.drive = "per_step"
    return out


def test_per_step_drive_keeps_the_phenomena(foraging: ForagingConfig, sparse: ForagingConfig) -> None:
    """``actions.drive: per_step`` (the earlier drive): find fails from nothing in view in the
    sparse world, large objects resist pick after a successful goto, walls block the robot."""
    ps, ps_sparse = _per_step(foraging), _per_step(sparse)
    blind = [res.outcome for src, res, _, _ in _random_rollout(ps_sparse, 2, 500)
             if res.action == "find" and not src.visible]
    assert len(blind) >= 20 and 0.2 <= sum(o == "failure" for o in blind) / len(blind) <= 0.95
    world = Arena(ps)
    rng = np.random.default_rng(5)
    tried = 0
    for _ in range(60):
        s = world.reset(rng, start_holding=False)
        if s.closest is None or s.closest.size <= ps.gripper.max_size:
            continue
        if run_action(world, "goto").outcome != "success":
            continue
        assert run_action(world, "pick").outcome == "failure"
        tried += 1
    assert tried >= 5
    empty = ps.model_copy(deep=True)
    empty.objects.count = 0
    world = Arena(empty)
    world.reset(np.random.default_rng(0), start_holding=False)
    world.place_robot(1500.0, 1500.0, 0.0)
    for _ in range(200):
        world.tick(empty.robot.max_speed, 0.0)
    assert world.robot.position.x <= empty.arena.width - empty.robot.radius + 10.0


@pytest.mark.parametrize("drive", ["per_step", "tick"])
def test_both_drives_are_deterministic_and_differ(drive: str, foraging: ForagingConfig) -> None:
    cfg = foraging.model_copy(deep=True)
    cfg.actions.drive = drive  # type: ignore[assignment]

    def trail(c: ForagingConfig) -> list[tuple[str, str, tuple[float, ...]]]:
        return [(res.action, res.outcome, res.trace[-1]) for _, res, _, _ in _random_rollout(c, 9, 120)]

    assert trail(cfg) == trail(cfg)
    other = cfg.model_copy(deep=True)
    other.actions.drive = "tick" if drive == "per_step" else "per_step"  # type: ignore[assignment]
    assert trail(cfg) != trail(other)  # the option is really used


def _wedge_scene(cfg: ForagingConfig) -> Arena:
    """The robot (radius 150) faces a small target 1300 mm ahead, behind a 200 mm gap between a
    small and a large circle (both outside the view cone): a gap narrower than the robot,
    through which the target stays in view; the small circle's side is open."""
    c = cfg.model_copy(deep=True)
    c.objects.count = 0
    world = Arena(c)
    world.reset(np.random.default_rng(0), start_holding=False)
    world.place_robot(1200.0, 1500.0, 0.0)
    world._add_object(WorldObject(id=0, color="red", shape="circle", size=100.0, x=1400.0, y=1650.0))
    world._add_object(WorldObject(id=1, color="red", shape="circle", size=300.0, x=1400.0, y=1250.0))
    world._add_object(WorldObject(id=2, color="blue", shape="circle", size=150.0, x=2500.0, y=1500.0))
    world._refresh_arrays()
    return world


def test_goto_detours_out_of_a_wedge_with_the_tick_drive(foraging: ForagingConfig,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    import afford.worlds.foraging.skills as skills

    cfg = foraging.model_copy(deep=True)
    cfg.actions.drive = "tick"
    world = _wedge_scene(cfg)
    assert world.closest_visible() is not None and world.closest_visible().id == 2
    res = run_action(world, "goto")
    assert res.outcome == "success", res
    assert world.closest_visible().id == 2
    # the wedge is real: without the detour the driven body stalls at the gap until the timeout
    monkeypatch.setattr(skills, "_detour", lambda world, deadline: world.tick(0.0, 0.0))
    world = _wedge_scene(cfg)
    res = run_action(world, "goto")
    assert res.outcome == "failure" and res.t_end - res.t_start >= cfg.actions.goto_timeout - 0.11
    assert world.observe(2) is not None  # ... with its target still in view


def test_chipmunk_helpers_match_pymunk(foraging: ForagingConfig) -> None:
    """afford.worlds.foraging.chipmunk calls Chipmunk's C functions directly: the same results
    as the pymunk calls they replace, bit for bit (steps, segment and point queries)."""
    from afford.worlds.foraging import chipmunk as cp
    from afford.worlds.foraging.arena import _SONAR_FILTER

    worlds = [Arena(foraging), Arena(foraging)]
    for w in worlds:
        w.reset(np.random.default_rng(5))
    rng = np.random.default_rng(6)
    dt, n = foraging.physics.dt, worlds[0].steps_per_tick
    for _ in range(150):
        v, om = float(rng.uniform(-100, 400)), float(rng.uniform(-1.5, 1.5))
        for w in worlds:
            w.control.velocity = (v * math.cos(w.robot.angle), v * math.sin(w.robot.angle))
            w.control.angular_velocity = om
        for _ in range(n):
            worlds[0].space.step(dt)
        cp.step(worlds[1].space, dt, n)
        a, b = worlds[0].robot, worlds[1].robot
        assert (a.position, a.angle, a.velocity) == (b.position, b.angle, b.velocity)
    w = worlds[1]
    q = cp.Queries(w.space)
    for _ in range(200):
        p0 = tuple(float(c) for c in rng.uniform(-100, 3100, 2))
        p1 = tuple(float(c) for c in rng.uniform(-100, 3100, 2))
        hit = w.space.segment_query_first(p0, p1, 0.0, _SONAR_FILTER)
        assert q.segment_alpha(p0, p1, _SONAR_FILTER) == (hit.alpha if hit else None)
        for o in w.objects.values():
            assert q.blocked(p0, p1, o.sight_filter) == (
                w.space.segment_query_first(p0, p1, 0.0, o.sight_filter) is not None)
            assert q.distance(o.pm_shape, p0) == o.pm_shape.point_query(p0).distance


@pytest.mark.parametrize("drive", ["tick", "per_step"])
def test_hold_is_ticks_of_no_command(foraging: ForagingConfig, drive: str) -> None:
    """Arena.hold(n) (pick and drop holding still) is n ticks of (0, 0), bit for bit, also
    right after driving (the drive's one-step lag) and pushed against a wall."""
    cfg = foraging.model_copy(update={"actions": foraging.actions.model_copy(
        update={"drive": drive})})
    worlds = [Arena(cfg), Arena(cfg)]
    for w in worlds:
        w.reset(np.random.default_rng(8))
        w.place_robot(cfg.robot.radius + 20.0, 1500.0, math.pi)  # facing the left wall
        w.begin_trace()
    for v, om in ((400.0, 0.3), (400.0, -1.5), (0.0, 1.5)):
        for w in worlds:
            w.tick(v, om)
        worlds[0].hold(7)
        for _ in range(7):
            worlds[1].tick(0.0, 0.0)
    a, b = worlds
    assert a.trace == b.trace and len(a.trace) == 25
    assert (a.t, a.physics_steps, a.pose, a.robot.velocity) == \
        (b.t, b.physics_steps, b.pose, b.robot.velocity)
