"""The foraging arena: walls, a differential-drive robot moved by pymunk, objects and sensors.

Description
    A rectangular arena (mm) with walls, ``objects.count`` static objects of random colour,
    shape and size, and a circular robot. The robot is a dynamic pymunk body whose velocity is
    commanded each physics step from differential-drive commands (v, w), so walls and objects
    block it. The camera sees an object when its centre lies inside the view cone and range and
    the line of sight from the robot centre is not blocked by another object.
Observations
    :meth:`World.snapshot` returns a :class:`afford.worlds.foraging.types.Snapshot`: odometry,
    sonar ring, gripper state and the camera's visible objects sorted by distance (from the
    gripper point, at the robot's front, to the object's nearest surface).

Size: one physics class a little over 400 lines (construction, motion, camera, sonar, gripper);
splitting it would scatter the shared pymunk state.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from afford.errors import AffordError
from afford.types import Rng
from afford.worlds.foraging.config import WorldConfig
from afford.worlds.foraging.objects import CAT_OBJECT, CAT_ROBOT, CAT_WALL, WorldObject
from afford.worlds.foraging.types import Pose, SeenObject, Snapshot

_SET_VELOCITY = pymunk.Body.velocity.fset
_OBJECT_FILTER = pymunk.ShapeFilter(mask=CAT_OBJECT)
_SONAR_FILTER = pymunk.ShapeFilter(mask=CAT_OBJECT | CAT_WALL)


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


class World:
    """One foraging world instance. Call :meth:`reset` before use."""

    def __init__(self, cfg: WorldConfig) -> None:
        self.cfg = cfg
        self.steps_per_tick = max(1, round(1.0 / (cfg.physics.control_rate * cfg.physics.dt)))
        self.tick_dt = self.steps_per_tick * cfg.physics.dt
        self.space: pymunk.Space = pymunk.Space()
        self.robot: pymunk.Body = pymunk.Body()
        self._robot_shape: pymunk.Shape | None = None
        self.objects: dict[int, WorldObject] = {}  # objects lying in the arena
        self.held: WorldObject | None = None
        self.t = 0.0
        self.physics_steps = 0
        self._noise_rng: Rng = np.random.default_rng(0)
        cam = cfg.camera
        self._noisy = cam.noise_distance > 0 or cam.noise_size > 0 or cam.noise_bearing > 0
        self._ids = np.zeros(0, dtype=np.int64)
        self._xy = np.zeros((0, 2))
        self._rad = np.zeros(0)
        self._version = 0  # bumped whenever objects are added or removed
        self._cam_cache: tuple[tuple[int, int], tuple[SeenObject, ...]] | None = None
        # trajectory of the current action: (t, x, y, theta) at the control rate
        self.trace: list[tuple[float, float, float, float]] = []

    # ---------------------------------------------------------------- construction
    def reset(self, rng: Rng, start_holding: bool | float = False) -> Snapshot:
        """Build a fresh random layout from ``rng``; returns the first snapshot.

        ``start_holding`` forces (True/False) or, as a float, is the probability (drawn from
        ``rng`` after the layout) that the robot starts holding an extra object.
        """
        cfg = self.cfg
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.damping = 1.0
        self.t = 0.0
        self.physics_steps = 0
        self.held = None
        self.objects = {}
        self.trace = []
        self._cam_cache = None
        self._noise_rng = np.random.default_rng(rng.integers(2**63))
        w, h = cfg.arena.width, cfg.arena.height
        walls = [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]
        for a, b in walls:
            seg = pymunk.Segment(self.space.static_body, a, b, 5.0)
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
        self.robot = pymunk.Body(mass=10.0, moment=float("inf"))
        self.robot.position = (rx, ry)
        self.robot.angle = float(rng.uniform(-math.pi, math.pi))
        rshape = pymunk.Circle(self.robot, r)
        rshape.friction = 0.0
        rshape.elasticity = 0.0
        rshape.filter = pymunk.ShapeFilter(categories=CAT_ROBOT)
        self.space.add(self.robot, rshape)
        self._robot_shape = rshape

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
        self._version += 1
        objs = list(self.objects.values())
        self._ids = np.array([o.id for o in objs], dtype=np.int64)
        self._xy = np.array([(o.x, o.y) for o in objs], dtype=float).reshape(-1, 2)
        self._rad = np.array([o.radius for o in objs], dtype=float)

    # ---------------------------------------------------------------- robot and physics
    @property
    def pose(self) -> Pose:
        p = self.robot.position
        return Pose(x=float(p.x), y=float(p.y), theta=wrap_angle(float(self.robot.angle)))

    def gripper_point(self) -> tuple[float, float]:
        p, a, r = self.robot.position, self.robot.angle, self.cfg.robot.radius
        return (p.x + r * math.cos(a), p.y + r * math.sin(a))

    def tick(self, v: float, w: float) -> None:
        """Run one control tick: command (v mm/s, w rad/s), clipped to the robot's limits."""
        rc = self.cfg.robot
        v = max(-rc.max_speed, min(rc.max_speed, v))
        w = max(-rc.max_turn_rate, min(rc.max_turn_rate, w))
        dt = self.cfg.physics.dt
        body = self.robot
        # Contacts are only possible when something is within this tick's travel distance;
        # checking that once per tick keeps the per-physics-step work to a minimum.
        near = self._clearance() <= abs(v) * self.tick_dt + 20.0
        body.angular_velocity = w
        set_velocity = _SET_VELOCITY  # the property setter itself: skips pymunk's setattr guard
        if v == 0.0 and not near:
            body.velocity = (0.0, 0.0)
            for _ in range(self.steps_per_tick):
                self.space.step(dt)
        else:
            for _ in range(self.steps_per_tick):
                a = body.angle
                vx, vy = v * math.cos(a), v * math.sin(a)
                if near:
                    # Commanding the velocity directly would override the contact solver and
                    # let the robot sink into walls; remove the component into each contact.
                    normals: list[pymunk.Vec2d] = []
                    body.each_arbiter(self._collect_normal, normals)
                    for n in normals:
                        d = vx * n.x + vy * n.y
                        if d > 0.0:
                            vx, vy = vx - d * n.x, vy - d * n.y
                set_velocity(body, (vx, vy))
                self.space.step(dt)
        self.physics_steps += self.steps_per_tick
        self.t += self.tick_dt
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        p = body.position
        self.trace.append((self.t, float(p.x), float(p.y), wrap_angle(float(body.angle))))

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

    def begin_trace(self) -> None:
        p = self.robot.position
        self.trace = [(self.t, float(p.x), float(p.y), wrap_angle(float(self.robot.angle)))]

    # ---------------------------------------------------------------- sensors
    def camera(self) -> tuple[SeenObject, ...]:
        """Objects whose centre is inside the view cone and range, with a free line of sight."""
        seen = self._cached_camera()
        if seen is None:
            seen = self._camera()
            self._cam_cache = ((self.physics_steps, self._version), seen)
        return seen

    def _cached_camera(self) -> tuple[SeenObject, ...] | None:
        """The camera reading of the current physics step, if it was already taken."""
        c = self._cam_cache
        return c[1] if c is not None and c[0] == (self.physics_steps, self._version) else None

    def closest_visible(self) -> SeenObject | None:
        """``camera()[0]`` (or None), computing only as many objects as it takes.

        Objects in range are taken in order of a lower bound on their surface distance (centre
        distance minus bounding radius); once that bound exceeds the best exact distance no
        later one can be closer. Same result as ``camera()``, bit for bit (tested).
        """
        seen = self._cached_camera()
        if seen is None and self._noisy:  # noise draws follow camera()'s order: use it as is
            seen = self.camera()
        if seen is not None:
            return seen[0] if seen else None
        cam = self.cfg.camera
        p = self.robot.position
        gx, gy = self.gripper_point()
        lower: list[tuple[float, int]] = []  # (lower bound of surface distance, object id)
        for o in self.objects.values():
            if math.hypot(o.x - p.x, o.y - p.y) <= cam.range:
                lower.append((math.hypot(o.x - gx, o.y - gy) - o.radius - 1e-6, o.id))
        lower.sort()
        best: SeenObject | None = None
        for bound, oid in lower:
            if best is not None and bound > best.distance + 1e-3:
                break
            o = self.observe(oid)
            if o is not None and (best is None or (o.distance, o.id) < (best.distance, best.id)):
                best = o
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
        # one object: plain float arithmetic is cheaper than the vectorised camera
        cam = self.cfg.camera
        p = self.robot.position
        dx, dy = obj.x - p.x, obj.y - p.y
        if math.hypot(dx, dy) > cam.range:
            return None
        b = (math.atan2(dy, dx) - self.robot.angle + math.pi) % (2 * math.pi) - math.pi
        if abs(b) > cam.fov / 2.0:
            return None
        return self._report(obj, b, self.gripper_point(), check_occlusion=True)

    def _report(self, obj: WorldObject, bearing: float, gp: tuple[float, float],
                check_occlusion: bool) -> SeenObject | None:
        """What the camera reports of ``obj`` (inside the view cone), or None if it is occluded."""
        shape = obj.pm_shape
        assert shape is not None
        if check_occlusion:
            p = self.robot.position
            if any(hit.shape is not shape for hit in
                   self.space.segment_query((p.x, p.y), (obj.x, obj.y), 0.0, _OBJECT_FILTER)):
                return None
        surf = max(0.0, float(shape.point_query(gp).distance))
        size = obj.size
        b = bearing
        if self._noisy:
            cam, rng = self.cfg.camera, self._noise_rng
            surf = max(0.0, surf + float(rng.normal(0.0, cam.noise_distance)))
            size = max(1.0, size + float(rng.normal(0.0, cam.noise_size)))
            b = wrap_angle(b + float(rng.normal(0.0, cam.noise_bearing)))
        return SeenObject(id=obj.id, color=obj.color, shape=obj.shape, size=size,
                          distance=round(surf, 3), bearing=round(wrap_angle(b), 6))

    def _camera(self) -> tuple[SeenObject, ...]:
        if self._xy.shape[0] == 0:
            return ()
        cam = self.cfg.camera
        p = self.robot.position
        px, py = p.x, p.y
        theta = self.robot.angle
        d = self._xy - (px, py)
        dist_c = np.hypot(d[:, 0], d[:, 1])
        bearing = (np.arctan2(d[:, 1], d[:, 0]) - theta + np.pi) % (2 * np.pi) - np.pi
        cand = np.nonzero((dist_c <= cam.range) & (np.abs(bearing) <= cam.fov / 2.0))[0]
        if cand.size == 0:
            return ()
        # Cheap occlusion pre-test, all candidates at once: does any other object's bounding
        # circle touch the sight line? Only then ask pymunk for the exact shapes on the line.
        sx, sy = d[cand, 0], d[cand, 1]  # (k,) sight vectors
        L2 = np.maximum(sx * sx + sy * sy, 1e-9)
        t = np.clip((np.outer(sx, d[:, 0]) + np.outer(sy, d[:, 1])) / L2[:, None], 0.0, 1.0)
        ex = d[None, :, 0] - t * sx[:, None]
        ey = d[None, :, 1] - t * sy[:, None]
        touch = ex * ex + ey * ey <= (self._rad * self._rad)[None, :]
        touch[np.arange(cand.size), cand] = False
        maybe = touch.any(axis=1)
        gp = self.gripper_point()
        seen = [o for k, i in enumerate(cand)
                if (o := self._report(self.objects[int(self._ids[i])], float(bearing[i]), gp,
                                      check_occlusion=bool(maybe[k]))) is not None]
        seen.sort(key=lambda o: (o.distance, o.id))
        return tuple(seen)

    def sonar(self) -> tuple[float, ...]:
        sc = self.cfg.sonar
        if sc.count == 0:
            return ()
        p, a0, r = self.robot.position, self.robot.angle, self.cfg.robot.radius
        out = []
        for k in range(sc.count):
            a = a0 + 2.0 * math.pi * k / sc.count
            ca, sa = math.cos(a), math.sin(a)
            start = (p.x + r * ca, p.y + r * sa)
            end = (p.x + (r + sc.range) * ca, p.y + (r + sc.range) * sa)
            hit = self.space.segment_query_first(start, end, 0.0, _SONAR_FILTER)
            out.append(round(sc.range * hit.alpha, 3) if hit is not None else sc.range)
        return tuple(out)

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
        p, a, r = self.robot.position, self.robot.angle, self.cfg.robot.radius
        w, h = self.cfg.arena.width, self.cfg.arena.height
        chosen = None
        for da in (0.0, 0.5, -0.5, 1.0, -1.0, 1.6, -1.6, 2.3, -2.3, math.pi):
            d = r + obj.radius + 30.0
            x, y = p.x + d * math.cos(a + da), p.y + d * math.sin(a + da)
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
