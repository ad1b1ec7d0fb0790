"""``afford learn-conditions``: experience logs -> ``conditions.yaml`` (and Figure 1).

Reads the logs (all of one world kind), learns every skill's outcome predictor and indicator
(:func:`afford.conditions.learn.learn_conditions`, eq. 3-4) and writes

- ``conditions.yaml``: the rules as text in the paper's notation and as structured data, train /
  held-out sizes and accuracies, the world kind, source logs with sha256, seed and GA settings;
- ``conditions_config.yaml``: the resolved GA config;
- with ``--convergence``: ``convergence.csv`` / ``convergence.png`` (Figure 1).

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
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from afford.conditions.learn import (
    Conditions,
    ConditionsConfig,
    ConditionsFileError,
    condition_names,
    convergence,
    learn_conditions,
)
from afford.config import dump_config, load_config, load_yaml
from afford.errors import AffordError, ConfigError
from afford.io import write_text, write_yaml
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


def read_experiences(logs: Sequence[Path]) -> tuple[str, list[Experience], list[dict[str, Any]]]:
    """Experiences of every log (one world kind) and the source records of conditions.yaml."""
    from afford.logs import read_log, resolve_log_path

    if not logs:
        raise AffordError("learn-conditions: expected at least one experience log")
    world: str | None = None
    experiences: list[Experience] = []
    sources: list[dict[str, Any]] = []
    for lp in logs:
        path = resolve_log_path(lp)
        log = read_log(path)
        if world is not None and log.world != world:
            raise AffordError(f"{path}: a log of world {log.world!r}, but {logs[0]} is of "
                              f"world {world!r}; expected logs of one world")
        world = log.world
        experiences.extend(log.experiences)
        sources.append({"path": str(path), "sha256": _sha256(path),
                        "experiences": len(log.experiences), "truncated": bool(log.truncated)})
    if not experiences:
        raise AffordError(f"{logs[0]}: no experiences to learn from")
    assert world is not None
    return world, experiences, sources


def run_learn_conditions(config: ConditionsConfig, logs: list[Path], out: Path,
                         seed: int | None = None, convergence: bool = False,
                         console: Console | None = None, progress: bool = True) -> Path:
    """``afford learn-conditions``: logs -> conditions.yaml (+ conditions_config.yaml,
    convergence.csv / convergence.png with ``convergence=True``)."""
    from afford.worlds import get_kind

    if seed is not None:
        if seed < 0:
            raise AffordError(f"--seed: expected >= 0, got {seed}")
        config = config.model_copy(update={"seed": int(seed)})
    world, experiences, sources = read_experiences(logs)
    kind = get_kind(world)
    names = condition_names(kind.skills)
    out = Path(out)
    quiet = console is None or not progress
    prog = Progress(TextColumn("learn-conditions {task.description}"), BarColumn(),
                    MofNCompleteColumn(), TimeElapsedColumn(), console=console or Console(),
                    disable=quiet, transient=True)
    with prog:
        bar = prog.add_task("conditions", total=len(names))
        conds = learn_conditions(experiences, config, np.random.default_rng(config.seed),
                                 kind.skills, kind.language, world=kind.name,
                                 progress=lambda name: prog.update(bar, advance=1,
                                                                   description=name))
        conds.seed = config.seed
        conds.sources = sources
        rows = None
        if convergence:
            cbar = prog.add_task("convergence (Figure 1)", total=len(names))
            rows = _convergence_rows(experiences, config, kind,
                                     lambda name: prog.update(cbar, advance=1))
    save_conditions(conds, out)
    write_yaml(out.parent / "conditions_config.yaml", dump_config(config),
               header="# resolved config of afford learn-conditions")
    if console is not None:
        console.print(conditions_table(conds))
        console.print(f"wrote {out}")
    if rows is not None:
        _write_convergence(rows, out.parent / "convergence.csv", out.parent / "convergence.png")
        if console is not None:
            console.print(f"wrote {out.parent / 'convergence.csv'} and "
                          f"{out.parent / 'convergence.png'}")
    return out


def _convergence_rows(experiences: Sequence[Experience], config: ConditionsConfig, kind: Any,
                      progress: Any = None) -> list[dict[str, Any]]:
    return convergence(experiences, config, np.random.default_rng(config.seed), kind.skills,
                       kind.language, progress=progress)
