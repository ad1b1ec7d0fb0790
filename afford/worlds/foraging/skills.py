"""The four closed-loop skills of the foraging world (docs/foraging.md), run by the physics until they end.

Each action observes the world through the camera only, is bounded by a timeout, and computes
its own outcome from what it observed (never from learned classifiers):

=======  =====================================================  ==================================
action   controller                                             outcome = success when
=======  =====================================================  ==================================
find     rotate in place (counter-clockwise, or in a          an object is visible at the end
         direction drawn per call: ``find_sweep``) until the
         closest visible object is one that was not the
         closest one at the start, at most 360 deg
goto     drive to the closest visible object, re-acquired by    the target is within
         id each tick; stop within ``goto_stop_distance``;      ``goto_stop_distance`` at the end
         give up on timeout or when the target is lost;
         under ``drive: tick`` detour when progress stalls
pick     hold still ``pick_duration``; grasp the closest        the robot holds an object at the
         visible object iff gripper empty, size <= max_size,    end (no-op when already holding)
         distance <= reach
drop     hold still ``drop_duration``; put the held object      always
         down in front of the robot
=======  =====================================================  ==================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from afford.worlds.foraging.arena import Arena
from afford.worlds.foraging.types import SKILLS as ACTIONS

#: Control ticks the goto target may be out of view before goto gives up (occlusion flicker).
GOTO_LOST_GRACE_TICKS = 3
#: goto's stall test (``drive: tick``): driving ticks over which the target must come closer by
#: at least STALL_PROGRESS mm (1 s at a tenth of full speed), else goto takes a detour
STALL_TICKS = 10
STALL_PROGRESS = 40.0
#: the detour: ticks backing off at half speed, turn away (rad), ticks ahead at 3/4 speed
DETOUR_BACK_TICKS = 6
DETOUR_TURN = 0.9
DETOUR_AHEAD_TICKS = 10


@dataclass
class ActionResult:
    action: str
    outcome: str  # "success" | "failure"
    degree: float  # in [0, 1]
    t_start: float
    t_end: float
    picked: int | None = None  # id of the object grasped by this action
    dropped: int | None = None  # id of the object put down by this action
    trace: list[tuple[float, float, float, float]] = field(default_factory=list)


def _find(world: Arena) -> tuple[str, float]:
    cfg = world.cfg
    first = world.closest_visible()
    start_id = first.id if first else None
    w = cfg.robot.max_turn_rate
    if cfg.actions.find_sweep == "random" and world.skill_rng.random() < 0.5:
        w = -w  # clockwise
    turned = 0.0
    t0 = world.t
    while turned < 2.0 * math.pi - 1e-9 and world.t - t0 < cfg.actions.find_timeout - 1e-9:
        step = min(abs(w) * world.tick_dt, 2.0 * math.pi - turned)
        world.tick(0.0, math.copysign(step / world.tick_dt, w))
        turned += step
        closest = world.closest_visible()
        if closest and closest.id != start_id:
            return "success", 1.0
    return ("success", 1.0) if world.closest_visible() else ("failure", 0.0)


def _goto(world: Arena) -> tuple[str, float]:
    cfg = world.cfg
    ac, rc = cfg.actions, cfg.robot
    tgt = world.closest_visible()
    if tgt is None:
        world.tick(0.0, 0.0)  # one tick to notice there is nothing to go to
        return "failure", 0.0
    target = tgt.id
    d0 = max(tgt.distance, 1e-9)
    last_d = tgt.distance
    lost = 0
    t0 = world.t
    detour = cfg.actions.drive == "tick"
    progress: list[float] = []  # target distance at each driving tick, for the stall test
    while True:
        if detour and tgt is not None and len(progress) >= STALL_TICKS \
                and progress[-STALL_TICKS] - tgt.distance < STALL_PROGRESS:
            _detour(world, t0 + ac.goto_timeout)
            progress = []
        elif tgt is None:
            lost += 1
            if lost > GOTO_LOST_GRACE_TICKS:
                break
            world.tick(0.0, 0.0)
        else:
            lost = 0
            last_d = tgt.distance
            if tgt.distance <= ac.goto_stop_distance:
                return "success", 1.0
            b = tgt.bearing
            w = 2.5 * b
            if abs(b) > 0.35:
                v = 0.0  # turn in place first
            else:
                remaining = tgt.distance - ac.goto_stop_distance
                v = min(rc.max_speed, max(60.0, 2.0 * remaining)) * math.cos(b)
            if v > 0.0:
                progress.append(tgt.distance)
            else:
                progress = []
            world.tick(v, w)
        if world.t - t0 >= ac.goto_timeout - 1e-9:
            break
        tgt = world.observe(target)  # re-acquire the target each control tick
    # failure: degree = how much of the way was covered
    covered = (d0 - last_d) / max(d0 - ac.goto_stop_distance, 1e-9)
    return "failure", float(min(1.0, max(0.0, covered)))


def _detour(world: Arena, deadline: float) -> None:
    """goto's way out of a wedge (``drive: tick`` only: a driven body cannot squeeze through a gap
    narrower than itself): back off, turn towards the freer side (sonar), drive past the
    obstacle, turn back; the caller then re-acquires its target by id. Open loop, by odometry,
    and cut short at ``deadline``."""
    rc = world.cfg.robot
    sonar = world.sonar()
    n = len(sonar)
    side = 1.0 if n < 4 or sonar[n // 4] >= sonar[3 * n // 4] else -1.0  # left beam vs right
    turn = round(DETOUR_TURN / (rc.max_turn_rate * world.tick_dt))
    plan = ([(-0.5 * rc.max_speed, 0.0)] * DETOUR_BACK_TICKS
            + [(0.0, side * rc.max_turn_rate)] * turn
            + [(0.75 * rc.max_speed, 0.0)] * DETOUR_AHEAD_TICKS
            + [(0.0, -side * rc.max_turn_rate)] * turn)
    for v, w in plan:
        if world.t >= deadline - 1e-9:
            return
        world.tick(v, w)


def _hold_still(world: Arena, duration: float) -> None:
    world.hold(max(1, round(duration / world.tick_dt)))


def run_action(world: Arena, action: str) -> ActionResult:
    """Execute ``action`` in ``world`` until it terminates; return its outcome and trajectory."""
    if action not in ACTIONS:
        raise ValueError(f"action: expected one of {list(ACTIONS)}, got {action!r}")
    t_start = world.t
    world.begin_trace()
    picked = dropped = None
    if action == "find":
        outcome, degree = _find(world)
    elif action == "goto":
        outcome, degree = _goto(world)
    elif action == "pick":
        seen = world.camera()  # what the gripper is offered at the start
        _hold_still(world, world.cfg.actions.pick_duration)
        if world.held is None and seen:
            x = seen[0]
            obj = world.objects.get(x.id)
            g = world.cfg.gripper
            # the grasp checks the true geometry, not the (possibly noisy) camera reading
            if obj is not None and obj.pm_shape is not None:
                true_d = max(0.0, float(obj.pm_shape.point_query(world.gripper_point()).distance))
                if obj.size <= g.max_size and true_d <= g.reach:
                    world.grasp(obj.id)
                    picked = obj.id
        outcome, degree = ("success", 1.0) if world.held is not None else ("failure", 0.0)
    else:  # drop
        _hold_still(world, world.cfg.actions.drop_duration)
        obj = world.release()
        dropped = obj.id if obj is not None else None
        outcome, degree = "success", 1.0
    return ActionResult(action=action, outcome=outcome, degree=degree, t_start=t_start,
                        t_end=world.t, picked=picked, dropped=dropped, trace=list(world.trace))
