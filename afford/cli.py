"""The ``afford`` command line. Each command only parses options and calls one ``run_*`` function.

Every command first checks its arguments (numbers in range, closed sets, output paths creatable
and holding no other run) and loads every config it needs before anything is written. Outputs
appear whole when a stage has finished, and replace an existing run or file only with
``--force`` (:mod:`afford.runs`). Exit status: 2 and one line ``error: ...`` for a mistake
(:class:`AffordError` or a usage error); 1 and one line for an ``OSError``; 130 on Ctrl-C, 143 on
SIGTERM, after the unfinished output was removed. Only a bug prints a traceback. The stages are
imported inside the commands: ``afford --help`` imports neither numpy nor the world.

Options mean the same thing everywhere: ``--world`` a world config, ``--task`` a task config,
``--ga`` the GA settings of learn-conditions, ``--seed`` a seed (>= 0), ``--out`` the output,
``--force`` replace it. A config option takes a file or the name of a shipped config
(``afford config list``).

(Size: over 420 lines, as one function per command with its option declarations plus the error
handling they share; split up, the one vocabulary of the options would be spread out.)
"""

from __future__ import annotations

import errno
import signal
import sys
import threading
import time
from collections.abc import Callable
from functools import cache, wraps
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer
from typer.core import TyperGroup

from afford import __version__
from afford.errors import AffordError
from afford.limits import MAX_LOG_EXPERIENCES, MAX_SEED, MAX_SEEDS, MAX_TASK_EXPERIENCES

if TYPE_CHECKING:
    from rich.console import Console

HELP = "afford: learn what actions do, use it as a state space, learn tasks over it."


def _print_error(message: str) -> None:
    from rich.markup import escape

    _err_console().print(f"[bold red]error:[/] {escape(' '.join(message.split()))}",
                         highlight=False, soft_wrap=True)


class _Group(TyperGroup):
    """The command group, with usage errors (an unknown option or command, a value that is not
    an integer, a missing argument) as one line ``error: ...`` and exit status 2."""

    def main(self, *args: Any, standalone_mode: bool = True, **kwargs: Any) -> Any:
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        import typer.core  # typer vendors click as typer._click (older ones use click)

        exc = (getattr(typer.core, "_click", None) or __import__("click")).exceptions
        abort = getattr(exc, "Abort", ())  # none in typer 0.29's click: () matches nothing
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except exc.ClickException as e:
            if type(e).__name__ == "NoArgsIsHelpError":  # bare `afford`: the help, as before
                e.show()
                sys.exit(e.exit_code)
            ctx = getattr(e, "ctx", None)
            hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
            _print_error(e.format_message() + hint)
            sys.exit(2 if isinstance(e, exc.UsageError) else e.exit_code)
        except abort:
            _err_console().print("aborted", highlight=False)
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


# Plain (click-style) help and usage errors: Rich's help formatter alone costs ~0.1 s of imports.
app = typer.Typer(cls=_Group, no_args_is_help=True,
                  pretty_exceptions_enable=False, rich_markup_mode=None, help=HELP)
config_app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                         help="List the shipped configs or print one (to copy and edit).")
app.add_typer(config_app, name="config")
F = TypeVar("F", bound=Callable[..., Any])

#: The closed sets of the options, checked before anything is written.
POLICIES = ("random", "expert")
BACKENDS = ("local", "serial", "ray")  # as afford.backends.BACKENDS (tests check)

#: Ranges of the numeric options (the config models' bounds too: afford.limits).
MAX_WORKERS = 256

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


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the process is (the stages clean up as for Ctrl-C)."""


def _on_sigterm(signum: int, frame: Any) -> None:
    raise Terminated


def user_errors(fn: F | None = None, *,
                interrupted: str = "the unfinished output was removed") -> Any:
    """Turn user mistakes (AffordError) into a one-line message and exit status 2, an OSError
    into one line and status 1, Ctrl-C into status 130 and SIGTERM into 143 (one line each,
    ``interrupted`` saying what is left on disk)."""

    def decorate(fn: F) -> F:
        @wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            old = None
            if threading.current_thread() is threading.main_thread():
                old = signal.signal(signal.SIGTERM, _on_sigterm)
            try:
                return fn(*args, **kwargs)
            except AffordError as e:
                _print_error(str(e))
                raise typer.Exit(2) from None
            except (KeyboardInterrupt, SystemExit) as e:  # SystemExit: the log writer's SIGTERM
                term = isinstance(e, Terminated) or (isinstance(e, SystemExit) and e.code == 143)
                if isinstance(e, SystemExit) and not term:
                    raise
                _err_console().print(f"{'terminated' if term else 'interrupted'}; {interrupted}",
                                     highlight=False)
                raise typer.Exit(143 if term else 130) from None
            except OSError as e:
                if e.errno == errno.EPIPE:
                    raise
                where = ": ".join(str(f) for f in (e.filename, e.filename2) if f is not None)
                _print_error(f"{where}: {e.strerror}" if where and e.strerror else str(e))
                raise typer.Exit(1) from None
            finally:
                if old is not None:
                    signal.signal(signal.SIGTERM, old)

        return wrapper  # type: ignore[return-value]

    return decorate(fn) if fn is not None else decorate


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


def _at_least(option: str, value: int | None, low: int, high: int | None = None) -> None:
    if value is not None and value < low:
        raise AffordError(f"{option}: expected an integer >= {low}, got {value}")
    if value is not None and high is not None and value > high:
        raise AffordError(f"{option}: expected an integer <= {high}, got {value}")


def _config(path: Path | None, default: str) -> Path:
    """A config option's file: the given file, else a shipped config of that name, else (no
    option) the shipped default. A missing file is left to the loader's one-line error."""
    from afford.resources import config_path, is_shipped

    if path is None:
        return config_path(default)
    if not path.exists() and is_shipped(str(path)):
        return config_path(str(path))
    return path


def _path(option: str, raw: str | None) -> Path | None:
    """An output path option (kept a string until here, so that '' is not taken for '.')."""
    if raw is None:
        return None
    if not raw.strip():
        raise AffordError(f"{option}: expected a path, got {raw!r}")
    return Path(raw)


def _run_dir(out: str | None, force: bool, prefix: str) -> Path:
    """The run folder of ``--out``, or a new name in runs/ (checked; created by the stage)."""
    from afford.runs import check_new_run_dir, new_run_path

    path = _path("--out", out) or new_run_path(prefix)
    check_new_run_dir(path, force)
    return path


# ---------------------------------------------------------------------------------------------
# Options shared by the commands
# ---------------------------------------------------------------------------------------------
WorldOpt = Annotated[Path | None, typer.Option(
    "--world", metavar="PATH", help=f"world config (default: shipped {DEFAULT_WORLD})")]
SeedOpt = Annotated[int, typer.Option("--seed", metavar="S", help="seed (>= 0)")]
RunOutOpt = Annotated[str | None, typer.Option(
    "--out", metavar="DIR", help="run folder (default: a new folder in runs/); it appears when "
                                 "the run has finished")]
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="replace an existing output (a run folder is replaced whole)")]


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
        help=f"task config: episode rules (default: the world's exploration task, e.g. "
             f"shipped {DEFAULT_EXPLORE_TASK})")] = None,
    experiences: Annotated[int, typer.Option(
        metavar="N", help=f"number of experiences to log, 1..{MAX_LOG_EXPERIENCES}")] = 1000,
    seed: SeedOpt = 0,
    policy: Annotated[str, typer.Option(metavar="|".join(POLICIES), help="exploration policy")] = "random",
    out: RunOutOpt = None,
    force: ForceOpt = False,
    foxglove: Annotated[bool, typer.Option(
        "--foxglove/--no-foxglove",
        help="also write the Foxglove channels (/foxglove/*: scene, robot pose, actions) that "
             "Foxglove and Rerun open as they are; off saves their cost")] = True,
) -> None:
    """Run exploration episodes and log every experience to DIR/experiences.mcap."""
    _choice("--policy", policy, POLICIES)
    _at_least("--experiences", experiences, 1, MAX_LOG_EXPERIENCES)
    _at_least("--seed", seed, 0, MAX_SEED)
    _warnings_to_console()
    from afford.simulate import exploration_task, outcome_table, run_simulate
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_cfg = load_world_config(_config(world, DEFAULT_WORLD))
    task_cfg = load_task(_config(task, exploration_task(world_cfg)), kind_of(world_cfg))
    run_dir = _run_dir(out, force, "simulate")  # the inputs first, then the output

    summary = run_simulate(world_cfg, task_cfg, run_dir, experiences=experiences, seed=seed,
                           policy=policy, console=_console(), force=force, foxglove=foxglove)
    _console().print(outcome_table(summary))


@app.command("learn-conditions")
@user_errors
def learn_conditions(
    logs: Annotated[list[Path], typer.Argument(metavar="LOGS",
                                               help="experience logs or run folders")],
    ga: Annotated[Path | None, typer.Option(
        "--ga", metavar="PATH", help=f"GA settings (default: shipped {DEFAULT_GA})")] = None,
    out: Annotated[str | None, typer.Option(
        metavar="FILE", help="output conditions.yaml (default: next to the first log)")] = None,
    seed: Annotated[int | None, typer.Option(
        metavar="S", help="GA seed, >= 0 (default: from --ga)")] = None,
    convergence: Annotated[bool, typer.Option(
        "--convergence", help="also write convergence.csv/png (Figure 1)")] = False,
    salvage: Annotated[bool, typer.Option(
        "--salvage", help="learn from what is intact in damaged or truncated logs (e.g. of a "
                          "killed run), with a warning")] = False,
    force: Annotated[bool, typer.Option(
        "--force", help="replace an existing conditions file (and the files beside it)")] = False,
) -> None:
    """Learn outcome predictors and indicators (affordances and goals) from experience logs."""
    _at_least("--seed", seed, 0, MAX_SEED)
    _warnings_to_console()
    from afford.learn_conditions import (
        check_logs,
        check_out,
        load_ga_config,
        run_learn_conditions,
    )
    from afford.logs import resolve_log_path

    cfg = load_ga_config(_config(ga, DEFAULT_GA))
    resolved = [resolve_log_path(p) for p in logs]
    check_logs(resolved, salvage)  # the inputs first, then the outputs
    out_path = _path("--out", out) or resolved[0].parent / "conditions.yaml"
    check_out(out_path, force)
    run_learn_conditions(cfg, logs, out_path, seed=seed, convergence=convergence,
                         console=_console(), salvage=salvage, force=force)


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
        metavar="N", help=f"task experiences, 1..{MAX_TASK_EXPERIENCES} "
                          f"(default: from the task config)")] = None,
    learner: Annotated[Path | None, typer.Option(
        "--learner", metavar="PATH",
        help="how the agent learns (explorer, split test, greedy policy; default: the task's "
             "own learning settings, which are the shipped learner unless the task is an "
             "ablation); the task keeps its budget")] = None,
    seed: SeedOpt = 0,
    out: RunOutOpt = None,
    force: ForceOpt = False,
) -> None:
    """Learn a task policy online over an internal state space, splitting states where needed."""
    _at_least("--experiences", experiences, 1, MAX_TASK_EXPERIENCES)
    _at_least("--seed", seed, 0, MAX_SEED)
    _warnings_to_console()
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_cfg = load_world_config(_config(world, DEFAULT_WORLD))
    task_cfg = load_task(_config(task, DEFAULT_TASK), kind_of(world_cfg))
    if learner is not None:
        from afford.tasks import with_learner

        task_cfg = with_learner(task_cfg, _config(learner, "learner"))
    from afford.train_policy import check_representation, run_train_policy

    check_representation(representation, world_cfg, conditions)
    run_dir = _run_dir(out, force, "train")  # the inputs first, then the output
    run_train_policy(world_cfg, task_cfg, run_dir, representation=representation,
                     conditions=conditions, experiences=experiences, seed=seed,
                     console=_console(), force=force)


@app.command()
@user_errors
def replay(
    run: Annotated[Path, typer.Argument(help="run folder or experience log")],
    out: Annotated[str | None, typer.Option(
        metavar="FILE", help="output .rrd (default: RUN/replay.rrd)")] = None,
    spawn: Annotated[bool, typer.Option("--spawn", help="also start a Rerun viewer")] = False,
    connect: Annotated[str | None, typer.Option(
        metavar="URL", help="also stream to a running viewer at URL")] = None,
    episodes: Annotated[str | None, typer.Option(
        metavar="SPEC", help="episodes to include, e.g. '0-4,7'")] = None,
    force: Annotated[bool, typer.Option("--force", help="replace an existing .rrd")] = False,
) -> None:
    """Write a Rerun recording of a run: world, trajectories, state graph, learning curves."""
    for option, value in (("--episodes", episodes), ("--connect", connect)):
        if value is not None and not value.strip():  # '' would mean "all" / the default viewer
            raise AffordError(f"{option}: expected a value, got {value!r}")
    if out is not None and out.rstrip().endswith(("/", "\\")):
        raise AffordError(f"--out {out}: expected a .rrd file name, got a folder name")
    _warnings_to_console()
    from afford.replay import run_replay

    # run_replay checks --episodes, --connect and --out (a .rrd that can be created; an
    # existing one only with --force) before it reads the run or writes anything
    run_replay(run, out=_path("--out", out), spawn=spawn, connect=connect, episodes=episodes,
               console=_console(), force=force)


@app.command()
@user_errors(interrupted="finished jobs are kept; re-run with the same --out to resume")
def experiment(
    config: Annotated[Path | None, typer.Argument(
        metavar="CONFIG", help=f"experiment config (default: shipped {DEFAULT_EXPERIMENT})",
        show_default=False)] = None,
    workers: Annotated[int | None, typer.Option(
        metavar="N", help=f"worker processes, 1..{MAX_WORKERS} (default: all cores)")] = None,
    seeds: Annotated[int | None, typer.Option(
        metavar="K", help=f"seeds per representation, 1..{MAX_SEEDS} "
                          f"(default: from the config)")] = None,
    out: Annotated[str | None, typer.Option(
        metavar="DIR", help="experiment folder (default: a new folder in runs/); an existing "
                            "one is resumed")] = None,
    full: Annotated[bool, typer.Option(
        "--full", help="use the config's 'full' sizes (longer runs)")] = False,
    backend: Annotated[str, typer.Option(
        metavar="|".join(BACKENDS), help="where the jobs run (serial: in this process; ray: a "
                                          "Ray cluster, needs afford[ray])")] = "local",
    address: Annotated[str | None, typer.Option(
        metavar="ADDR", help="--backend ray: the cluster to join (auto, HOST:PORT or "
                             "ray://HOST:PORT; default: a local Ray instance)")] = None,
) -> None:
    """The paper's comparison: all representations x seeds, figures and a summary table."""
    started = time.perf_counter()  # the wall time printed at the end includes Ray's start
    _choice("--backend", backend, BACKENDS)
    _at_least("--workers", workers, 1, MAX_WORKERS)
    _at_least("--seeds", seeds, 1, MAX_SEEDS)
    if address is not None and backend != "ray":
        raise AffordError(f"--address: only for --backend ray, got --backend {backend}")
    if address is not None and not address.strip():
        raise AffordError(f"--address: expected auto, HOST:PORT or ray://HOST:PORT, got "
                          f"{address!r}")
    from afford.runs import check_resumable_dir, new_run_path
    from afford.suite import is_suite, load_suite, run_suite

    run_dir = _path("--out", out) or new_run_path("experiment")
    config_file = _config(config, DEFAULT_EXPERIMENT)
    suite = is_suite(config_file)  # a list of experiments (afford/suite.py)
    check_resumable_dir(run_dir, "suite.yaml" if suite else "experiment.yaml")
    _warnings_to_console()
    from afford.experiment import load_experiment, run_experiment

    if suite:
        suite_cfg, experiments = load_suite(config_file)

        def go(be: object) -> None:
            run_suite(suite_cfg, experiments, run_dir, workers=workers, seeds=seeds, full=full,
                      console=_console(), backend=be)
    else:
        cfg = load_experiment(config_file)

        def go(be: object) -> None:
            run_experiment(cfg, run_dir, workers=workers, seeds=seeds, full=full,
                           console=_console(), backend=be, started=started)
    if backend != "ray":
        go(backend)
        return
    from afford.backends import make_backend

    # made only when a job is left to run, and then (bounded) before anything is written
    go(lambda: make_backend("ray", workers, address))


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


# ---------------------------------------------------------------------------------------------
# Planning and explaining with the learned symbols (afford/planning/, docs/planning.md)
# ---------------------------------------------------------------------------------------------
PlanRunArg = Annotated[Path, typer.Argument(
    metavar="RUN", help="a simulate folder with its conditions.yaml, or a train-policy folder")]
GoalOpt = Annotated[str | None, typer.Option(
    "--goal", metavar="FORMULA", help="goal over the vocabulary, e.g. 'pick.ind & color_red' "
                                      "(& | ! and parentheses; default: reward, the log's "
                                      "rewarding event)")]
DeterminizationOpt = Annotated[str, typer.Option(
    "--determinization", metavar="most-likely-change|all-outcomes",
    help="most-likely-change: one operator per skill, its most frequent change per state; "
         "all-outcomes: an operator per change seen (docs/planning.md)")]


@app.command("export-pddl")
@user_errors
def export_pddl(
    run: PlanRunArg,
    out: Annotated[str | None, typer.Option(
        metavar="DIR", help="output folder (default: RUN/pddl); it appears when finished")] = None,
    goal: GoalOpt = None,
    determinization: DeterminizationOpt = "most-likely-change",
    force: ForceOpt = False,
) -> None:
    """Write the learned symbols and observed transitions as a PDDL domain and problems."""
    _choice("--determinization", determinization, ("most-likely-change", "all-outcomes"))
    _warnings_to_console()
    from afford.planning.export import run_export_pddl

    run_export_pddl(run, out=_path("--out", out), goal=goal, force=force, console=_console(),
                    determinization=determinization)


@app.command()
@user_errors
def plan(
    run: PlanRunArg,
    world: WorldOpt = None,
    task: Annotated[Path | None, typer.Option(
        "--task", metavar="PATH", help=f"task config: rewards and evaluation layouts "
                                       f"(default: shipped {DEFAULT_TASK})")] = None,
    goal: GoalOpt = None,
    episodes: Annotated[int | None, typer.Option(
        metavar="N", help="evaluation episodes, 1..10000 (default: the task's)")] = None,
    determinization: DeterminizationOpt = "all-outcomes",
    out: RunOutOpt = None,
    force: ForceOpt = False,
) -> None:
    """Solve a goal over the learned symbols with Fast Downward and act it out, replanning."""
    _choice("--determinization", determinization, ("most-likely-change", "all-outcomes"))
    _at_least("--episodes", episodes, 1, 10_000)
    run_dir = _run_dir(out, force, "plan")
    _warnings_to_console()
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_cfg = load_world_config(_config(world, DEFAULT_WORLD))
    task_cfg = load_task(_config(task, DEFAULT_TASK), kind_of(world_cfg))
    from afford.planning.plan import run_plan

    run_plan(run, world_cfg, task_cfg, run_dir, goal=goal, episodes=episodes, force=force,
             console=_console(), determinization=determinization)


@app.command()
@user_errors
def explain(
    run: PlanRunArg,
    json_: Annotated[bool, typer.Option("--json", help="JSON for tools instead of text")] = False,
    examples: Annotated[int, typer.Option(
        metavar="K", help="log positions shown per rule, side and kind, 0..1000")] = 3,
    state: Annotated[str | None, typer.Option(
        metavar="LABEL", help="also explain one internal state, e.g. 11110011 or "
                              "11110011:1: which conditions hold there and which rule fired")] = None,
) -> None:
    """Trace every rule of every condition and every split to the experiences behind it."""
    _at_least("--examples", examples, 0, 1000)
    from afford.planning.explain import run_explain

    typer.echo(run_explain(run, as_json=json_, examples=examples, state=state))


def run() -> None:  # pragma: no cover - the console script
    """The ``afford`` console script: the app, with a Ctrl-C that arrives before a command's own
    handler (while arguments are parsed) still a one-line exit 130."""
    try:
        app()
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
