"""The foraging arena: walls, a differential-drive robot moved by pymunk, objects and sensors.

Description
    A rectangular arena (mm) with walls, ``objects.count`` static objects of random colour,
    shape and size, and a circular robot. The robot is a dynamic pymunk body; with
    ``actions.drive: per_step`` its velocity is set before every physics step (the earlier
    drive), with ``tick`` (shipped) it is driven by pymunk's pattern for a driven body (its
    "tank" example): a kinematic *control body* joined to the robot by a pivot joint and a gear
    joint, both velocity constraints (``max_bias = 0``) with bounded forces. Each control tick sets the control body's velocity once, and pymunk holds
    the command for the whole tick while the contact solver lets walls and objects block the
    robot; no afford code runs per physics step (docs/foraging.md, "Motion"). The camera sees
    an object when its centre lies inside the view cone and range and the line of sight from
    the robot centre is not blocked by another object. Sensors are read only when a skill's
    controller or a snapshot asks, from the pose copied once per tick, and a reading is reused
    while neither the pose nor the objects changed.
Observations
    :meth:`Arena.snapshot` returns a :class:`afford.worlds.foraging.types.Snapshot`: odometry,
    sonar ring, gripper state and the camera's visible objects sorted by distance (from the
    gripper point, at the robot's front, to the object's nearest surface).

Size: one physics class of about 540 lines (construction, the two drives of ``actions.drive``,
camera with its caches, sonar, gripper); splitting it would scatter the shared pymunk state and
the per-tick pose copy.
"""

from __future__ import annotations

import math
import operator

import numpy as np
import pymunk

from afford.errors import AffordError
from afford.types import Rng
from afford.worlds.foraging import chipmunk as cp
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.objects import CAT_OBJECT, CAT_ROBOT, CAT_WALL, WorldObject
from afford.worlds.foraging.types import Pose, SeenObject, Snapshot

_SONAR_FILTER = pymunk.ShapeFilter(mask=CAT_OBJECT | CAT_WALL)
# the property setter itself: skip pymunk's per-attribute setattr guard (drive: per_step)
_SET_VELOCITY = pymunk.Body.velocity.fset
_BOUND_ID = operator.itemgetter(0, 1)  # closest_visible's order: lower bound, then id
#: Radius of the wall segments, mm.
WALL_RADIUS = 5.0
#: Robot mass (arbitrary units: only the ratio to the drive's force bounds matters).
ROBOT_MASS = 10.0
#: The drive's force bounds, as a multiple of what reaching any commanded velocity from any
#: other within one physics step takes (a reversal at full speed, or at full turn rate). Large
#: enough that in free space the robot moves exactly as commanded; bounded, so the contact
#: solver (unbounded) wins against the drive and walls and objects block the robot.
DRIVE_MARGIN = 2.0


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class Arena:
    """One foraging world instance. Call :meth:`reset` before use."""

    def __init__(self, cfg: ForagingConfig) -> None:
        self.cfg = cfg
        self.steps_per_tick = max(1, round(1.0 / (cfg.physics.control_rate * cfg.physics.dt)))
        self.tick_dt = self.steps_per_tick * cfg.physics.dt
        self.space: pymunk.Space = pymunk.Space()
        self.robot: pymunk.Body = pymunk.Body()
        self.control: pymunk.Body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self._robot_shape: pymunk.Shape | None = None
        # the C bodies behind robot and control body, and the space's queries (see chipmunk)
        self._robot_c = cp.body_ptr(self.robot)
        self._control_c = cp.body_ptr(self.control)
        self._queries = cp.Queries(self.space)
        self._driven = cfg.actions.drive == "tick"
        # each sonar beam's direction relative to the heading, 2 pi k / count
        self._beam_turns = tuple(2.0 * math.pi * k / cfg.sonar.count
                                 for k in range(cfg.sonar.count))
        # the robot's pose and gripper point, read from pymunk once per control tick
        self._x = self._y = self._a = self._gx = self._gy = 0.0
        self.objects: dict[int, WorldObject] = {}  # objects lying in the arena
        self.held: WorldObject | None = None
        self.t = 0.0
        self.physics_steps = 0
        self._noise_rng: Rng = np.random.default_rng(0)
        self.skill_rng: Rng = np.random.default_rng(1)
        cam = cfg.camera
        self._noisy = cam.noise_distance > 0 or cam.noise_size > 0 or cam.noise_bearing > 0
        # occlusion of each object as seen from (x, y) with the objects of _version: turning in
        # place (find) does not change it
        self._occ_key: tuple[float, float, int] = (math.nan, math.nan, -1)
        self._occ: dict[int, bool] = {}
        # the objects in camera range from (x, y) with the objects of _version, and the
        # direction to each (atan2): turning in place (find) does not change them either
        self._polar_key: tuple[float, float, int] = (math.nan, math.nan, -1)
        self._polar: list[tuple[WorldObject, float, float, float, float]] = []
        #: (object, x, y, bounding radius) of the objects in the arena, in insertion order
        self._objs: list[tuple[WorldObject, float, float, float]] = []
        self._version = 0  # bumped whenever objects are added or removed
        # the last camera and sonar readings and what they were taken from (see _sensor_key)
        self._cam_cache: tuple[tuple[float, ...], tuple[SeenObject, ...]] | None = None
        self._sonar_cache: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        # trajectory of the current action: (t, x, y, theta) at the control rate
        self.trace: list[tuple[float, float, float, float]] = []

    # ---------------------------------------------------------------- construction
    def reset(self, rng: Rng, start_holding: bool | float = False) -> Snapshot:
        """Build a fresh random layout from ``rng``; returns the first snapshot.

        ``start_holding`` forces (True/False) or, as a float, is the probability (drawn from
        ``rng`` after the layout) that the robot starts holding an extra object.
        """
        cfg = self.cfg
        self.empty_space()
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.damping = 1.0
        self._queries = cp.Queries(self.space)
        self.t = 0.0
        self.physics_steps = 0
        self.held = None
        self.objects = {}
        self.trace = []
        self._cam_cache = self._sonar_cache = None
        seed = int(rng.integers(2**63))
        self._noise_rng = np.random.default_rng(seed)
        # the skills' own draws (find's sweep direction): a stream of its own, so that they
        # leave the layout and the camera noise as they are
        self.skill_rng = np.random.default_rng((seed, 1))
        w, h = cfg.arena.width, cfg.arena.height
        walls = [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]
        # the walls' own static body, not ``space.static_body``: pymunk cannot remove that one
        # from its space, and empty_space() must leave no object in a space it lets go of
        wall_body = pymunk.Body(body_type=pymunk.Body.STATIC)
        self.space.add(wall_body)
        for a, b in walls:
            seg = pymunk.Segment(wall_body, a, b, WALL_RADIUS)
            seg.friction = 0.5
            seg.filter = pymunk.ShapeFilter(categories=CAT_WALL)
            self.space.add(seg)

        r = cfg.robot.radius
        placed: list[tuple[float, float, float]] = []  # (x, y, bounding radius)
        spot = self._free_spot(rng, r, placed)
        if spot is None:
            raise AffordError(f"world config: arena {w} x {h} mm is too small for the robot")
        rx, ry = spot
        placed.append((rx, ry, r))
        tick_drive = cfg.actions.drive == "tick"
        # per_step: the velocity is set directly and contacts must never turn the robot
        moment = pymunk.moment_for_circle(ROBOT_MASS, 0, r) if tick_drive else float("inf")
        self.robot = pymunk.Body(mass=ROBOT_MASS, moment=moment)
        self.robot.position = (rx, ry)
        self.robot.angle = float(rng.uniform(-math.pi, math.pi))
        rshape = pymunk.Circle(self.robot, r)
        rshape.friction = 0.0  # no tangential contact force: contacts never turn the robot
        rshape.elasticity = 0.0
        rshape.filter = pymunk.ShapeFilter(categories=CAT_ROBOT)
        self.space.add(self.robot, rshape)
        self._robot_shape = rshape
        self._robot_c = cp.body_ptr(self.robot)
        if tick_drive:
            self._add_drive()
        self._sync_pose()
        oc = cfg.objects
        for i in range(oc.count):
            obj = self._random_object(rng, i)
            spot = self._free_spot(rng, obj.radius, placed, tries=200)
            if spot is None:  # arena too crowded: skip the object (deterministically)
                continue
            obj.x, obj.y = spot
            placed.append((obj.x, obj.y, obj.radius))
            self._add_object(obj)
        if not isinstance(start_holding, bool):
            start_holding = bool(rng.random() < float(start_holding))
        if start_holding:
            extra = self._random_object(rng, oc.count)
            self.held = extra
        self._refresh_arrays()
        return self.snapshot()

    def empty_space(self) -> None:
        """Take every constraint, shape and body out of the current space, on this thread.

        pymunk frees a shape, body or constraint in a finalizer that first removes it from the
        Chipmunk space it is still in (and a space's own finalizer removes what it still holds).
        Those finalizers run wherever Python's cyclic garbage collector runs, and every pymunk
        shape is in a reference cycle (its user-data handle), so they can run in any thread that
        allocates: a progress bar's refresh thread, a Ray worker's. Such a finalizer touching a
        space that this thread is stepping, querying or tearing down at the same moment (cffi
        releases the GIL inside every Chipmunk call) aborted or crashed ``afford simulate`` at a
        terminal (docs/worlds.md, *Threads*). Emptied here, while this thread still holds every
        object, a space leaves nothing behind whose finalizer touches a space: each frees only
        its own memory, in whatever thread. :meth:`reset` calls this first; call it when done
        with a world whose objects may be collected while other threads run Python."""
        space = self.space
        space.remove(*space.constraints, *space.shapes, *space.bodies)

    def _random_object(self, rng: Rng, oid: int) -> WorldObject:
        oc = self.cfg.objects
        return WorldObject(
            id=oid,
            color=str(oc.colors[int(rng.integers(len(oc.colors)))]),
            shape=str(oc.shapes[int(rng.integers(len(oc.shapes)))]),
            size=float(round(rng.uniform(oc.size_min, oc.size_max), 1)),
            x=0.0,
            y=0.0,
            angle=float(rng.uniform(-math.pi, math.pi)),
        )

    def _free_spot(self, rng: Rng, radius: float, placed: list[tuple[float, float, float]],
                   tries: int = 1000) -> tuple[float, float] | None:
        cfg = self.cfg
        gap = cfg.objects.min_gap
        lo_x, hi_x = radius + gap, cfg.arena.width - radius - gap
        lo_y, hi_y = radius + gap, cfg.arena.height - radius - gap
        if hi_x <= lo_x or hi_y <= lo_y:
            return None
        for _ in range(tries):
            x, y = float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y))
            if all((x - px) ** 2 + (y - py) ** 2 > (radius + pr + gap) ** 2 for px, py, pr in placed):
                return x, y
        return None

    def _add_object(self, obj: WorldObject) -> None:
        body, shape = obj.make_shape()
        self.space.add(body, shape)
        self.objects[obj.id] = obj

    def _remove_object(self, obj: WorldObject) -> None:
        assert obj.body is not None and obj.pm_shape is not None
        self.space.remove(obj.body, obj.pm_shape)
        obj.body = obj.pm_shape = None
        del self.objects[obj.id]

    def _refresh_arrays(self) -> None:
        """Re-read the objects the sensors loop over (after objects were added or removed)."""
        self._version += 1
        self._objs = [(o, o.x, o.y, o.radius) for o in self.objects.values()]

    # ---------------------------------------------------------------- robot and physics
    @property
    def pose(self) -> Pose:
        return Pose(x=self._x, y=self._y, theta=wrap_angle(self._a))

    def gripper_point(self) -> tuple[float, float]:
        return (self._gx, self._gy)

    def _sync_pose(self) -> None:
        """Read the robot's pose from pymunk (the sensors use this copy until the next tick)."""
        p, a = cp.get_position(self._robot_c), cp.get_angle(self._robot_c)
        x, y = p.x, p.y
        if a != self._a or x != self._x or y != self._y:
            r = self.cfg.robot.radius
            self._x, self._y, self._a = x, y, a
            self._gx, self._gy = x + r * math.cos(a), y + r * math.sin(a)

    def place_robot(self, x: float, y: float, theta: float) -> None:
        """Put the robot at rest at a pose (tests and scripted scenes)."""
        self.robot.position = self.control.position = (x, y)
        self.robot.angle = self.control.angle = theta
        self.robot.velocity = self.control.velocity = (0.0, 0.0)
        self.robot.angular_velocity = self.control.angular_velocity = 0.0
        self._cam_cache = self._sonar_cache = None
        self._sync_pose()

    def _add_drive(self) -> None:
        """The driven-body pattern: a kinematic control body whose velocity is the command,
        joined to the robot by a pivot joint (linear velocity) and a gear joint (turn rate).

        ``max_bias = 0`` makes both pure velocity constraints (no pull towards the control
        body's pose, which drifts through walls freely: it has no shape). Their force bounds
        (:data:`DRIVE_MARGIN`) let the robot reach any command within one physics step.
        """
        rc, dt = self.cfg.robot, self.cfg.physics.dt
        robot = self.robot
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = robot.position
        self.control.angle = robot.angle
        pivot = pymunk.PivotJoint(self.control, robot, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = DRIVE_MARGIN * robot.mass * 2.0 * rc.max_speed / dt
        gear = pymunk.GearJoint(self.control, robot, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = DRIVE_MARGIN * robot.moment * 2.0 * rc.max_turn_rate / dt
        self.space.add(self.control, pivot, gear)
        self._control_c = cp.body_ptr(self.control)

    def tick(self, v: float, w: float) -> None:
        """Run one control tick: command (v mm/s, w rad/s), clipped to the robot's limits, with
        the drive of ``actions.drive`` (:meth:`_tick_per_step` or :meth:`_tick_driven`)."""
        if self._driven:
            self._tick_driven(v, w)
        else:
            self._tick_per_step(v, w)
        self._end_tick()

    def hold(self, ticks: int) -> None:
        """``ticks`` control ticks of the command (0, 0) (pick, drop hold still): what as many
        ``tick(0.0, 0.0)`` do; under ``drive: tick`` the command is set once (setting a
        kinematic body's velocity again to the same value changes nothing in Chipmunk)."""
        if not self._driven:
            for _ in range(ticks):
                self.tick(0.0, 0.0)
            return
        cp.set_velocity(self._control_c, (0.0, 0.0))
        cp.set_angular_velocity(self._control_c, 0.0)
        space, dt, n = self.space, self.cfg.physics.dt, self.steps_per_tick
        for _ in range(ticks):
            cp.step(space, dt, n)
            self._end_tick()

    def _end_tick(self) -> None:
        """A tick's bookkeeping: clocks, the pose read from pymunk, the trace sample."""
        self.physics_steps += self.steps_per_tick
        self.t += self.tick_dt
        self._sync_pose()
        self.trace.append((self.t, self._x, self._y, wrap_angle(self._a)))

    def _tick_per_step(self, v: float, w: float) -> None:
        """``drive: per_step``: the robot's velocity is set before every physics step along its
        current heading, minus the component into each contact (commanding the velocity
        directly would override the contact solver and let the robot sink into walls)."""
        rc = self.cfg.robot
        v = max(-rc.max_speed, min(rc.max_speed, v))
        w = max(-rc.max_turn_rate, min(rc.max_turn_rate, w))
        dt = self.cfg.physics.dt
        body = self.robot
        # Contacts are only possible when something is within this tick's travel distance;
        # checking that once per tick keeps the per-physics-step work to a minimum.
        near = self._clearance() <= abs(v) * self.tick_dt + 20.0
        body.angular_velocity = w
        if v == 0.0 and not near:
            body.velocity = (0.0, 0.0)
            for _ in range(self.steps_per_tick):
                self.space.step(dt)
        else:
            for _ in range(self.steps_per_tick):
                a = body.angle
                vx, vy = v * math.cos(a), v * math.sin(a)
                if near:
                    normals: list[pymunk.Vec2d] = []
                    body.each_arbiter(self._collect_normal, normals)
                    for n in normals:
                        d = vx * n.x + vy * n.y
                        if d > 0.0:
                            vx, vy = vx - d * n.x, vy - d * n.y
                _SET_VELOCITY(body, (vx, vy))
                self.space.step(dt)
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0

    def _collect_normal(self, arb: pymunk.Arbiter, out: list[pymunk.Vec2d]) -> None:
        """Contact normal pointing from the robot into the other body."""
        out.append(arb.normal if arb.shapes[0] is self._robot_shape else -arb.normal)

    def _clearance(self) -> float:
        """Lower bound of the free distance between the robot's surface and anything else."""
        p = self.robot.position
        r = self.cfg.robot.radius
        w, h = self.cfg.arena.width, self.cfg.arena.height
        px, py = p.x, p.y
        c = min(px, py, w - px, h - py) - r - 5.0
        for o in self.objects.values():  # a dozen objects: plain floats beat numpy here
            c = min(c, math.hypot(o.x - px, o.y - py) - o.radius - r)
        return c

    def _tick_driven(self, v: float, w: float) -> None:
        """``drive: tick``: pymunk's driven body.

        The command is set once and held by the physics for the whole tick. The linear velocity
        points along the chord of the arc that (v, w) would trace in the tick, scaled to the
        chord's length: a turn while driving is a polyline whose vertices lie on the arc. The
        drive acts through pymunk's solver, which integrates positions before it solves the
        joints, so a command moves the robot from the tick's second physics step on (the first
        step still moves it with the previous command): a 20 ms actuator lag at the shipped dt.
        """
        rc = self.cfg.robot
        if v != 0.0:
            v = max(-rc.max_speed, min(rc.max_speed, v))
        w = max(-rc.max_turn_rate, min(rc.max_turn_rate, w))
        ctrl = self._control_c
        half = 0.5 * w * self.tick_dt  # half the turn of this tick
        if v != 0.0:
            a = self._a + half
            s = v * math.sin(half) / half if half != 0.0 else v  # chord length / tick_dt
            cp.set_velocity(ctrl, (s * math.cos(a), s * math.sin(a)))
        else:
            cp.set_velocity(ctrl, (0.0, 0.0))
        cp.set_angular_velocity(ctrl, w)
        cp.step(self.space, self.cfg.physics.dt, self.steps_per_tick)

    def begin_trace(self) -> None:
        self.trace = [(self.t, self._x, self._y, wrap_angle(self._a))]

    # ---------------------------------------------------------------- sensors
    def camera(self) -> tuple[SeenObject, ...]:
        """Objects whose centre is inside the view cone and range, with a free line of sight."""
        seen = self._cached_camera()
        if seen is None:
            seen = self._camera()
            self._cam_cache = (self._sensor_key(), seen)
        return seen

    def _cached_camera(self) -> tuple[SeenObject, ...] | None:
        """The camera reading of the current pose and objects, if it was already taken."""
        c = self._cam_cache
        return c[1] if c is not None and c[0] == self._sensor_key() else None

    def _sensor_key(self) -> tuple[float, ...]:
        """What a reading depends on: the robot's pose and the objects (their version). A robot
        at rest (pick, drop, a blocked goto) reads the same again; with camera noise, a reading
        is redrawn every physics step instead."""
        if self._noisy:
            return (float(self.physics_steps), float(self._version))
        return (self._x, self._y, self._a, float(self._version))

    def closest_visible(self) -> SeenObject | None:
        """``camera()[0]`` (or None), computing only as many objects as it takes.

        Objects in range and inside the view cone are taken in order of a lower bound on their
        surface distance (centre distance minus bounding radius); once that bound exceeds the
        best exact distance no later one can be closer. Same result as ``camera()``, bit for
        bit (tested); each object is judged as :meth:`observe` judges it.
        """
        seen = self._cached_camera()
        if seen is None and self._noisy:  # noise draws follow camera()'s order: use it as is
            seen = self.camera()
        if seen is not None:
            return seen[0] if seen else None
        cam = self.cfg.camera
        gx, gy = self._gx, self._gy
        px, py, theta, half = self._x, self._y, self._a, cam.fov / 2.0
        hypot, pi, turn = math.hypot, math.pi, 2 * math.pi
        # (lower bound of surface distance, id, object, bearing) of the objects in the cone
        cands: list[tuple[float, int, WorldObject, float]] = []
        for o, ox, oy, rad, direction in self._in_range():
            b = (direction - theta + pi) % turn - pi
            if abs(b) <= half:
                cands.append((hypot(ox - gx, oy - gy) - rad - 1e-6, o.id, o, b))
        cands.sort(key=_BOUND_ID)
        best: SeenObject | None = None
        for bound, _, o, b in cands:
            if best is not None and bound > best.distance + 1e-3:
                break
            if self._occluded(o, px, py):
                continue
            seen_o = self._report(o, b, (gx, gy))
            if best is None or (seen_o.distance, seen_o.id) < (best.distance, best.id):
                best = seen_o
        return best

    def observe(self, object_id: int) -> SeenObject | None:
        """The camera's view of one object (None if it is not visible), as ``camera()`` has it."""
        seen = self._cached_camera()
        if seen is None and self._noisy:
            seen = self.camera()
        if seen is not None:
            return next((o for o in seen if o.id == object_id), None)
        obj = self.objects.get(object_id)
        if obj is None or obj.pm_shape is None:
            return None
        cam = self.cfg.camera
        px, py = self._x, self._y
        dx, dy = obj.x - px, obj.y - py
        if math.hypot(dx, dy) > cam.range:
            return None
        b = (math.atan2(dy, dx) - self._a + math.pi) % (2 * math.pi) - math.pi
        if abs(b) > cam.fov / 2.0 or self._occluded(obj, px, py):
            return None
        return self._report(obj, b, (self._gx, self._gy))

    def _occluded(self, obj: WorldObject, px: float, py: float) -> bool:
        """Is the line of sight from (px, py) to the centre of ``obj`` blocked by another object?

        Remembered per robot position (turning in place does not change it).
        """
        key = (px, py, self._version)
        if key != self._occ_key:
            self._occ_key, self._occ = key, {}
        else:
            known = self._occ.get(obj.id)
            if known is not None:
                return known
        occluded = self._sight_blocked(obj, px, py)
        self._occ[obj.id] = occluded
        return occluded

    def _sight_blocked(self, obj: WorldObject, px: float, py: float) -> bool:
        # the object's own shape is in a group of its own, which its sight filter skips
        return self._queries.blocked((px, py), (obj.x, obj.y), obj.sight_filter)

    def _report(self, obj: WorldObject, bearing: float, gp: tuple[float, float]) -> SeenObject:
        """What the camera reports of ``obj`` (inside the view cone, not occluded)."""
        shape = obj.pm_shape
        assert shape is not None
        surf = max(0.0, self._queries.distance(shape, gp))
        size = obj.size
        b = bearing
        if self._noisy:
            cam, rng = self.cfg.camera, self._noise_rng
            surf = max(0.0, surf + float(rng.normal(0.0, cam.noise_distance)))
            size = max(1.0, size + float(rng.normal(0.0, cam.noise_size)))
            b = wrap_angle(b + float(rng.normal(0.0, cam.noise_bearing)))
        return SeenObject(id=obj.id, color=obj.color, shape=obj.shape, size=size,
                          distance=round(surf, 3), bearing=round(wrap_angle(b), 6))

    def _in_range(self) -> list[tuple[WorldObject, float, float, float, float]]:
        """(object, x, y, bounding radius, direction from the robot) of the objects within
        camera range, in insertion order; remembered per robot position."""
        px, py = self._x, self._y
        key = (px, py, self._version)
        if key != self._polar_key:
            rng_, hypot, atan2 = self.cfg.camera.range, math.hypot, math.atan2
            self._polar = [(o, ox, oy, rad, atan2(oy - py, ox - px))
                           for o, ox, oy, rad in self._objs if hypot(ox - px, oy - py) <= rng_]
            self._polar_key = key
        return self._polar

    def _camera(self) -> tuple[SeenObject, ...]:
        # A dozen objects: plain float arithmetic beats numpy's per-call overhead here. Objects
        # are reported in insertion order (the order noise is drawn in), then sorted.
        cam = self.cfg.camera
        px, py, theta = self._x, self._y, self._a
        half = cam.fov / 2.0
        gp = (self._gx, self._gy)
        seen: list[SeenObject] = []
        for o, _, _, _, direction in self._in_range():
            b = (direction - theta + math.pi) % (2 * math.pi) - math.pi
            if abs(b) > half or self._occluded(o, px, py):
                continue
            seen.append(self._report(o, b, gp))
        seen.sort(key=lambda o: (o.distance, o.id))
        return tuple(seen)

    def sonar(self) -> tuple[float, ...]:
        """Ranges (mm from the robot's surface) of the sonar ring, first beam straight ahead."""
        sc = self.cfg.sonar
        if sc.count == 0:
            return ()
        key = (self._x, self._y, self._a, float(self._version))
        c = self._sonar_cache
        if c is not None and c[0] == key:
            return c[1]
        px, py, a0, r = self._x, self._y, self._a, self.cfg.robot.radius
        reach, query = sc.range, self._queries.segment_alpha
        far, cos, sin = r + reach, math.cos, math.sin
        out = []
        for turn in self._beam_turns:
            a = a0 + turn
            ca, sa = cos(a), sin(a)
            alpha = query((px + r * ca, py + r * sa), (px + far * ca, py + far * sa),
                          _SONAR_FILTER)
            out.append(round(reach * alpha, 3) if alpha is not None else reach)
        ring = tuple(out)
        self._sonar_cache = (key, ring)
        return ring

    def snapshot(self) -> Snapshot:
        pose = self.pose
        return Snapshot(
            t=round(self.t, 6),
            pose=Pose(x=round(pose.x, 3), y=round(pose.y, 3), theta=round(pose.theta, 6)),
            sonar=self.sonar(),
            holding=self.held is not None,
            held=self.held.as_held() if self.held is not None else None,
            visible=self.camera(),
        )

    # ---------------------------------------------------------------- gripper
    def grasp(self, obj_id: int) -> None:
        """Take object ``obj_id`` out of the arena into the gripper (the action checks limits)."""
        obj = self.objects[obj_id]
        self._remove_object(obj)
        self.held = obj
        self._refresh_arrays()

    def release(self) -> WorldObject | None:
        """Put the held object down in front of the robot, on the first free spot found."""
        obj = self.held
        if obj is None:
            return None
        px, py, a, r = self._x, self._y, self._a, self.cfg.robot.radius
        w, h = self.cfg.arena.width, self.cfg.arena.height
        chosen = None
        for da in (0.0, 0.5, -0.5, 1.0, -1.0, 1.6, -1.6, 2.3, -2.3, math.pi):
            d = r + obj.radius + 30.0
            x, y = px + d * math.cos(a + da), py + d * math.sin(a + da)
            if not (obj.radius < x < w - obj.radius and obj.radius < y < h - obj.radius):
                continue
            if all((x - o.x) ** 2 + (y - o.y) ** 2 > (obj.radius + o.radius + 5.0) ** 2
                   for o in self.objects.values()):
                chosen = (x, y)
                break
        if chosen is None:  # nowhere free: put it down where the gripper is
            chosen = self.gripper_point()
        obj.x, obj.y = float(chosen[0]), float(chosen[1])
        obj.angle = float(a)
        self.held = None
        self._add_object(obj)
        self._refresh_arrays()
        return obj

    def layout(self) -> dict[str, object]:
        """Object layout and robot pose (logged at episode start)."""
        pose = self.pose
        return {
            "arena": {"width": self.cfg.arena.width, "height": self.cfg.arena.height},
            "robot": {"x": pose.x, "y": pose.y, "theta": pose.theta, "radius": self.cfg.robot.radius},
            "objects": [o.layout() for o in self.objects.values()],
            "held": self.held.layout() if self.held is not None else None,
        }
