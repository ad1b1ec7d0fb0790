"""``afford check-world``: does a world keep the contract of :mod:`afford.worlds.base`?

Modelled on Gymnasium's ``check_env``: a few seeded rollouts of random skills, then one verdict
line per check, so that a world author learns what to fix before any stage runs
(docs/worlds.md, "Checking it"):

- ``declaration`` — the kind's skills are distinct names, its feature language has features,
  its object properties are a name -> tuple of values (or None for a number);
- ``determinism`` — two instances reset from the same seed, and one instance reset again, give
  the same snapshots and skill results, compared exactly (as JSON text);
- ``immutable snapshots`` — a snapshot refuses attribute assignment (a frozen dataclass) and its
  ``to_dict()`` is unchanged after the world ran on (no state shared with the world);
- ``round trip`` — ``snapshot_from_dict(to_dict(s)) == s``, through strict JSON;
- ``feature row`` — the language's ``row(s)`` has one value per base feature: booleans 0/1,
  categories a code of the feature or NaN, numbers finite or NaN;
- ``outcomes`` — every :class:`~afford.worlds.base.SkillResult` names the skill run,
  ``success``/``failure``, a degree in [0, 1], ``t_end >= t_start``, declared event kinds whose
  objects carry an ``id`` and declared property values (or null: not applicable), a world reward only where
  ``WorldKind.world_reward`` says so;
- ``schema`` — ``to_dict()``, ``layout()`` and ``held_object()`` are plain finite JSON, and every
  ``to_dict()`` conforms to ``WorldKind.snapshot_schema`` (the keywords ``type``, ``required``,
  ``properties``, ``items`` and ``enum``, which is what the logs' readers rely on; a schema that
  uses another keyword fails, so that nothing is silently left unchecked).

:func:`check_world` returns the verdicts; it never raises for a broken world (an exception in
the world is a failed verdict naming it).

(Size: over 420 lines, as one small function per check plus the JSON-schema subset they share
and the command's runner; each check reads on its own, and split up they would need the
rollout record in a module of its own.)
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.logs.strictjson import RecordError, check_plain, dumps, loads

CHECKS = ("declaration", "determinism", "immutable snapshots", "round trip", "feature row",
          "outcomes", "schema")
#: The JSON-schema keywords the ``schema`` check understands.
SCHEMA_KEYWORDS = frozenset({"type", "required", "properties", "items", "enum", "description",
                             "title"})
_TYPES: dict[str, Callable[[Any], bool]] = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list | tuple),
    "string": lambda v: isinstance(v, str),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}


@dataclass(frozen=True)
class Verdict:
    """The outcome of one check: its name, whether it passed, and what was found."""

    check: str
    passed: bool
    detail: str

    def line(self) -> str:
        return f"{'ok  ' if self.passed else 'FAIL'} {self.check}: {self.detail}"


@dataclass
class _Step:
    skill: str
    result: Any  # SkillResult
    snapshot: Any
    text: str  # to_dict() of the snapshot after the skill, as JSON text at capture time


@dataclass
class _Rollout:
    first: list[Any] = field(default_factory=list)  # first snapshot of each episode
    first_text: list[str] = field(default_factory=list)
    steps: list[list[_Step]] = field(default_factory=list)
    layouts: list[Any] = field(default_factory=list)
    held: list[Any] = field(default_factory=list)
    error: str | None = None

    def snapshots(self) -> list[Any]:
        out = list(self.first)
        for ep in self.steps:
            out += [s.snapshot for s in ep]
        return out

    def trace(self) -> list[str]:
        """Everything observed, as text, for an exact comparison."""
        out: list[str] = []
        for e, ep in enumerate(self.steps):
            out.append(f"episode {e} reset: {self.first_text[e]}")
            for i, s in enumerate(ep):
                out.append(f"episode {e} skill {i} ({s.skill}): {_result_text(s.result)} "
                           f"-> {s.text}")
        return out


def _text(d: Any) -> str:
    return json.dumps(d, sort_keys=True, default=repr)


def _result_text(r: Any) -> str:
    fields = ("skill", "outcome", "degree", "t_start", "t_end", "world_reward",
              "world_terminated", "world_truncated", "steps")
    d = {k: getattr(r, k, None) for k in fields}
    d["events"] = [e.to_dict() for e in getattr(r, "events", ())]
    d["trace"] = [list(row) for row in getattr(r, "trace", [])]
    return _text(d)


def _rollout(kind: Any, cfg: Any, seed: int, episodes: int, skills: int,
             world: Any = None) -> _Rollout:
    """``episodes`` episodes of at most ``skills`` random skills; skills drawn from their own
    generator, layouts from ``default_rng(seed + episode)``."""
    out = _Rollout()
    try:
        world = world if world is not None else kind.make(cfg)
        pick = np.random.default_rng(seed)
        for e in range(episodes):
            snap = world.reset(np.random.default_rng(seed + e), start_holding=False)
            out.first.append(snap)
            out.first_text.append(_text(snap.to_dict()))
            out.layouts.append(world.layout())
            ep: list[_Step] = []
            for _ in range(skills):
                skill = kind.skills[int(pick.integers(len(kind.skills)))]
                res = world.run_skill(skill)
                snap = world.snapshot()
                ep.append(_Step(skill, res, snap, _text(snap.to_dict())))
                out.held.append(world.held_object())
                if getattr(res, "world_terminated", False) or getattr(res, "world_truncated",
                                                                      False):
                    break
            out.steps.append(ep)
    except Exception as e:  # a broken world is a verdict, not a crash
        out.error = _exc(e)
    out.world = world  # type: ignore[attr-defined]
    return out


def _exc(e: BaseException) -> str:
    msg = " ".join(str(e).split()) or "(no message)"
    return f"raised {type(e).__name__}: {msg[:200]}"


# ------------------------------------------------------------------------------------ checks
def _declaration(kind: Any) -> str | None:
    skills = tuple(kind.skills)
    if not skills or not all(isinstance(s, str) and s for s in skills):
        return f"skills: expected a non-empty tuple of names, got {skills!r}"
    if len(set(skills)) != len(skills):
        return f"skills: expected distinct names, got {list(skills)}"
    if kind.language.base.dim == 0:
        return "language: declares no feature"
    for name, values in dict(kind.object_properties).items():
        if values is not None and not (isinstance(values, tuple)
                                       and all(isinstance(v, str) for v in values)):
            return (f"object_properties[{name!r}]: expected a tuple of names or None "
                    f"(a number), got {values!r}")
    if not all(isinstance(e, str) and e for e in kind.events):
        return f"events: expected event kind names, got {list(kind.events)}"
    return None


def _determinism(a: _Rollout, b: _Rollout, c: _Rollout) -> str | None:
    for other, what in ((b, "a second instance"), (c, "the first instance reset again")):
        ta, tb = a.trace(), other.trace()
        for x, y in zip(ta, tb, strict=False):
            if x != y:
                where = x.split(":", 1)[0]
                return f"{where} differs in {what} reset from the same seed"
        if len(ta) != len(tb):
            return f"{what} ran {len(tb)} steps, the first {len(ta)}, from the same seed"
    return None


def _immutable(r: _Rollout) -> str | None:
    for e, ep in enumerate(r.steps):
        for i, s in enumerate(ep):
            now = _text(s.snapshot.to_dict())
            if now != s.text:
                return (f"the snapshot after episode {e} skill {i} ({s.skill}) changed as the "
                        f"world ran on (it shares state with the world)")
    snap = r.snapshots()[0]
    try:
        snap.t = -1.0
    except Exception:  # frozen: as it must be
        return None
    return (f"{type(snap).__name__} accepts attribute assignment (snapshot.t = ...); "
            f"make it a frozen dataclass")


def _round_trip(kind: Any, r: _Rollout) -> str | None:
    for s in r.snapshots():
        d = s.to_dict()
        try:
            back = kind.snapshot_from_dict(loads(dumps(d)))
        except Exception as e:
            return f"snapshot_from_dict(to_dict(s)) {_exc(e)} for t={getattr(s, 't', '?')}"
        if back != s:
            return (f"snapshot_from_dict(to_dict(s)) != s for t={getattr(s, 't', '?')} "
                    f"(got {type(back).__name__})")
    return None


def _feature_row(kind: Any, r: _Rollout) -> str | None:
    feats = kind.language.base.features
    for s in r.snapshots():
        try:
            row = list(kind.language.row(s))
        except Exception as e:
            return f"row(snapshot) {_exc(e)}"
        if len(row) != len(feats):
            return f"row(snapshot) has {len(row)} values, the language declares {len(feats)}"
        for f, v in zip(feats, row, strict=True):
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                return f"feature {f.name!r}: expected a float, got {v!r}"
            v = float(v)
            if f.kind == "bool" and v not in (0.0, 1.0):
                return f"feature {f.name!r} (bool): expected 0 or 1, got {v!r}"
            if math.isinf(v):
                return f"feature {f.name!r}: expected a finite number or NaN, got {v!r}"
            if f.kind == "cat" and f.categories is not None and not math.isnan(v) \
                    and v not in range(len(f.categories)):
                return (f"feature {f.name!r} (cat): expected a code in 0..{len(f.categories) - 1}"
                        f" or NaN, got {v!r}")
    return None


def _event_object(kind: Any, obj: Any) -> str | None:
    if not isinstance(obj, Mapping) or "id" not in obj:
        return f"expected an object record with an 'id', got {obj!r}"
    for prop, allowed in dict(kind.object_properties).items():
        if prop not in obj:
            continue
        v = obj[prop]
        if v is None:  # the property does not apply to this object (a key has no state)
            continue
        if allowed is None:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                return f"property {prop!r}: expected a finite number, got {v!r}"
        elif v not in allowed:
            return f"property {prop!r}: expected one of {list(allowed)}, got {v!r}"
    return None


def _outcome(kind: Any, skill: str, r: Any) -> str | None:
    if getattr(r, "skill", None) != skill:
        return f"skill: expected {skill!r}, got {getattr(r, 'skill', None)!r}"
    if r.outcome not in ("success", "failure"):
        return f"outcome: expected 'success' or 'failure', got {r.outcome!r}"
    d = r.degree
    if isinstance(d, bool) or not isinstance(d, int | float) or not 0.0 <= d <= 1.0:
        return f"degree: expected a number in [0, 1], got {d!r}"
    if not (math.isfinite(r.t_start) and math.isfinite(r.t_end)) or r.t_end < r.t_start:
        return f"t_end: expected a finite time >= t_start ({r.t_start!r}), got {r.t_end!r}"
    for ev in r.events:
        if ev.kind not in kind.events:
            return f"event {ev.kind!r}: not one of the declared events {list(kind.events)}"
        bad = _event_object(kind, ev.object)
        if bad:
            return f"event {ev.kind!r}: {bad}"
    if r.world_reward != 0.0 and not kind.world_reward:
        return (f"world_reward: {r.world_reward!r}, but the kind declares world_reward=False "
                f"(a task could not use it)")
    if r.steps is not None and (isinstance(r.steps, bool) or not isinstance(r.steps, int)
                                or r.steps < 0):
        return f"steps: expected None or an int >= 0, got {r.steps!r}"
    for row in r.trace:
        if len(row) != 4 or not all(math.isfinite(float(x)) for x in row):
            return f"trace: expected rows (t, x, y, heading) of finite numbers, got {row!r}"
    return None


def _outcomes(kind: Any, r: _Rollout) -> str | None:
    for e, ep in enumerate(r.steps):
        for i, s in enumerate(ep):
            bad = _outcome(kind, s.skill, s.result)
            if bad:
                return f"episode {e} skill {i} ({s.skill}): {bad}"
    return None


def schema_problems(schema: Any, value: Any, key: str = "") -> str | None:
    """The first way ``value`` breaks ``schema`` (the keywords :data:`SCHEMA_KEYWORDS`), or None."""
    where = f"key '{key}': " if key else ""
    if not isinstance(schema, dict):
        return f"{where}schema: expected a mapping, got {schema!r}"
    unknown = sorted(set(schema) - SCHEMA_KEYWORDS)
    if unknown:
        return f"{where}schema keyword {unknown[0]!r} is not checked; use {sorted(SCHEMA_KEYWORDS)}"
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if any(t not in _TYPES for t in types):
            return f"{where}schema type {schema['type']!r}: expected one of {sorted(_TYPES)}"
        if not any(_TYPES[t](value) for t in types):
            return f"{where}expected {' or '.join(types)}, got {_short(value)}"
    if "enum" in schema and value not in schema["enum"]:
        return f"{where}expected one of {schema['enum']}, got {_short(value)}"
    if isinstance(value, dict):
        for k in schema.get("required", []):
            if k not in value:
                return f"{where}required key {k!r} is missing"
        for k, sub in dict(schema.get("properties", {})).items():
            if k in value:
                bad = schema_problems(sub, value[k], f"{key}.{k}" if key else k)
                if bad:
                    return bad
    if isinstance(value, list | tuple) and "items" in schema:
        for i, v in enumerate(value):
            bad = schema_problems(schema["items"], v, f"{key}.{i}" if key else str(i))
            if bad:
                return bad
    return None


def _short(v: Any) -> str:
    t = repr(v)
    return t if len(t) <= 60 else t[:57] + "..."


def _schema(kind: Any, r: _Rollout) -> str | None:
    for s in r.snapshots():
        d = s.to_dict()
        try:
            check_plain(d, "snapshot")
        except RecordError as e:
            return f"to_dict(): {e}"
        bad = schema_problems(kind.snapshot_schema, d)
        if bad:
            return f"to_dict() against snapshot_schema: {bad}"
    for lay in r.layouts:
        try:
            check_plain(lay, "layout")
        except RecordError as e:
            return f"layout(): {e}"
    for h in r.held:
        if h is not None:
            bad = _event_object(kind, h)
            if bad:
                return f"held_object(): {bad}"
    return None


def check_world(world: Any, config: Any = None, *, seed: int = 0, episodes: int = 3,
                skills: int = 20) -> list[Verdict]:
    """Check a world kind against the world contract; one :class:`Verdict` per check.

    ``world`` is a :class:`~afford.worlds.base.WorldKind`, a kind name, or a loaded world
    config (whose kind is then checked with it); ``config`` overrides the kind's default
    config. The checks run ``episodes`` episodes of at most ``skills`` random skills from
    ``seed``.
    """
    from afford.worlds import get_kind, kind_of

    if isinstance(world, str):
        kind = get_kind(world)
    elif hasattr(world, "make") and hasattr(world, "skills"):
        kind = world
    else:
        kind, config = kind_of(world), world
    cfg = config if config is not None else kind.config()
    n = f"{episodes} episodes of up to {skills} random skills from seed {seed}"
    out: list[Verdict] = []

    def verdict(check: str, problem: str | None, ok: str) -> None:
        out.append(Verdict(check, problem is None, ok if problem is None else problem))

    verdict("declaration", _declaration(kind),
            f"{len(kind.skills)} skills, {kind.language.base.dim} features, "
            f"{len(kind.events)} event kinds")
    a = _rollout(kind, cfg, seed, episodes, skills)
    if a.error is not None:
        where = f"episode {len(a.steps)}"
        for c in CHECKS[1:]:
            verdict(c, f"the world {a.error} ({where})", "")
        return out
    b = _rollout(kind, cfg, seed, episodes, skills)
    c = _rollout(kind, cfg, seed, episodes, skills, world=getattr(a, "world", None))
    steps = sum(len(ep) for ep in a.steps)
    problem = _determinism(a, b, c) if b.error is None and c.error is None \
        else f"a second rollout {b.error or c.error}"
    verdict("determinism", problem,
            f"{n}: identical in two instances and after a reset ({steps} skills)")
    checks: Sequence[tuple[str, Callable[[], str | None], str]] = (
        ("immutable snapshots", lambda: _immutable(a),
         "frozen, and unchanged as the world runs on"),
        ("round trip", lambda: _round_trip(kind, a),
         f"snapshot_from_dict(to_dict(s)) == s for {len(a.snapshots())} snapshots"),
        ("feature row", lambda: _feature_row(kind, a),
         f"{kind.language.base.dim} values per snapshot, each of its feature's kind"),
        ("outcomes", lambda: _outcomes(kind, a), f"{steps} skill results well-formed"),
        ("schema", lambda: _schema(kind, a),
         "snapshots match snapshot_schema; snapshots, layouts and held objects are plain JSON"),
    )
    for name, fn, ok in checks:
        try:
            problem = fn()
        except Exception as e:
            problem = f"the check {_exc(e)}"
        verdict(name, problem, ok)
    return out


def describe(verdicts: Sequence[Verdict]) -> str:
    """The verdicts, one line each."""
    return "\n".join(v.line() for v in verdicts)


def resolve_world(name: str) -> tuple[Any, Any]:
    """(kind, config) of ``afford check-world WORLD``: a world config file, a shipped world
    config (``world/minigrid-doorkey``) or a kind name (its default config)."""
    from pathlib import Path

    from afford.errors import ConfigError
    from afford.resources import config_path, is_shipped
    from afford.worlds import get_kind, kind_of, kinds, load_world_config

    path = Path(name)
    if path.is_file() or (not path.exists() and is_shipped(name)):
        cfg = load_world_config(path if path.is_file() else config_path(name))
        return kind_of(cfg), cfg
    if name in kinds():
        kind = get_kind(name)
        return kind, kind.config()
    raise ConfigError(f"WORLD: expected a world config file, a shipped world config such as "
                      f"'world/foraging', or a world kind {kinds()}, got {name!r}")


def run_check_world(name: str, *, seed: int = 0, episodes: int = 3, skills: int = 20,
                    echo: Callable[[str], Any] = print) -> int:
    """``afford check-world``: print one verdict per check; 0 if all passed, else 1."""
    kind, cfg = resolve_world(name)
    verdicts = check_world(kind, cfg, seed=seed, episodes=episodes, skills=skills)
    for v in verdicts:
        echo(v.line())
    failed = sum(not v.passed for v in verdicts)
    echo(f"world {kind.name!r}: " + (f"{failed} of {len(verdicts)} checks failed" if failed
                                     else f"all {len(verdicts)} checks passed"))
    return 1 if failed else 0


__all__ = ["CHECKS", "Verdict", "check_world", "describe", "resolve_world", "run_check_world",
           "schema_problems"]

