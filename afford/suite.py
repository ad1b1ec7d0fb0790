"""``afford experiment SUITE``: several experiments (worlds) run one after another into one folder.

An experiment config compares representations over one world's tasks. A *suite* config lists
experiment configs instead (``experiments:``, paths relative to the suite file, as an
experiment's own references are), and optionally a common ``seeds``. Each experiment runs
(and resumes) as ``afford experiment`` runs it, into ``OUT/<experiment name>/``, on the same
backend; then ``OUT/summary.csv`` stacks their summary rows under a leading ``experiment``
column and ``OUT/summary.md`` collects their tables. The shipped suite is
``configs/experiments/suite.yaml``: every shipped world x task x representation with the one
default learner (``configs/learner.yaml``) next to the ablations of it.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from pydantic import Field
from rich.console import Console

from afford.config import StrictModel, load_yaml, validate
from afford.errors import ConfigError
from afford.io import write_text, write_yaml


class SuiteConfig(StrictModel):
    """A list of experiment configs run into one folder."""

    name: str = Field("suite", min_length=1, max_length=100,
                      description="label of the suite (summary title)")
    experiments: list[Path] = Field(min_length=1, max_length=100,
                                    description="experiment configs, relative to this file")
    seeds: int | None = Field(None, ge=1, le=1000,
                              description="seeds per (task, representation) of every "
                                          "experiment (null: each experiment's own); "
                                          "--seeds overrides it")


def is_suite(path: Path | str) -> bool:
    """Whether a config file is a suite (a mapping with an ``experiments`` list)."""
    data = load_yaml(path)
    return isinstance(data, dict) and "experiments" in data


def load_suite(path: Path | str) -> tuple[SuiteConfig, list[Any]]:
    """The suite and its experiments, each loaded (and so checked) before anything runs."""
    from afford.experiment import load_experiment, resolve_ref

    path = Path(path)
    cfg = validate(SuiteConfig, load_yaml(path), str(path))
    base = path.resolve().parent
    cfg.experiments = [resolve_ref(base, p) for p in cfg.experiments]
    experiments = [load_experiment(p) for p in cfg.experiments]
    names = [e.name for e in experiments]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise ConfigError(f"{path}: key 'experiments.{i}': two experiments named {name!r} "
                              f"would share the folder {name}/")
    return cfg, experiments


def run_suite(cfg: SuiteConfig, experiments: list[Any], run_dir: Path,
              workers: int | None = None, seeds: int | None = None, full: bool = False,
              console: Console | None = None, backend: Any = None) -> None:
    """Run (or resume) every experiment of the suite into ``run_dir/<name>``, then write the
    suite's summary.csv and summary.md."""
    from afford.experiment import run_experiment

    console = console or Console()
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_yaml(run_dir / "suite.yaml",
               {"suite": {"name": cfg.name, "experiments": [str(p) for p in cfg.experiments],
                          "seeds": cfg.seeds}, "resolved": {"seeds": seeds or cfg.seeds,
                                                            "full": full}},
               header="# resolved config of this afford experiment (suite) run")
    for exp in experiments:
        console.rule(f"suite {cfg.name}: {exp.name}")
        run_experiment(exp, run_dir / exp.name, workers=workers, seeds=seeds or cfg.seeds,
                       full=full, console=console, backend=backend)
    write_suite_summary(cfg, [e.name for e in experiments], run_dir)
    console.print(f"wrote {run_dir / 'summary.csv'} and {run_dir / 'summary.md'}")


def write_suite_summary(cfg: SuiteConfig, names: list[str], run_dir: Path) -> None:
    """Stack the experiments' summary.csv rows (leading ``experiment`` column) and tables."""
    header: list[str] | None = None
    rows: list[list[str]] = []
    md = [f"# afford suite {cfg.name}", ""]
    for name in names:
        with open(run_dir / name / "summary.csv", newline="", encoding="utf-8") as f:
            table = list(csv.reader(f))
        if header is None:
            header = table[0]
        elif table[0] != header:
            raise ConfigError(f"{run_dir / name / 'summary.csv'}: columns differ from the "
                              f"first experiment's; expected {header}")
        rows += [[name, *r] for r in table[1:]]
        md += [f"## {name}", "", (run_dir / name / "summary.md").read_text(encoding="utf-8"),
               ""]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["experiment", *(header or [])])
    w.writerows(rows)
    write_text(run_dir / "summary.csv", buf.getvalue())
    write_text(run_dir / "summary.md", "\n".join(md))


__all__ = ["SuiteConfig", "is_suite", "load_suite", "run_suite", "write_suite_summary"]
