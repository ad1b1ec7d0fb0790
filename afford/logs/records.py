"""The log's channels and JSON schemas (from :mod:`afford.logs.models`), and the typed checks
every record passes.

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
from collections.abc import Callable, Sequence
from typing import Any

from afford.logs.models import EpisodeRecord, ExperienceRecord, TrajectoryRecord, json_schema
from afford.logs.strictjson import (
    MAX_INT,
    MAX_MAGNITUDE,
    RecordError,
    check_plain,
    got,
)
from afford.logs.strictjson import dumps as dumps
from afford.logs.strictjson import dumps_plain as dumps_plain
from afford.logs.strictjson import loads as loads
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

#: The channels' schema names and JSON schemas, generated from the record models
#: (:mod:`afford.logs.models`: keys, types and the bounds the checks below enforce).
SCHEMAS: dict[str, tuple[str, JSONDict]] = {
    TOPIC_EXPERIENCE: (f"afford.Experience.v{SCHEMA_VERSION}", json_schema(ExperienceRecord)),
    TOPIC_TRAJECTORY: (f"afford.Trajectory.v{SCHEMA_VERSION}", json_schema(TrajectoryRecord)),
    TOPIC_EPISODE: (f"afford.Episode.v{SCHEMA_VERSION}", json_schema(EpisodeRecord)),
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
