"""``afford learn-conditions``: experience logs -> ``conditions.yaml`` (and Figure 1).

Reads the logs (all of one world kind), learns every skill's outcome predictor and indicator
(:func:`afford.conditions.learn.learn_conditions`, eq. 3-4) and writes

- ``conditions.yaml``: the rules as text in the paper's notation and as structured data, train /
  held-out sizes and accuracies, the world kind, source logs with sha256, seed and GA settings;
- ``conditions_config.yaml``: the resolved GA config;
- with ``--convergence``: ``convergence.csv`` / ``convergence.png`` (Figure 1).

For another output name than ``conditions.yaml``, say ``c2.yaml``, the side files are named
after it (``c2_config.yaml``, ``c2_convergence.csv/png``), so two outputs in one folder never
share one (:func:`side_files`). The files are written to a temporary folder and moved into place
at the end, ``conditions.yaml`` last (:func:`afford.runs.staged_files`); an existing output is
replaced only with ``force`` (then its stale side files go too).

:func:`load_conditions` reads a ``conditions.yaml`` back for ``train-policy``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from afford.conditions.learn import (
    Conditions,
    ConditionsConfig,
    ConditionsFileError,
    condition_names,
    convergence_from_features,
    learn_conditions_from_features,
)
from afford.conditions.stream import SkillFeatures
from afford.config import dump_config, load_config, load_yaml
from afford.errors import AffordError, ConfigError, LogError
from afford.io import write_text, write_yaml
from afford.progress import progress_bar
from afford.types import Experience

HEADER = ("# afford learned outcome conditions (paper eq. 3-6). 'text' is the readable form;\n"
          "# 'rules' / 'default' are authoritative and are what afford reads back.")


def load_ga_config(path: Path | str) -> ConditionsConfig:
    """The learn-conditions settings (``configs/conditions.yaml``)."""
    return load_config(ConditionsConfig, path)


def save_conditions(conds: Conditions, path: Path | str) -> Path:
    """Write ``conditions.yaml`` atomically."""
    return write_yaml(path, conds.to_dict(), header=HEADER)


def load_conditions(path: Path | str) -> Conditions:
    """Read a conditions.yaml (``yaml.safe_load`` only) for the world kind it names."""
    from afford.worlds import get_kind

    p = Path(path)
    if not p.exists():
        raise ConditionsFileError(f"{p}: conditions file not found")
    if p.is_dir():
        q = p / "conditions.yaml"
        if not q.exists():
            raise ConditionsFileError(f"{p}: expected a conditions.yaml file or a run folder "
                                      f"holding one")
        p = q
    try:
        data = load_yaml(p)
    except ConfigError as e:
        raise ConditionsFileError(str(e)) from None
    world = data.get("world", "foraging") if isinstance(data, dict) else "foraging"
    try:
        kind = get_kind(str(world))
    except AffordError as e:
        raise ConditionsFileError(f"{p}: key 'world': {e}") from None
    return Conditions.from_dict(data, kind.skills, kind.language, str(p), world=kind.name)


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _write_convergence(rows: list[dict[str, Any]], csv_path: Path, png_path: Path) -> None:
    """convergence.csv, and Figure 1 drawn from it (:func:`afford.figures.convergence_figure`)."""
    from afford.figures import convergence_figure

    buf = io.StringIO()
    fields = ["condition", "n_train", "n_held_out", "error", "undetermined", "accuracy",
              "n_rules", "rules"]
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r[k] is None else r[k]) for k in fields})
    write_text(csv_path, buf.getvalue())
    convergence_figure(csv_path, png_path)


def conditions_table(conds: Conditions) -> Table:
    """A rich table of each condition's rules and accuracies."""

    def pct(v: float | None) -> str:
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f}%"

    t = Table(title="Learned outcome conditions (acc = correct / definite predictions)")
    t.add_column("condition", no_wrap=True)
    t.add_column("rules", overflow="fold")
    t.add_column("train n, acc", justify="right", no_wrap=True)
    t.add_column("held-out n, acc", justify="right", no_wrap=True)
    t.add_column("undet.", justify="right", no_wrap=True)
    for name, c in conds.conditions.items():
        t.add_row(name, "\n".join(c.rule_list.lines()), f"{c.train.n} {pct(c.train.accuracy)}",
                  f"{c.held_out.n} {pct(c.held_out.accuracy)}", pct(c.held_out.undetermined))
    return t


def read_experiences(logs: Sequence[Path], policy: str = "strict"
                     ) -> tuple[str, list[Experience], list[dict[str, Any]]]:
    """Experiences of every log (one world kind) and the source records of conditions.yaml.

    Holds every experience in memory; :func:`read_features` is what learning uses."""
    out: list[Experience] = []
    world, _, sources = _read(logs, policy, out.append)
    return world, out, sources


def read_features(logs: Sequence[Path], policy: str = "strict"
                  ) -> tuple[str, SkillFeatures, list[dict[str, Any]]]:
    """Stream every log (one world kind) into per-skill feature rows, keeping no experience
    (memory: the feature rows, about ``dim`` floats per experience), and the source records.

    ``policy`` is the log reader's: ``strict`` (any loss is an error) or ``salvage``."""
    features: list[SkillFeatures] = []

    def add(e: Experience) -> None:
        features[0].add(e)

    def start(kind: Any) -> None:
        features.append(SkillFeatures(kind.skills, kind.language))

    world, n, sources = _read(logs, policy, add, start)
    return world, features[0], sources


def _world_of(log: Any, path: Path, world: str | None, first: Path) -> Any:
    """The world kind of an open log; an error unless it is known and ``world`` (the first
    log's, None for the first log)."""
    from afford.worlds import get_kind

    if world is not None and log.world != world:
        raise AffordError(f"{path}: a log of world {log.world!r}, but {first} is "
                          f"of world {world!r}; expected logs of one world")
    try:
        return get_kind(log.world)
    except AffordError as e:
        raise LogError(f"{path}: {e}") from None


def check_logs(logs: Sequence[Path], salvage: bool = False) -> None:
    """One-line errors for logs that cannot be learned from, before any output is checked:
    each opens as an afford log (header, metadata, channels; ``salvage``: as ``--salvage``
    reads it), of a known world, all of one world. Reads no experience."""
    from afford.logs import TOPIC_EXPERIENCE, open_log, resolve_log_path

    if not logs:
        raise AffordError("learn-conditions: expected at least one experience log")
    world: str | None = None
    for lp in logs:
        path = resolve_log_path(lp)
        try:
            with open_log(path, policy="salvage" if salvage else "strict",
                          topics=(TOPIC_EXPERIENCE,)) as log:
                _world_of(log, path, world, logs[0])
                world = log.world
        except LogError as e:
            if getattr(e, "loss", False):
                raise LogError(f"{e}; learn from what is intact with --salvage") from None
            raise


def _read(logs: Sequence[Path], policy: str, add: Any, start: Any = None
          ) -> tuple[str, int, list[dict[str, Any]]]:
    from afford.logs import TOPIC_EXPERIENCE, open_log, resolve_log_path

    if not logs:
        raise AffordError("learn-conditions: expected at least one experience log")
    world: str | None = None
    total = 0
    sources: list[dict[str, Any]] = []
    paths = [resolve_log_path(lp) for lp in logs]
    digests: list[str] = []
    for path in paths:  # one log given twice would put copies of experiences in the held-out set
        digest = _sha256(path)
        if digest in digests:
            first = paths[digests.index(digest)]
            raise AffordError(f"{path}: the same log as {first} (equal sha256 {digest[:16]}...); "
                              f"expected each log once")
        digests.append(digest)
    for path, digest in zip(paths, digests, strict=True):
        n = 0
        try:
            with open_log(path, policy=policy, topics=(TOPIC_EXPERIENCE,)) as log:
                kind = _world_of(log, path, world, logs[0])
                if world is None and start is not None:
                    start(kind)
                world = log.world
                for e in log.experiences():
                    add(e)
                    n += 1
                problems = [f"{p}; {log.tally()}" for p in log.problems]
                truncated = bool(log.truncated)
        except LogError as e:
            if getattr(e, "loss", False):  # strict reading lost something salvage would read
                raise LogError(f"{e}; learn from what is intact with --salvage") from None
            raise
        src: dict[str, Any] = {"path": str(path), "sha256": digest, "experiences": n,
                               "truncated": truncated}
        if problems:
            src["skipped"] = problems
        sources.append(src)
        total += n
    if not total:
        raise AffordError(f"{logs[0]}: no experiences to learn from")
    assert world is not None
    return world, total, sources


def side_files(out: Path) -> tuple[Path, Path, Path]:
    """The files written beside ``out``: its resolved GA config and Figure 1's CSV and PNG
    (``conditions_config.yaml``, ``convergence.csv/png`` for ``conditions.yaml``; else
    ``STEM_config.yaml``, ``STEM_convergence.csv/png``)."""
    out = Path(out)
    conv = "convergence" if out.stem == "conditions" else f"{out.stem}_convergence"
    return (out.parent / f"{out.stem}_config.yaml", out.parent / f"{conv}.csv",
            out.parent / f"{conv}.png")


def check_out(out: Path, force: bool = False) -> None:
    """One-line error unless ``out`` and its side files may be written: creatable, and none of
    them there yet unless ``force`` (:func:`afford.runs.check_new_files`)."""
    from afford.runs import check_new_files

    check_new_files(Path(out), side_files(Path(out)), force=force)


def run_learn_conditions(config: ConditionsConfig, logs: list[Path], out: Path,
                         seed: int | None = None, convergence: bool = False,
                         console: Console | None = None, progress: bool = True,
                         salvage: bool = False, force: bool = False) -> Path:
    """``afford learn-conditions``: logs -> conditions.yaml (+ conditions_config.yaml,
    convergence.csv / convergence.png with ``convergence=True``).

    Logs are read strictly (any damage, truncation or invalid record is a one-line error)
    unless ``salvage``: then what is intact is learned from, and what was skipped is warned
    about and listed under the source's ``skipped`` in conditions.yaml."""
    from afford.worlds import get_kind

    if seed is not None:
        if seed < 0:
            raise AffordError(f"--seed: expected >= 0, got {seed}")
        config = config.model_copy(update={"seed": int(seed)})
    out = Path(out)
    check_logs(logs, salvage)  # the inputs first, then the outputs
    check_out(out, force)  # before the long part (checked again when the files move in)
    world, features, sources = read_features(logs, "salvage" if salvage else "strict")
    kind = get_kind(world)
    names = condition_names(kind.skills)
    out = Path(out)
    quiet = console is None or not progress
    prog = progress_bar("learn-conditions {task.description}", console or Console(), not quiet)
    with prog:
        bar = prog.add_task("conditions", total=len(names))
        conds = learn_conditions_from_features(
            features, config, np.random.default_rng(config.seed), world=kind.name,
            progress=lambda name: prog.update(bar, advance=1, description=name))
        conds.seed = config.seed
        conds.sources = sources
        rows = None
        if convergence:
            cbar = prog.add_task("convergence (Figure 1)", total=len(names))
            rows = convergence_from_features(features, config,
                                             np.random.default_rng(config.seed),
                                             progress=lambda name: prog.update(cbar, advance=1))
    _write_outputs(conds, config, rows, out, force, console)
    return out


def _write_outputs(conds: Conditions, config: ConditionsConfig, rows: Any, out: Path,
                   force: bool, console: Console | None) -> None:
    """conditions.yaml, its config and (``rows``) Figure 1, moved in together at the end."""
    from afford.runs import staged_files

    cfg_file, csv_file, png_file = side_files(out)
    with staged_files(out, (cfg_file, csv_file, png_file), force=force) as tmp:
        save_conditions(conds, tmp / out.name)
        write_yaml(tmp / cfg_file.name, dump_config(config),
                   header="# resolved config of afford learn-conditions")
        if rows is not None:
            _write_convergence(rows, tmp / csv_file.name, tmp / png_file.name)
    if console is not None:
        console.print(conditions_table(conds))
        console.print(f"wrote {out} and {cfg_file.name}"
                      + (f", {csv_file.name} and {png_file.name}" if rows is not None else ""))
