"""Strict JSON for afford's log records: encoding, parsing, and the check of plain values.

- :func:`loads` parses strict JSON (``NaN`` / ``Infinity`` are errors);
- :func:`dumps` writes compact JSON, byte for byte what ``json.dumps(separators=(",", ":"),
  allow_nan=False)`` writes (for a dict through the same C encoder, built once);
- :func:`check_plain` checks that every number of a value is finite and in range and that it
  holds JSON types only; :func:`dumps_plain` encodes a value a world's own type wrote and gives
  check_plain's verdict on its numbers without walking it when it is valid.

A problem is a :class:`RecordError` naming the key path (:mod:`afford.logs.records` has the
channels' schemas and field checks).
"""

from __future__ import annotations

import json
import math
from json.encoder import c_make_encoder, encode_basestring_ascii  # type: ignore[attr-defined]
from typing import Any

MAX_MAGNITUDE = 1e15
MAX_INT = 2**63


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
