"""What replay reads: a run folder's log, its world, state space and learning curve.

:func:`load_run` reads ``RUN/experiences.mcap`` (or a bare log file) and, next to it, the
optional ``state_space.json`` and ``learning_curve.csv`` of a train-policy run;
:func:`open_run` does the same but leaves the log open for streaming (what ``afford replay``
uses, so that its memory does not grow with the log). Logs are read with the ``salvage``
policy: a truncated or damaged log replays what is intact, with warnings that say exactly
what was skipped; a file that is not an afford log is a one-line error. The world is
looked up in the registry (:func:`afford.worlds.get_kind`) under the name in the log's ``afford``
metadata record (key ``world``; logs written before worlds had names are ``foraging``), and the
``world`` section of the resolved config the run logged is validated with the world's own config
model, so every value the recording needs (arena, robot, camera) comes with the model's defaults.
Keys of old logs that the model no longer has (moved elsewhere by a refactor) are dropped first;
a section that still does not validate is replaced by the model's defaults, with a warning.

Also here: the output path (:func:`default_out`) and the ``--episodes`` option
(:func:`parse_episodes`).
"""

from __future__ import annotations

import bisect
import csv
import json
import re
import warnings
from collections.abc import Iterable, Iterator
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afford.errors import AffordError, ConfigError
from afford.logs import Log, LogReader, open_log, read_log, resolve_log_path
from afford.types import JSONDict
from afford.worlds.drawing import Drawing


@dataclass(frozen=True)
class ReplayWorld:
    """The world of a run, as replay needs it: validated config, drawing and skill order."""

    name: str
    config: Any  # the world kind's config model, validated
    drawing: Drawing | None
    skills: tuple[str, ...]


@dataclass
class RunInputs:
    """Everything replay reads from a run folder."""

    log: Log
    run_dir: Path
    world: ReplayWorld
    config: JSONDict = field(default_factory=dict)  # the resolved config, as logged
    state_space: JSONDict | None = None
    curve: list[dict[str, float]] = field(default_factory=list)
    reader: LogReader | None = None  # open_run: the log to stream (``log`` holds metadata only)


def world_section(config: JSONDict | None) -> JSONDict:
    """The ``world`` section of a resolved run config (very old logs: the config itself)."""
    cfg = config if isinstance(config, dict) else {}
    w = cfg.get("world")
    return w if isinstance(w, dict) else cfg


def validate_world(model: Any, data: JSONDict, source: str) -> Any:
    """``data`` validated with ``model`` (unknown top-level keys dropped; defaults on failure)."""
    from afford.config import validate

    fields = getattr(model, "model_fields", None)
    known = {k: v for k, v in data.items() if fields is None or k in fields}
    try:
        return validate(model, known, source)
    except ConfigError as e:
        warnings.warn(f"{e}; drawing the world with the config's defaults", stacklevel=2)
        return model()


def resolve_world(log: Log, config: JSONDict | None = None) -> ReplayWorld:
    """The registered world kind of ``log`` with its validated config."""
    from afford.worlds import get_kind

    kind = get_kind(log.world)
    cfg = validate_world(kind.config, world_section(config if config is not None else log.config),
                         f"{log.path}: world config")
    return ReplayWorld(name=kind.name, config=cfg, drawing=kind.drawing,
                       skills=tuple(kind.skills))


def load_run(run: Path | str) -> RunInputs:
    """Read a run folder (or a bare log) and its train-policy outputs, if any."""
    log_path = resolve_log_path(run)
    return _inputs(read_log(log_path, policy="salvage"), log_path)


def open_run(run: Path | str) -> RunInputs:
    """:func:`load_run` with the log left open: ``reader`` streams its records (close it)."""
    log_path = resolve_log_path(run)
    reader = open_log(log_path, policy="salvage")
    try:
        inp = _inputs(Log(path=reader.path, metadata=reader.metadata), log_path)
    except BaseException:
        reader.close()
        raise
    inp.reader = reader
    return inp


def _inputs(log: Log, log_path: Path) -> RunInputs:
    run_dir = log_path.parent
    cfg = log.config or {}
    ss: JSONDict | None = None
    ss_path = run_dir / "state_space.json"
    if ss_path.exists():
        try:
            ss = json.loads(ss_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise AffordError(f"{ss_path}: not valid JSON ({e})") from None
        if not isinstance(ss, dict):
            raise AffordError(f"{ss_path}: expected a JSON object")
    curve: list[dict[str, float]] = []
    lc_path = run_dir / "learning_curve.csv"
    if lc_path.exists():
        with open(lc_path, newline="") as f:
            for row in csv.DictReader(f):
                try:
                    curve.append({k: float(v) for k, v in row.items() if v not in (None, "")})
                except (ValueError, TypeError):
                    raise AffordError(f"{lc_path}: non-numeric value in row {row}") from None
    return RunInputs(log=log, run_dir=run_dir, world=resolve_world(log, cfg), config=cfg,
                     state_space=ss, curve=curve)


def default_out(run: Path | str) -> Path:
    """``RUN/replay.rrd`` for a run folder; ``NAME.rrd`` next to a bare log."""
    p = Path(run)
    if p.is_dir():
        return p / "replay.rrd"
    return p.with_name("replay.rrd") if p.name == "experiences.mcap" else p.with_suffix(".rrd")


#: Longest ``--episodes`` spec (characters) and largest episode number it may name.
MAX_EPISODES_SPEC = 1000
MAX_EPISODE = 10**12


class EpisodeSet(AbstractSet[int]):
    """Episode numbers as sorted, disjoint, closed intervals. Membership is a binary search,
    and a range costs two numbers however long it is (``0-200000000`` is not materialised)."""

    __slots__ = ("_hi", "_lo")

    def __init__(self, intervals: Iterable[tuple[int, int]]) -> None:
        lo: list[int] = []
        hi: list[int] = []
        for a, b in sorted(intervals):
            if lo and a <= hi[-1] + 1:
                hi[-1] = max(hi[-1], b)
            else:
                lo.append(a)
                hi.append(b)
        self._lo, self._hi = lo, hi

    @property
    def intervals(self) -> list[tuple[int, int]]:
        return list(zip(self._lo, self._hi, strict=True))

    def __contains__(self, k: object) -> bool:
        if not isinstance(k, int):
            return False
        i = bisect.bisect_right(self._lo, k) - 1
        return i >= 0 and k <= self._hi[i]

    def __len__(self) -> int:
        return sum(b - a + 1 for a, b in self.intervals)

    def __iter__(self) -> Iterator[int]:
        for a, b in self.intervals:
            yield from range(a, b + 1)

    def __repr__(self) -> str:
        return "EpisodeSet(" + ",".join(f"{a}" if a == b else f"{a}-{b}"
                                        for a, b in self.intervals) + ")"


def parse_episodes(spec: str | None) -> EpisodeSet | None:
    """``'0-4,7'`` -> the episodes {0, 1, 2, 3, 4, 7} (an :class:`EpisodeSet`); None/empty ->
    None (all episodes). At most :data:`MAX_EPISODES_SPEC` characters, numbers up to
    :data:`MAX_EPISODE`."""
    if spec is None or not spec.strip():
        return None
    shown = spec if len(spec) <= 40 else spec[:40] + "..."
    if len(spec) > MAX_EPISODES_SPEC:
        raise AffordError(f"--episodes: expected at most {MAX_EPISODES_SPEC} characters, got "
                          f"{len(spec)} ({shown!r})")
    intervals: list[tuple[int, int]] = []
    for part in spec.split(","):
        m = re.fullmatch(r"\s*([0-9]+)\s*(?:-\s*([0-9]+)\s*)?", part)
        if m is None:
            raise AffordError(f"--episodes: expected a list of episode numbers and ranges like "
                              f"'0-4,7', got {shown!r}")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) is not None else lo
        if hi < lo:
            raise AffordError(f"--episodes: expected ranges low-high with low <= high, got "
                              f"{part.strip()!r} in {shown!r}")
        if hi > MAX_EPISODE:
            raise AffordError(f"--episodes: expected episode numbers up to {MAX_EPISODE}, got "
                              f"{hi} in {shown!r}")
        intervals.append((lo, hi))
    return EpisodeSet(intervals)
