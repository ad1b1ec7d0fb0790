"""The log's channels and JSON schemas, and the typed checks every record passes.

The same checks run in the writer (before a record is written) and in the reader (before a
record is used), so a log holds only what a reader accepts:

- strict JSON: no ``NaN`` / ``Infinity`` (``json.dumps(allow_nan=False)``; the reader rejects
  those tokens); every number anywhere in a record is finite and within +-1e15 (|int| < 2**63);
- exactly the keys of the schema (missing or unknown keys are errors);
- booleans are JSON booleans, integers are integers (not booleans, not 3.0), enums are known
  (``outcome``, ``event``, and ``action`` against the world's skills);
- a snapshot is checked by the world's own decoder (``WorldKind.snapshot_from_dict``).

A problem is a :class:`RecordError` with the key path, e.g. ``key 'src.holding': expected a
boolean, got 'false'``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from json.encoder import c_make_encoder, encode_basestring_ascii  # type: ignore[attr-defined]
from typing import Any

from afford.types import Experience, JSONDict

SCHEMA_VERSION = "1"
PROFILE = "afford"
TOPIC_EXPERIENCE = "/afford/experience"
TOPIC_TRAJECTORY = "/afford/trajectory"
TOPIC_EPISODE = "/afford/episode"
TOPICS = (TOPIC_EXPERIENCE, TOPIC_TRAJECTORY, TOPIC_EPISODE)
#: What a record of each topic is called in messages ("experience 250: ...").
NOUNS = {TOPIC_EXPERIENCE: "experience", TOPIC_TRAJECTORY: "trajectory",
         TOPIC_EPISODE: "episode event"}
PLURALS = {TOPIC_EXPERIENCE: "experiences", TOPIC_TRAJECTORY: "trajectories",
           TOPIC_EPISODE: "episode events"}
MAX_MAGNITUDE = 1e15
MAX_INT = 2**63

_NUM = {"type": "number"}
#: Placeholder for a world's snapshot schema (``WorldKind.snapshot_schema``).
_SNAPSHOT: JSONDict = {"type": "object"}
_EVENT = {"type": "object", "required": ["kind", "object"],
          "properties": {"kind": {"type": "string"}, "object": {"type": "object"}}}
SCHEMAS: dict[str, tuple[str, JSONDict]] = {
    TOPIC_EXPERIENCE: (f"afford.Experience.v{SCHEMA_VERSION}", {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "afford experience: one execution of one action",
        "type": "object",
        "required": ["episode", "step", "action", "outcome", "degree", "reward", "src", "dest",
                     "t_start", "t_end", "terminated", "truncated"],
        "properties": {
            "episode": {"type": "integer"}, "step": {"type": "integer"},
            "action": {"type": "string"},
            "outcome": {"type": "string", "enum": ["success", "failure"]},
            "degree": _NUM, "reward": _NUM, "src": _SNAPSHOT, "dest": _SNAPSHOT,
            "t_start": _NUM, "t_end": _NUM, "terminated": {"type": "boolean"},
            "truncated": {"type": "boolean"},
            "src_state": {"type": ["string", "null"]}, "dest_state": {"type": ["string", "null"]},
        },
    }),
    TOPIC_TRAJECTORY: (f"afford.Trajectory.v{SCHEMA_VERSION}", {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "afford trajectory: robot pose during one action at the control rate",
        "type": "object",
        "required": ["episode", "step", "action", "t", "x", "y", "theta"],
        "properties": {"episode": {"type": "integer"}, "step": {"type": "integer"},
                       "action": {"type": "string"},
                       "t": {"type": "array", "items": _NUM}, "x": {"type": "array", "items": _NUM},
                       "y": {"type": "array", "items": _NUM},
                       "theta": {"type": "array", "items": _NUM},
                       "events": {"type": "array", "items": _EVENT}},
    }),
    TOPIC_EPISODE: (f"afford.Episode.v{SCHEMA_VERSION}", {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "afford episode event: start (layout) or end (return, length)",
        "type": "object",
        "required": ["episode", "event", "t"],
        "properties": {"episode": {"type": "integer"},
                       "event": {"type": "string", "enum": ["start", "end"]}, "t": _NUM,
                       "seed": {"type": "integer"}, "layout": {"type": "object"},
                       "return": _NUM, "discounted_return": _NUM, "length": {"type": "integer"},
                       "evaluation": {"type": "boolean"}},
    }),
}
KNOWN_SCHEMAS = {name: topic for topic, (name, _) in SCHEMAS.items()}


def schemas_for(snapshot_schema: JSONDict | None = None,
                skills: tuple[str, ...] | None = None) -> dict[str, tuple[str, JSONDict]]:
    """The channel schemas with a world's snapshot schema and skill names filled in."""
    out = json.loads(json.dumps(SCHEMAS))
    exp = out[TOPIC_EXPERIENCE][1]["properties"]
    if snapshot_schema is not None:
        exp["src"] = exp["dest"] = snapshot_schema
    if skills is not None:
        exp["action"] = {"type": "string", "enum": list(skills)}
    return {k: (v[0], v[1]) for k, v in out.items()}


class RecordError(ValueError):
    """One record breaks its schema: ``key`` (a path like ``src.pose.x``) and the problem."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(f"key '{key}': {problem}" if key else problem)
        self.key = key
        self.problem = problem


def got(v: Any) -> str:
    """A value as it appears in a message: JSON spelling, strings quoted, short."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, dict):
        return "an object"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, float) and not math.isfinite(v):
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


# ----------------------------------------------------------------------------- strict JSON
def _no_constant(token: str) -> Any:
    raise RecordError("", f"not strict JSON: {token} is not a number")


def loads(data: bytes) -> Any:
    """Parse a payload as strict JSON (``NaN`` / ``Infinity`` are errors)."""
    try:
        return json.loads(data, parse_constant=_no_constant)
    except RecordError:
        raise
    except RecursionError:
        raise RecordError("", "not valid JSON: nested too deeply") from None
    except (ValueError, TypeError) as e:  # JSONDecodeError, UnicodeDecodeError
        raise RecordError("", f"not valid JSON ({str(e)[:80]})") from None


def _not_json(o: Any) -> Any:
    raise TypeError(f"Object of type {type(o).__name__} is not JSON serializable")


class _Encoder:
    """``json.dumps(d, separators=(",", ":"), allow_nan=False)`` of a dict, by the same C
    encoder ``json.dumps`` builds for every call, built once: it remembers encoded keys, and a
    record's keys repeat. Rebuilt every 4096 records so that the key memo stays small. No
    circular-reference markers: records are trees (a cycle is a ``RecursionError``)."""

    def __init__(self) -> None:
        self._c: Any = None
        self._uses = 0

    def __call__(self, data: dict) -> bytes:
        if self._uses % 4096 == 0:
            self._c = c_make_encoder(None, _not_json, encode_basestring_ascii, None, ":", ",",
                                     False, False, False)
        self._uses += 1
        return "".join(self._c(data, 0)).encode()


_encode = _Encoder() if c_make_encoder is not None else None


def dumps(data: Any) -> bytes:
    """Strict, compact JSON (raises ``ValueError`` on NaN / Infinity)."""
    if _encode is not None and type(data) is dict:
        return _encode(data)
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode()


#: What a number outside +-1e15 (a float) or +-2**63 (an int) looks like in Python's JSON: a
#: float from 1e16 on is spelled with an exponent ("1e+16"), one in [1e15, 1e16) and an int
#: from 1e15 on with 16 or more digits in a row (found as 16 zeros once every digit is a zero;
#: faster than a regular expression).
_ZERO_DIGITS = bytes.maketrans(b"123456789", b"000000000")
_SIXTEEN_DIGITS = b"0" * 16


def _maybe_big(text: bytes) -> bool:
    """Whether ``text`` (Python's JSON) could hold a number outside the log's range."""
    return b"e+" in text or b"E+" in text or _SIXTEEN_DIGITS in text.translate(_ZERO_DIGITS)


def dumps_plain(v: Any, key: str) -> bytes:
    """``dumps(v)`` of a record a world's own type wrote (a snapshot's ``to_dict``: string keys,
    JSON types), with :func:`check_plain`'s verdict on its numbers: JSON encoding rejects NaN,
    Infinity and non-JSON types, and a number out of range only where :func:`_maybe_big` says
    so; either way the full walk names the first bad key."""
    try:
        out = dumps(v)
    except (ValueError, TypeError, RecursionError):
        out = b""
    if not out or _maybe_big(out):
        check_plain(v, key)
        if not out:  # check_plain found nothing: a value only JSON rejects (a cycle, ...)
            raise RecordError(key, "not encodable as JSON")
    return out


def check_plain(v: Any, key: str) -> None:
    """Every number in ``v`` (nested) finite and in range; only JSON types.

    The writer calls this on every snapshot: a first walk without key paths accepts the usual,
    valid value; only a value it rejects is walked again to name the first bad key."""
    if not _is_plain(v):
        _raise_first_problem(v, key)


def _is_plain(v: Any) -> bool:
    stack = [v]
    while stack:
        x = stack.pop()
        if isinstance(x, bool) or x is None or isinstance(x, str):
            continue
        if isinstance(x, float):
            if not -MAX_MAGNITUDE <= x <= MAX_MAGNITUDE:
                return False
        elif isinstance(x, int):
            if not -MAX_INT < x < MAX_INT:
                return False
        elif isinstance(x, dict):
            if not all(isinstance(kk, str) for kk in x):
                return False
            stack.extend(x.values())
        elif isinstance(x, list | tuple):
            stack.extend(x)
        else:
            return False
    return True


def _raise_first_problem(v: Any, key: str) -> None:
    stack: list[tuple[Any, str]] = [(v, key)]
    while stack:
        x, k = stack.pop()
        if isinstance(x, bool) or x is None or isinstance(x, str):
            continue
        if isinstance(x, float):
            if not -MAX_MAGNITUDE <= x <= MAX_MAGNITUDE:
                raise RecordError(k, f"expected a finite number within +-1e15, got {got(x)}")
        elif isinstance(x, int):
            if not -MAX_INT < x < MAX_INT:
                raise RecordError(k, f"expected an integer within +-2**63, got {got(x)}")
        elif isinstance(x, dict):
            for kk, vv in reversed(x.items()):  # reversed: the first problem is reported
                if not isinstance(kk, str):
                    raise RecordError(k, f"object key {got(kk)} is not a string")
                stack.append((vv, f"{k}.{kk}" if k else kk))
        elif isinstance(x, list | tuple):
            stack.extend((x[i], f"{k}[{i}]") for i in range(len(x) - 1, -1, -1))
        else:
            raise RecordError(k, f"expected a JSON value, got {type(x).__name__}")


# ----------------------------------------------------------------------------- field checks
def _keys(d: Any, key: str, required: Sequence[str], optional: Sequence[str] = ()) -> dict:
    if not isinstance(d, dict):
        raise RecordError(key, f"expected an object, got {got(d)}")
    pre = f"{key}." if key else ""
    for k in required:
        if k not in d:
            raise RecordError(f"{pre}{k}", "missing")
    if len(d) > len(required):
        for k in d:
            if k not in required and k not in optional:
                allowed = ", ".join([*required, *optional])
                raise RecordError(f"{pre}{k}", f"unknown key (expected {allowed})")
    return d


def _num(d: dict, k: str, lo: float = -MAX_MAGNITUDE, hi: float = MAX_MAGNITUDE) -> float:
    v = d[k]
    if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
        full = (lo, hi) == (-MAX_MAGNITUDE, MAX_MAGNITUDE)
        rng = "within +-1e15" if full else f"in [{lo:g}, {hi:g}]"
        raise RecordError(k, f"expected a finite number {rng}, got {got(v)}")
    return float(v)


def _int(d: dict, k: str, lo: int = 0) -> int:
    v = d[k]
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v < MAX_INT:
        raise RecordError(k, f"expected an integer >= {lo}, got {got(v)}")
    return v


def _bool(d: dict, k: str) -> bool:
    v = d[k]
    if not isinstance(v, bool):
        raise RecordError(k, f"expected a boolean, got {got(v)}")
    return v


def _enum(d: dict, k: str, values: Sequence[str]) -> str:
    v = d[k]
    if not isinstance(v, str) or v not in values:
        raise RecordError(k, f"expected one of {', '.join(values)}, got {got(v)}")
    return v


def _str(d: dict, k: str, null: bool = False) -> str | None:
    v = d.get(k)
    if v is None and null:
        return None
    if not isinstance(v, str):
        raise RecordError(k, f"expected a string{' or null' if null else ''}, got {got(v)}")
    return v


def _numbers(d: dict, k: str) -> int:
    v = d[k]
    if type(v) is list and (not v or set(map(type, v)) <= _NUMBER_TYPES):
        total = sum(v)  # NaN if any is NaN
        if not v or (total == total and max(v) <= MAX_MAGNITUDE and min(v) >= -MAX_MAGNITUDE):
            return len(v)
    if not isinstance(v, list):
        raise RecordError(k, f"expected an array of numbers, got {got(v)}")
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, int | float) or \
                not -MAX_MAGNITUDE <= x <= MAX_MAGNITUDE:
            raise RecordError(f"{k}[{i}]", f"expected a finite number within +-1e15, got {got(x)}")
    raise RecordError(k, "expected an array of numbers")


_NUMBER_TYPES = frozenset((int, float))
_EXP_REQUIRED = tuple(SCHEMAS[TOPIC_EXPERIENCE][1]["required"])
_EXP_OPTIONAL = ("src_state", "dest_state")
_OUTCOMES = ("success", "failure")


def check_experience(d: Any, skills: Sequence[str] | None) -> dict:
    """The experience fields besides the snapshots (``src`` / ``dest`` must be objects)."""
    _keys(d, "", _EXP_REQUIRED, _EXP_OPTIONAL)
    _int(d, "episode")
    _int(d, "step")
    if skills is not None:
        _enum(d, "action", skills)
    else:
        _str(d, "action")
    _enum(d, "outcome", _OUTCOMES)
    _num(d, "degree", 0.0, 1.0)
    _num(d, "reward")
    _num(d, "t_start")
    _num(d, "t_end")
    _bool(d, "terminated")
    _bool(d, "truncated")
    _str(d, "src_state", null=True)
    _str(d, "dest_state", null=True)
    for k in ("src", "dest"):
        if not isinstance(d[k], dict):
            raise RecordError(k, f"expected an object, got {got(d[k])}")
    return d


def decode_experience(d: Any, skills: Sequence[str] | None,
                      snapshot: Callable[[JSONDict], Any]) -> Experience:
    """A checked experience with its snapshots decoded by the world's (strict) decoder."""
    check_experience(d, skills)
    snaps = []
    for k in ("src", "dest"):
        try:
            snaps.append(snapshot(d[k]))
        except RecordError as e:
            raise RecordError(f"{k}.{e.key}" if e.key else k, e.problem) from None
        except ValueError as e:
            text = str(e)
            if text.startswith("key '"):  # the world decoder's own "key 'x': problem"
                inner, _, problem = text[5:].partition("': ")
                raise RecordError(f"{k}.{inner}", problem) from None
            raise RecordError(k, f"not a valid snapshot ({text[:100]})") from None
        except Exception as e:  # a world's decoder: any failure is a bad record
            raise RecordError(k, f"not a valid snapshot ({type(e).__name__}: "
                                 f"{str(e)[:100]})") from None
    return Experience(
        episode=d["episode"], step=d["step"], action=d["action"], outcome=d["outcome"],
        degree=float(d["degree"]), reward=float(d["reward"]), src=snaps[0], dest=snaps[1],
        t_start=float(d["t_start"]), t_end=float(d["t_end"]), terminated=d["terminated"],
        truncated=d["truncated"], src_state=d.get("src_state"), dest_state=d.get("dest_state"))


_TRAJ_REQUIRED = tuple(SCHEMAS[TOPIC_TRAJECTORY][1]["required"])


def check_trajectory(d: Any, skills: Sequence[str] | None = None) -> dict:
    _keys(d, "", _TRAJ_REQUIRED, ("events",))
    _int(d, "episode")
    _int(d, "step")
    if skills is not None:
        _enum(d, "action", skills)
    else:
        _str(d, "action")
    n = _numbers(d, "t")
    for k in ("x", "y", "theta"):
        if _numbers(d, k) != n:
            raise RecordError(k, f"expected {n} values (as many as 't'), got {len(d[k])}")
    ev = d.get("events")
    if "events" in d:
        if not isinstance(ev, list):
            raise RecordError("events", f"expected an array, got {got(ev)}")
        for i, e in enumerate(ev):
            _keys(e, f"events[{i}]", ("kind", "object"))
            if not isinstance(e["kind"], str):
                raise RecordError(f"events[{i}].kind", f"expected a string, got {got(e['kind'])}")
            if not isinstance(e["object"], dict):
                raise RecordError(f"events[{i}].object",
                                  f"expected an object, got {got(e['object'])}")
            check_plain(e["object"], f"events[{i}].object")
    return d


_EPISODE_OPTIONAL = ("seed", "layout", "return", "discounted_return", "length", "evaluation")


def check_episode(d: Any) -> dict:
    _keys(d, "", ("episode", "event", "t"), _EPISODE_OPTIONAL)
    _int(d, "episode")
    _enum(d, "event", ("start", "end"))
    _num(d, "t")
    if "seed" in d:
        _int(d, "seed")
    if "layout" in d:
        if not isinstance(d["layout"], dict):
            raise RecordError("layout", f"expected an object, got {got(d['layout'])}")
        check_plain(d["layout"], "layout")
    for k in ("return", "discounted_return"):
        if k in d:
            _num(d, k)
    if "length" in d:
        _int(d, "length")
    if "evaluation" in d:
        _bool(d, "evaluation")
    return d
