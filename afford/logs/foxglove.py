"""Foxglove channels in afford logs: the world, the robot and every action as Foxglove and Rerun
show them without afford (docs/logs.md).

The JSON channels (:mod:`afford.logs.records`) stay the ground truth for learning; these
channels say the same things in the published Foxglove protobuf schemas
(``foxglove-schemas-protobuf``; schemas registered as ``FileDescriptorSet`` by
``mcap-protobuf-support``), so ``rerun mcap convert -d foxglove`` and Foxglove open a log as a
scene:

``/foxglove/scene`` (``foxglove.SceneUpdate``)
    the whole scene in every message, after a delete-all: the arena (``Drawing.scenery``), the
    robot (``Drawing.robot`` and ``Drawing.sensors``, in frame ``robot``, frame-locked) and one
    entity ``object/<id>`` per object (outline and, for a convex outline, a filled triangle fan,
    in ``Drawing.color``; every property of its layout record as entity metadata, lengths in
    metres like the geometry). Sent at each episode start (the layout) and after each step
    whose events moved objects (``picked``: the object held in front of the robot, in frame
    ``robot`` and frame-locked, so it moves with the robot; ``dropped`` or any other kind:
    where the record puts it). Foxglove shows the latest message of a topic after a seek, so
    every message is complete: a seek anywhere shows the arena, the robot and every object.
``/foxglove/tf`` (``foxglove.FrameTransforms``)
    one message per step, stamped at its first trajectory sample, holding one
    ``foxglove.FrameTransform`` ``world`` -> ``robot`` per sample, each stamped at that sample's
    time (the JSON trajectory's ``t, x, y, theta``). One message per step rather than one per
    sample: a third of the cost (docs/logs.md), and viewers place each transform at its own
    timestamp, as a ROS TF buffer does.
``/foxglove/log`` (``foxglove.Log``)
    one line per experience, ``episode E step S: ACTION -> OUTCOME (degree D, reward R)``
    (``INFO`` for success, ``WARNING`` for failure), and ``episode E end: return R, length N``.

Units: Foxglove uses metres and seconds. Positions are the world's units times
``Drawing.metres_per_unit`` (optional attribute; default 0.001, since afford's physical worlds
use millimetres; Minigrid says 1.0: a cell is a metre). So are the metadata ``x`` and ``y`` of
an object and the properties the drawing names in its optional ``length_properties`` (foraging:
``size``); a held object's ``x`` and ``y`` are where it is drawn, in the robot's frame. Times are the run's simulated clock
(:class:`RunClock`): each episode's simulated time, continued from where the previous episode
ended, in nanoseconds; every channel of the log, JSON ones included, is stamped on it.

What a world provides (nothing else is world-specific here): trajectory samples
``(t, x, y, theta)`` in ``SkillResult.trace``; ``World.layout()`` with ``objects`` as layout
records (``id`` plus properties and pose ``x``, ``y``, ``angle``) and optionally ``held``; events
``picked`` / ``dropped`` / other kinds; and ``WorldKind.drawing`` (a
:class:`~afford.worlds.drawing.Drawing`) for the scene. A world without a drawing still gets
``/foxglove/tf`` and ``/foxglove/log``.

Size: over 420 lines (the three channels' encoders, the scene's entity bytes and the reader
share the channel constants, the units and the run clock; split, they would import each other).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color as PbColor
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log as PbLog
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.timestamp_pb2 import Timestamp
from mcap_protobuf.schema import build_file_descriptor_set

from afford.types import JSONDict

if TYPE_CHECKING:
    from afford.worlds.drawing import Drawing

TOPIC_SCENE = "/foxglove/scene"
TOPIC_TF = "/foxglove/tf"
TOPIC_LOG = "/foxglove/log"
#: Channel -> the message class written on it.
MESSAGES: dict[str, Any] = {TOPIC_SCENE: SceneUpdate, TOPIC_TF: FrameTransforms,
                            TOPIC_LOG: PbLog}
FOXGLOVE_TOPICS = tuple(MESSAGES)
#: Channel -> its schema name (the protobuf message's full name, e.g. ``foxglove.SceneUpdate``).
FOXGLOVE_SCHEMAS = {t: m.DESCRIPTOR.full_name for t, m in MESSAGES.items()}
WORLD_FRAME = "world"
ROBOT_FRAME = "robot"
DEFAULT_METRES_PER_UNIT = 0.001
LOG_NAME = "afford"
OBJECT_LINE = 0.01  # outline thickness of objects, metres
Message = tuple[str, float, bytes]  # (topic, simulated run time in seconds, payload)


@functools.cache
def schema_data(topic: str) -> bytes:
    """The serialized ``FileDescriptorSet`` of a channel's message (MCAP ``protobuf`` schema)."""
    return build_file_descriptor_set(MESSAGES[topic]).SerializeToString()


class RunClock:
    """The run's simulated clock: each episode's time continued from where the last one ended.

    :meth:`start_episode` at an episode's first time ``t``; :meth:`ns` of any later time of
    that episode is ``(end of the previous episode + t - t_first)`` in nanoseconds.
    """

    def __init__(self) -> None:
        self.base = 0.0
        self.end = 0.0

    def start_episode(self, t: float) -> None:
        self.base = self.end - t

    def ns(self, t: float) -> int:
        run = self.base + t
        if run > self.end:
            self.end = run
        return max(0, round(run * 1e9))


def _color(c: Iterable[int]) -> PbColor:
    v = [float(x) / 255.0 for x in c]
    return PbColor(r=v[0], g=v[1], b=v[2], a=v[3] if len(v) > 3 else 1.0)


def _convex(pts: list[tuple[float, float]]) -> bool:
    """Whether the polygon ``pts`` (open: its first point not repeated) is convex."""
    n = len(pts)
    if n < 3:
        return False
    sign = 0
    for i in range(n):
        (ax, ay), (bx, by), (cx, cy) = pts[i - 2], pts[i - 1], pts[i]
        cross = (bx - ax) * (cy - by) - (by - ay) * (cx - bx)
        if abs(cross) > 1e-12:
            if sign == 0:
                sign = 1 if cross > 0 else -1
            elif (cross > 0) != (sign > 0):
                return False
    return sign != 0


@functools.cache
def _fan(n: int) -> tuple[int, ...]:
    """Triangle indices of a fan over a convex polygon's ``n`` points."""
    return tuple(k for i in range(1, n - 1) for k in (0, i, i + 1))


def _varint(n: int) -> bytes:
    """``n`` (>= 0) as a protobuf base-128 varint."""
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _field(number: int, payload: bytes) -> bytes:
    """A length-delimited protobuf field (an embedded message): tag, length, payload."""
    return _varint(number << 3 | 2) + _varint(len(payload)) + payload


def _body(entity: SceneEntity) -> bytes:
    """A ``SceneEntity`` serialized without its timestamp (field 1), see ``_scene``."""
    entity.ClearField("timestamp")
    return entity.SerializeToString()


def _stamp(ts: Any, ns: int) -> None:
    """Set a ``google.protobuf.Timestamp`` to ``ns`` nanoseconds (faster than FromNanoseconds)."""
    ts.seconds, ts.nanos = divmod(ns, 1_000_000_000)


class FoxgloveChannels:
    """Encodes a run's records as Foxglove messages (see the module docstring).

    ``drawing`` and ``config``: the world's :class:`~afford.worlds.drawing.Drawing` (None: no
    scene channel) and validated config. The methods return :data:`Message` tuples stamped in
    simulated seconds of the episode; the writer puts them on the run clock.
    """

    def __init__(self, drawing: Drawing | None, config: Any) -> None:
        self.drawing = drawing
        self.config = config
        self.scale = float(getattr(drawing, "metres_per_unit", DEFAULT_METRES_PER_UNIT))
        self.topics = FOXGLOVE_TOPICS if drawing is not None else \
            tuple(t for t in FOXGLOVE_TOPICS if t != TOPIC_SCENE)
        self.lengths = frozenset(("x", "y", *getattr(drawing, "length_properties", ())))
        self._in_arena: dict[Any, JSONDict] = {}  # id -> the layout record of a lying object
        self._held: JSONDict | None = None  # the held object's record
        # entity bodies (serialized without their timestamp, see _scene)
        self._arena: bytes | None = None  # this episode's arena
        self._robot: bytes | None = None
        self._arenas: dict[tuple[Any, ...], bytes] = {}
        #: (id, held) -> (the record's items, its entity body): see _drawn_object
        self._objects: dict[tuple[Any, bool], tuple[tuple[Any, ...], bytes]] = {}
        self._log_line = PbLog()  # step(): one log message, refilled

    # ------------------------------------------------------------------ scene
    def _line(self, points: np.ndarray, color: Iterable[int], thickness: float) -> LinePrimitive:
        s = self.scale
        line = LinePrimitive(type=LinePrimitive.LINE_STRIP, thickness=thickness,
                             color=_color(color))
        line.pose.orientation.w = 1.0
        line.points.extend(Point3(x=float(x) * s, y=float(y) * s) for x, y in points)
        return line

    def _entity(self, entity_id: str, frame: str, ns: int) -> SceneEntity:
        e = SceneEntity(id=entity_id, frame_id=frame, frame_locked=frame == ROBOT_FRAME)
        _stamp(e.timestamp, ns)
        return e

    def _object(self, obj: Mapping[str, Any], ns: int, held: bool) -> SceneEntity:
        assert self.drawing is not None
        rec = dict(obj)
        if held:  # in front of the robot, in its frame
            rec.update(x=self.drawing.robot_radius(self.config) + self.drawing.radius(rec),
                       y=0.0, angle=0.0)
        e = self._entity(f"object/{rec.get('id')}", ROBOT_FRAME if held else WORLD_FRAME, ns)
        pts = np.asarray(self.drawing.outline(rec), dtype=float)
        color = self.drawing.color(rec)
        ring = (pts[:-1] * self.scale).tolist()
        if _convex(ring):  # filled: the outline's points once, a triangle fan over them
            tri = e.triangles.add(color=_color(color))
            tri.pose.orientation.w = 1.0
            add = tri.points.add
            for x, y in ring:
                add(x=x, y=y)
            tri.indices.extend(_fan(len(ring)))
        else:
            e.lines.append(self._line(pts, color, OBJECT_LINE))
        add_pair = e.metadata.add  # in place (extend would copy each pair once more)
        lengths, scale = self.lengths, self.scale
        for k, v in rec.items():
            if k in lengths and isinstance(v, int | float) and not isinstance(v, bool):
                add_pair(key=str(k), value=f"{float(v) * scale:.15g}")
            else:
                add_pair(key=str(k), value=str(v))
        if held:
            add_pair(key="held", value="true")
        return e

    def _scene(self, ns: int) -> bytes:
        """The whole scene at run-clock time ``ns``: a delete-all, then the arena, the robot,
        every object lying in the arena and the held one (a complete message: see the module
        docstring).

        Every message re-sends every entity, most of them unchanged, so each entity is
        serialized once without its timestamp (:meth:`_body`) and the message is put together
        from those bytes: a message is the concatenation of its fields, and an entity's
        timestamp is its field 1, so ``timestamp field + body`` is the entity as protobuf itself
        serializes it (tests/test_foxglove.py checks that the messages re-serialize to the same
        bytes)."""
        assert self._arena is not None and self._robot is not None
        stamp = Timestamp()
        _stamp(stamp, ns)
        ts = _field(1, stamp.SerializeToString())
        dele = SceneEntityDeletion(type=SceneEntityDeletion.ALL)
        _stamp(dele.timestamp, ns)
        parts = [_field(1, dele.SerializeToString()), _field(2, ts + self._arena),
                 _field(2, ts + self._robot)]
        for o in self._in_arena.values():
            parts.append(_field(2, ts + self._drawn_object(o, False)))
        if self._held is not None:
            parts.append(_field(2, ts + self._drawn_object(self._held, True)))
        return b"".join(parts)

    def _drawn_object(self, obj: JSONDict, held: bool) -> bytes:
        """The entity body (:meth:`_body`) of a lying or held object, built once per record."""
        key = (obj.get("id"), held)
        rec = tuple(obj.items())
        hit = self._objects.get(key)
        if hit is not None and hit[0] == rec:
            return hit[1]
        if len(self._objects) >= 4096:
            self._objects.clear()
        body = _body(self._object(obj, 0, held))
        self._objects[key] = (rec, body)
        return body

    def episode_start(self, layout: JSONDict, t: float, ns: int) -> list[Message]:
        """The scene of an episode-start ``layout`` (``ns``: its run-clock time)."""
        if self.drawing is None:
            return []
        d, cfg = self.drawing, self.config
        strips = d.scenery(cfg, layout)
        key = tuple((np.asarray(st.points, dtype=float).tobytes(), tuple(st.color), st.radius)
                    for st in strips)
        cached = self._arenas.get(key)
        if cached is None:  # built once per distinct scenery (foraging: one arena per config)
            arena = self._entity("arena", WORLD_FRAME, 0)
            for st in strips:
                arena.lines.append(self._line(st.points, st.color, 2 * st.radius * self.scale))
            if len(self._arenas) >= 64:
                self._arenas.clear()
            cached = self._arenas[key] = _body(arena)
        self._arena = cached
        if self._robot is None:  # the same every episode: built once
            robot = self._entity("robot", ROBOT_FRAME, 0)
            for strip in [*d.robot(cfg), *d.sensors(cfg)]:
                robot.lines.append(self._line(strip.points, strip.color,
                                              2 * strip.radius * self.scale))
            self._robot = _body(robot)
        self._in_arena = {}
        for o in layout.get("objects") or []:
            if isinstance(o, Mapping) and "id" in o:
                self._in_arena[o["id"]] = dict(o)
        held = layout.get("held")
        self._held = dict(held) if isinstance(held, Mapping) else None
        return [(TOPIC_SCENE, t, self._scene(ns))]

    def _events(self, events: list[JSONDict], t: float, ns: int) -> list[Message]:
        if self.drawing is None or self._arena is None or not events:
            return []
        moved = False
        for ev in events:
            obj = ev.get("object")
            if not isinstance(obj, Mapping) or "id" not in obj:
                continue
            oid, kind = obj["id"], ev.get("kind")
            if kind == "picked":
                self._in_arena.pop(oid, None)
                self._held = dict(obj)
                moved = True
            elif kind == "dropped" or oid in self._in_arena:
                if self._held is not None and self._held.get("id") == oid:
                    self._held = None
                self._in_arena[oid] = dict(obj)
                moved = True
        return [(TOPIC_SCENE, t, self._scene(ns))] if moved else []

    # ------------------------------------------------------------------ a step
    def step(self, trajectory: JSONDict | None, experience: JSONDict,
             clock: RunClock) -> tuple[list[Message], list[Message]]:
        """Messages of one step: (before the experience, after it), on the run ``clock``.

        Before: the transforms of the step's trajectory samples, and the scene update of its
        events (at the last sample); after: the action's log line (at ``t_end``).
        """
        before: list[Message] = []
        s = self.scale
        if trajectory is not None and trajectory["t"]:
            ts, xs, ys, th = (trajectory[k] for k in ("t", "x", "y", "theta"))
            tfs = FrameTransforms()
            add = tfs.transforms.add
            base = clock.base
            ns = clock.ns
            ns(ts[-1])  # the clock's end; the samples' stamps below are what ns(t) gives
            sin, cos = math.sin, math.cos
            for t, x, y, a in zip(ts, xs, ys, th, strict=True):
                tf = add()  # fields set as attributes: faster than keyword arguments
                tf.parent_frame_id, tf.child_frame_id = WORLD_FRAME, ROBOT_FRAME
                # each sub-message fetched once (every attribute access builds a wrapper)
                stamp, move, turn = tf.timestamp, tf.translation, tf.rotation
                stamp.seconds, stamp.nanos = divmod(max(0, round((base + t) * 1e9)),
                                                    1_000_000_000)
                move.x = x * s
                move.y = y * s
                turn.z = sin(a / 2.0)
                turn.w = cos(a / 2.0)
            before.append((TOPIC_TF, ts[0], tfs.SerializeToString()))
            before += self._events(trajectory.get("events") or [], ts[-1], ns(ts[-1]))
        e = experience
        ok = e["outcome"] == "success"
        line = self._log_line  # one message, cleared and refilled: cheaper than a new one
        line.Clear()
        line.level = PbLog.INFO if ok else PbLog.WARNING
        line.name = LOG_NAME
        line.message = step_line(e)
        _stamp(line.timestamp, clock.ns(e["t_end"]))
        return before, [(TOPIC_LOG, e["t_end"], line.SerializeToString())]

    def episode_end(self, data: JSONDict, ns: int) -> list[Message]:
        """The log line of an episode end event."""
        line = PbLog(level=PbLog.INFO, name=LOG_NAME, message=end_line(data))
        _stamp(line.timestamp, ns)
        return [(TOPIC_LOG, data["t"], line.SerializeToString())]


def step_line(e: Mapping[str, Any]) -> str:
    """``episode E step S: ACTION -> OUTCOME (degree D, reward R)`` of an experience record."""
    return (f"episode {e['episode']} step {e['step']}: {e['action']} -> {e['outcome']} "
            f"(degree {e['degree']:g}, reward {e['reward']:g})")


def end_line(d: Mapping[str, Any]) -> str:
    """``episode E end: return R, length N`` of an episode end record."""
    return f"episode {d['episode']} end: return {d.get('return', 0.0):g}, length {d.get('length', 0)}"


def read_foxglove(path: Path | str) -> tuple[dict[str, list[Any]], list[str]]:
    """Every intact Foxglove message of a log, decoded, by topic; and what could not be read.

    Walks the file as the afford reader does (:class:`~afford.logs.mcapfile.McapFile`: through
    its index, or record by record for a killed run's unfinished file, around damaged chunks),
    so what salvage reads of the JSON channels, this reads of the Foxglove ones. A channel whose
    schema is not the expected protobuf one, or a message that does not decode, is a problem.
    """
    from google.protobuf.message import DecodeError

    from afford.logs.mcapfile import McapFile

    out: dict[str, list[Any]] = {t: [] for t in FOXGLOVE_TOPICS}
    problems: list[str] = []
    with open(path, "rb") as f:
        m = McapFile(f, f.seek(0, 2))
        m.open()
        for msgs in m.messages():
            for cid, data in msgs:
                c = m.channels.get(cid)
                if c is None or c.topic not in MESSAGES:
                    continue
                s = m.schemas.get(c.schema_id)
                if s is None or s.name != FOXGLOVE_SCHEMAS[c.topic] or c.encoding != "protobuf":
                    problems.append(f"{c.topic}: schema {s.name if s else None!r} / encoding "
                                    f"{c.encoding!r}, expected {FOXGLOVE_SCHEMAS[c.topic]!r} / "
                                    f"'protobuf'")
                    continue
                try:
                    out[c.topic].append(MESSAGES[c.topic].FromString(data))
                except DecodeError as e:
                    problems.append(f"{c.topic} message {len(out[c.topic])}: {e}")
        problems += [f"{d.what} damaged: {d.reason}" for d in m.damage]
        if m.truncated:
            problems.append("truncated (file not finished)")
    return out, problems


def for_world(world_cfg: Any) -> FoxgloveChannels:
    """The Foxglove channels of a validated world config (its kind's drawing, if any)."""
    from afford.worlds import kind_of

    return FoxgloveChannels(kind_of(world_cfg).drawing, world_cfg)


__all__ = ["FOXGLOVE_SCHEMAS", "FOXGLOVE_TOPICS", "MESSAGES", "ROBOT_FRAME", "TOPIC_LOG",
           "TOPIC_SCENE", "TOPIC_TF", "WORLD_FRAME", "FoxgloveChannels",
           "RunClock", "end_line", "for_world", "read_foxglove", "schema_data", "step_line"]
