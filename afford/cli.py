"""The ``afford`` command line. Each command only parses options and calls one ``run_*`` function.

Every command first checks its arguments and loads every config it needs (one-line errors, exit
status 2), and only then creates its run folder, so a mistake leaves nothing on disk. The stages
are imported inside the commands: ``afford --help`` imports neither numpy nor the world.

Options mean the same thing everywhere: ``--world`` a world config, ``--task`` a task config,
``--ga`` the GA settings of learn-conditions, ``--seed`` a seed (>= 0), ``--out`` the output.
A config option takes a file or the name of a shipped config (``afford config list``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import cache, wraps
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from afford import __version__
from afford.errors import AffordError

if TYPE_CHECKING:
    from rich.console import Console

HELP = "afford: learn what actions do, use it as a state space, learn tasks over it."
# Plain (click-style) help and usage errors: Rich's help formatter alone costs ~0.1 s of imports.
app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None, help=HELP)
config_app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                         help="List the shipped configs or print one (to copy and edit).")
app.add_typer(config_app, name="config")
F = TypeVar("F", bound=Callable[..., Any])

#: The closed sets of the options, checked before anything is written.
POLICIES = ("random", "expert")
BACKENDS = ("local", "serial")

#: Shipped configs used when an option is not given (names for afford.resources.config_path).
DEFAULT_WORLD = "world/foraging"
DEFAULT_EXPLORE_TASK = "tasks/explore"
DEFAULT_TASK = "tasks/forage"
DEFAULT_GA = "conditions"
DEFAULT_EXPERIMENT = "experiments/paper"


@cache
def _console() -> Console:
    from rich.console import Console

    return Console()


@cache
def _err_console() -> Console:
    from rich.console import Console

    return Console(stderr=True)


def user_errors(fn: F) -> F:
    """Turn user mistakes (AffordError) into a one-line message and exit status 2."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except AffordError as e:
            _err_console().print(f"[bold red]error:[/] {e}", highlight=False, soft_wrap=True,
                                 markup=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            _err_console().print("interrupted; everything flushed so far is on disk",
                                 highlight=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def _warnings_to_console() -> None:
    import warnings

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        _err_console().print(f"[yellow]warning:[/] {message}", highlight=False, soft_wrap=True)

    warnings.showwarning = show  # type: ignore[assignment]


# ---------------------------------------------------------------------------------------------
# Argument checks (all raise a one-line AffordError)
# ---------------------------------------------------------------------------------------------
def _choice(option: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise AffordError(f"{option}: expected one of {list(choices)}, got {value!r}")
    return value


def _at_least(option: str, value: int | None, low: int) -> None:
    if value is not None and value < low:
        raise AffordError(f"{option}: expected an integer >= {low}, got {value}")


def _config(path: Path | None, default: str) -> Path:
    """A config option's file: the given file, else a shipped config of that name, else (no
    option) the shipped default. A missing file is left to the loader's one-line error."""
    from afford.resources import config_path, is_shipped

    if path is None:
        return config_path(default)
    if not path.exists() and is_shipped(str(path)):
        return config_path(str(path))
    return path


def _out_dir(option: str, out: Path | None) -> None:
    if out is not None and out.exists() and not out.is_dir():
        raise AffordError(f"{option} {out}: expected a folder, got a file")


def _new_run_dir(out: Path | None, prefix: str) -> Path:
    """``out``, or a new folder in runs/ (created only now, after every check)."""
    if out is not None:
        return out
    from afford.runs import new_run_dir

    return new_run_dir(prefix)


# ---------------------------------------------------------------------------------------------
# Options shared by the commands
# ---------------------------------------------------------------------------------------------
WorldOpt = Annotated[Path | None, typer.Option(
    "--world", metavar="PATH", help=f"world config (default: shipped {DEFAULT_WORLD})")]
SeedOpt = Annotated[int, typer.Option("--seed", metavar="S", help="seed (>= 0)")]
RunOutOpt = Annotated[Path | None, typer.Option(
    "--out", metavar="DIR", help="run folder (default: a new folder in runs/)")]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"afford {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="print the version and exit")] = False,
) -> None:
    """afford: learn what actions do, use it as a state space, learn tasks over it."""


@app.command()
@user_errors
def simulate(
    world: WorldOpt = None,
    task: Annotated[Path | None, typer.Option(
        "--task", metavar="PATH",
        help=f"task config: episode rules (default: shipped {DEFAULT_EXPLORE_TASK})")] = None,
    experiences: Annotated[int, typer.Option(metavar="N", help="number of experiences to log")] = 1000,
    seed: SeedOpt = 0,
    policy: Annotated[str, typer.Option(metavar="|".join(POLICIES), help="exploration policy")] = "random",
    out: RunOutOpt = None,
) -> None:
    """Run exploration episodes and log every experience to DIR/experiences.mcap."""
    _choice("--policy", policy, POLICIES)
    _at_least("--experiences", experiences, 1)
    _at_least("--seed", seed, 0)
    _out_dir("--out", out)
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_cfg = load_world_config(_config(world, DEFAULT_WORLD))
    task_cfg = load_task(_config(task, DEFAULT_EXPLORE_TASK), kind_of(world_cfg))
    from afford.simulate import outcome_table, run_simulate

    run_dir = _new_run_dir(out, "simulate")
    summary = run_simulate(world_cfg, task_cfg, run_dir, experiences=experiences, seed=seed,
                           policy=policy, console=_console())
    _console().print(outcome_table(summary))


@app.command("learn-conditions")
@user_errors
def learn_conditions(
    logs: Annotated[list[Path], typer.Argument(metavar="LOGS",
                                               help="experience logs or run folders")],
    ga: Annotated[Path | None, typer.Option(
        "--ga", metavar="PATH", help=f"GA settings (default: shipped {DEFAULT_GA})")] = None,
    out: Annotated[Path | None, typer.Option(
        metavar="FILE", help="output conditions.yaml (default: next to the first log)")] = None,
    seed: Annotated[int | None, typer.Option(metavar="S", help="GA seed, >= 0 (default: from --ga)")] = None,
    convergence: Annotated[bool, typer.Option(
        "--convergence", help="also write convergence.csv/png (Figure 1)")] = False,
) -> None:
    """Learn outcome predictors and indicators (affordances and goals) from experience logs."""
    _at_least("--seed", seed, 0)
    if out is not None and out.is_dir():
        raise AffordError(f"--out {out}: expected a file name, got a folder")
    _warnings_to_console()
    from afford.learn_conditions import load_ga_config, run_learn_conditions
    from afford.logs import resolve_log_path

    cfg = load_ga_config(_config(ga, DEFAULT_GA))
    resolved = [resolve_log_path(p) for p in logs]
    if out is None:
        out = resolved[0].parent / "conditions.yaml"
    run_learn_conditions(cfg, logs, out, seed=seed, convergence=convergence, console=_console())


@app.command("train-policy")
@user_errors
def train_policy(
    world: WorldOpt = None,
    task: Annotated[Path | None, typer.Option(
        "--task", metavar="PATH", help=f"task config (default: shipped {DEFAULT_TASK})")] = None,
    conditions: Annotated[Path | None, typer.Option(
        metavar="FILE", help="conditions.yaml of learn-conditions (needed for 'acquired')")] = None,
    representation: Annotated[str, typer.Option(
        metavar="SPEC",
        help="internal state space: acquired, or one of the world's own "
             "(foraging: expert, discretized:N with N the bin size in mm)")] = "acquired",
    experiences: Annotated[int | None, typer.Option(
        metavar="N", help="task experiences (default: from the task config)")] = None,
    seed: SeedOpt = 0,
    out: RunOutOpt = None,
) -> None:
    """Learn a task policy online over an internal state space, splitting states where needed."""
    _at_least("--experiences", experiences, 1)
    _at_least("--seed", seed, 0)
    _out_dir("--out", out)
    _warnings_to_console()
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_cfg = load_world_config(_config(world, DEFAULT_WORLD))
    task_cfg = load_task(_config(task, DEFAULT_TASK), kind_of(world_cfg))
    from afford.train_policy import check_representation, run_train_policy

    check_representation(representation, world_cfg, conditions)
    run_dir = _new_run_dir(out, "train")
    run_train_policy(world_cfg, task_cfg, run_dir, representation=representation,
                     conditions=conditions, experiences=experiences, seed=seed,
                     console=_console())


@app.command()
@user_errors
def replay(
    run: Annotated[Path, typer.Argument(help="run folder or experience log")],
    out: Annotated[Path | None, typer.Option(
        metavar="FILE", help="output .rrd (default: RUN/replay.rrd)")] = None,
    spawn: Annotated[bool, typer.Option("--spawn", help="also start a Rerun viewer")] = False,
    connect: Annotated[str | None, typer.Option(
        metavar="URL", help="also stream to a running viewer at URL")] = None,
    episodes: Annotated[str | None, typer.Option(
        metavar="SPEC", help="episodes to include, e.g. '0-4,7'")] = None,
) -> None:
    """Write a Rerun recording of a run: world, trajectories, state graph, learning curves."""
    _warnings_to_console()
    from afford.replay import run_replay

    run_replay(run, out=out, spawn=spawn, connect=connect, episodes=episodes, console=_console())


@app.command()
@user_errors
def experiment(
    config: Annotated[Path | None, typer.Argument(
        metavar="CONFIG", help=f"experiment config (default: shipped {DEFAULT_EXPERIMENT})",
        show_default=False)] = None,
    workers: Annotated[int | None, typer.Option(
        metavar="N", help="worker processes, >= 1 (default: all cores)")] = None,
    seeds: Annotated[int | None, typer.Option(
        metavar="K", help="seeds per representation, >= 1 (default: from the config)")] = None,
    out: Annotated[Path | None, typer.Option(
        metavar="DIR", help="experiment folder (default: a new folder in runs/)")] = None,
    full: Annotated[bool, typer.Option(
        "--full", help="use the config's 'full' sizes (longer runs)")] = False,
    backend: Annotated[str, typer.Option(
        metavar="|".join(BACKENDS), help="where the jobs run (serial: in this process)")] = "local",
) -> None:
    """The paper's comparison: all representations x seeds, figures and a summary table."""
    _choice("--backend", backend, BACKENDS)
    _at_least("--workers", workers, 1)
    _at_least("--seeds", seeds, 1)
    _out_dir("--out", out)
    _warnings_to_console()
    from afford.experiment import load_experiment, run_experiment

    cfg = load_experiment(_config(config, DEFAULT_EXPERIMENT))
    run_dir = _new_run_dir(out, "experiment")
    run_experiment(cfg, run_dir, workers=workers, seeds=seeds, full=full, console=_console(),
                   backend=backend)


@app.command()
@user_errors
def report(
    experiment_dir: Annotated[Path, typer.Argument(
        metavar="EXPERIMENT_DIR", help="folder of an `afford experiment` run")],
) -> None:
    """Rebuild the figures and summaries of an experiment folder from its job folders."""
    if not experiment_dir.is_dir():
        raise AffordError(f"{experiment_dir}: experiment folder not found")
    _warnings_to_console()
    from afford.report import run_report

    run_report(experiment_dir, console=_console())


@config_app.command("list")
@user_errors
def config_list() -> None:
    """Names of the shipped configs, one a line (for `afford config show NAME`)."""
    from afford.resources import shipped_configs

    for name in shipped_configs():
        typer.echo(name.removesuffix(".yaml"))


@config_app.command("show")
@user_errors
def config_show(
    name: Annotated[str, typer.Argument(
        metavar="NAME", help="a name from `afford config list`, e.g. world/foraging")],
) -> None:
    """Print a shipped config verbatim, comments included: afford config show world/foraging > my.yaml"""
    from afford.resources import config_path

    typer.echo(config_path(name).read_text(encoding="utf-8"), nl=False)


def run() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
