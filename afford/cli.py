"""The ``afford`` command line. Each command only parses options and calls one ``run_*`` function."""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console

from afford.config import CONFIG_DIR
from afford.errors import AffordError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="afford: learn what actions do, use it as a state space, learn tasks over it.")
console = Console()
err_console = Console(stderr=True)
F = TypeVar("F", bound=Callable[..., Any])


def user_errors(fn: F) -> F:
    """Turn user mistakes (AffordError) into a one-line message and exit status 2."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except AffordError as e:
            err_console.print(f"[bold red]error:[/] {e}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            err_console.print("interrupted; everything flushed so far is on disk", highlight=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def _warnings_to_console() -> None:
    import warnings

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        err_console.print(f"[yellow]warning:[/] {message}", highlight=False, soft_wrap=True)

    warnings.showwarning = show  # type: ignore[assignment]


DEFAULT_WORLD = CONFIG_DIR / "world" / "foraging.yaml"
DEFAULT_TASK = CONFIG_DIR / "tasks" / "forage.yaml"
DEFAULT_CONDITIONS_CFG = CONFIG_DIR / "conditions.yaml"
DEFAULT_EXPERIMENT = CONFIG_DIR / "experiments" / "paper.yaml"


@app.command()
@user_errors
def simulate(
    config: Annotated[Path, typer.Option("--config", help="world config YAML")] = DEFAULT_WORLD,
    experiences: Annotated[int, typer.Option(help="number of experiences to log")] = 1000,
    seed: Annotated[int, typer.Option(help="seed of layouts and the policy")] = 0,
    policy: Annotated[str, typer.Option(help="random | expert")] = "random",
    out: Annotated[Path | None, typer.Option(help="run folder (default: new folder in runs/)")] = None,
) -> None:
    """Run exploration episodes and log every experience to DIR/experiences.mcap."""
    from afford.config import load_world
    from afford.simulate import new_run_dir, outcome_table, run_simulate

    cfg = load_world(config)
    run_dir = out if out is not None else new_run_dir("simulate")
    summary = run_simulate(cfg, run_dir, experiences=experiences, seed=seed, policy=policy,
                           console=console)
    console.print(outcome_table(summary))


@app.command("learn-conditions")
@user_errors
def learn_conditions(
    logs: Annotated[list[Path], typer.Argument(help="experience logs or run folders")],
    config: Annotated[Path, typer.Option("--config", help="conditions (GA) config YAML")] = DEFAULT_CONDITIONS_CFG,
    out: Annotated[Path | None, typer.Option(help="output conditions.yaml (default: next to the first log)")] = None,
    seed: Annotated[int | None, typer.Option(help="GA seed (default: from config)")] = None,
    convergence: Annotated[bool, typer.Option("--convergence", help="also write convergence.csv/png (Figure 1)")] = False,
) -> None:
    """Learn outcome predictors and indicators (affordances and goals) from experience logs."""
    _warnings_to_console()
    from afford.conditions.learn import ConditionsConfig, run_learn_conditions
    from afford.config import load_config
    from afford.logs import resolve_log_path

    cfg = load_config(ConditionsConfig, config)
    if out is None:
        out = resolve_log_path(logs[0]).parent / "conditions.yaml"
    run_learn_conditions(cfg, logs, out, seed=seed, convergence=convergence, console=console)


@app.command("train-policy")
@user_errors
def train_policy(
    task: Annotated[Path, typer.Option(help="task config YAML")] = DEFAULT_TASK,
    world: Annotated[Path, typer.Option(help="world config YAML")] = DEFAULT_WORLD,
    conditions: Annotated[Path | None, typer.Option(help="conditions.yaml (needed for 'acquired')")] = None,
    representation: Annotated[str, typer.Option(help="acquired | expert | discretized:N")] = "acquired",
    experiences: Annotated[int | None, typer.Option(help="task experiences (default: from task config)")] = None,
    seed: Annotated[int, typer.Option(help="seed")] = 0,
    out: Annotated[Path | None, typer.Option(help="run folder (default: new folder in runs/)")] = None,
) -> None:
    """Learn a task policy online over an internal state space, splitting states where needed."""
    _warnings_to_console()
    from afford.config import load_world
    from afford.policy.learner import load_task, run_train_policy
    from afford.simulate import new_run_dir

    wcfg = load_world(world)
    tcfg = load_task(task)
    run_dir = out if out is not None else new_run_dir("train")
    run_train_policy(wcfg, tcfg, run_dir, representation=representation, conditions=conditions,
                     experiences=experiences, seed=seed, console=console)


@app.command()
@user_errors
def replay(
    run: Annotated[Path, typer.Argument(help="run folder or experience log")],
    out: Annotated[Path | None, typer.Option(help="output .rrd (default: RUN/replay.rrd)")] = None,
    spawn: Annotated[bool, typer.Option("--spawn", help="also start a Rerun viewer")] = False,
    connect: Annotated[str | None, typer.Option(help="also stream to a running viewer at URL")] = None,
    episodes: Annotated[str | None, typer.Option(help="episodes to include, e.g. '0-4,7'")] = None,
) -> None:
    """Write a Rerun recording of a run: world, trajectories, state graph, learning curves."""
    _warnings_to_console()
    from afford.replay import run_replay

    run_replay(run, out=out, spawn=spawn, connect=connect, episodes=episodes, console=console)


@app.command()
@user_errors
def experiment(
    config: Annotated[Path, typer.Argument(help="experiment config YAML")] = DEFAULT_EXPERIMENT,
    workers: Annotated[int | None, typer.Option(help="worker processes (default: all cores)")] = None,
    seeds: Annotated[int | None, typer.Option(help="seeds per representation (default: from config)")] = None,
    out: Annotated[Path | None, typer.Option(help="experiment folder (default: new folder in runs/)")] = None,
    full: Annotated[bool, typer.Option("--full", help="use the config's 'full' sizes (longer runs)")] = False,
) -> None:
    """The paper's comparison: all representations x seeds, figures and a summary table."""
    _warnings_to_console()
    from afford.experiment import load_experiment, run_experiment
    from afford.simulate import new_run_dir

    cfg = load_experiment(config)
    run_dir = out if out is not None else new_run_dir("experiment")
    run_experiment(cfg, run_dir, workers=workers, seeds=seeds, full=full, console=console)


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
