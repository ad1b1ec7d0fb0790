"""``afford simulate``: run exploration episodes in a world and log every experience to MCAP.

The episodes are the engine's (:mod:`afford.episode`) under an exploration task (default: the
world's own, ``WorldKind.exploration_task``, else the world-neutral ``configs/tasks/explore.yaml``;
:func:`exploration_task`); the policy picks skills uniformly at random, or is the world's
scripted expert. Every experience, trajectory and episode event goes to
``RUN/experiences.mcap``; ``RUN/config.yaml`` holds the resolved world, task and settings.

The run is written into a hidden sibling ``.RUN.tmp-XXXXXXXX`` and renamed to ``RUN`` when it
has finished (:func:`afford.runs.staged_run_dir`); a failed or interrupted run leaves nothing.
An existing run in ``RUN`` is replaced whole only with ``force``. A killed run (SIGKILL) leaves
the temporary folder, whose ``experiences.mcap`` is crash-safe: read it back (salvaged, with a
warning) with ``afford learn-conditions --salvage .RUN.tmp-XXXXXXXX`` or ``afford replay``, or
rename the folder.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from afford.config import dump_config
from afford.episode import EpisodeEnd, LogSink, SinkBase, Step, run_episode
from afford.errors import AffordError
from afford.io import write_yaml, yaml_text
from afford.logs import LogWriter
from afford.logs.foxglove import for_world
from afford.progress import progress_bar
from afford.runs import run_metadata, staged_run_dir
from afford.seeds import POLICY_STREAM, episode_rng, stream_rng
from afford.tasks import TaskConfig, check_task, world_task
from afford.worlds import kind_of

POLICIES = ("random", "expert")


def exploration_task(world_cfg: Any) -> Path:
    """The exploration task file ``simulate`` runs in this world when no task is given."""
    path = world_task(world_cfg, "explore")
    assert path is not None  # the world-neutral one at worst
    return path


class RandomPolicy:
    """Skills drawn uniformly at random from the policy's own generator."""

    def __init__(self, skills: tuple[str, ...], rng: Any) -> None:
        self.skills = skills
        self.rng = rng

    def act(self, snapshot: Any) -> str:
        return self.skills[int(self.rng.integers(len(self.skills)))]


class ExpertPolicy:
    """The world's scripted expert."""

    def __init__(self, expert: Any, world_cfg: Any) -> None:
        self.expert = expert
        self.cfg = world_cfg

    def act(self, snapshot: Any) -> str:
        return str(self.expert(snapshot, self.cfg))


def check_policy(policy: str, world_cfg: Any) -> None:
    """One-line error unless ``policy`` is a choice the world supports."""
    if policy not in POLICIES:
        raise AffordError(f"--policy: expected one of {list(POLICIES)}, got {policy!r}")
    if policy == "expert" and kind_of(world_cfg).expert is None:
        raise AffordError(f"--policy expert: world {kind_of(world_cfg).name!r} has no expert")


@dataclass
class SimulateSummary:
    skills: tuple[str, ...] = ()
    experiences: int = 0
    episodes: int = 0
    seconds: float = 0.0
    physics_steps: int = 0
    outcomes: Counter[tuple[str, str]] = field(default_factory=Counter)
    reward: float = 0.0
    path: Path | None = None


class _Tally(SinkBase):
    """Counts outcomes and rewards and drives the progress bar."""

    def __init__(self, summary: SimulateSummary, world: Any, total: int, prog: Progress) -> None:
        self.s, self.world, self.total, self.prog = summary, world, total, prog
        self.bar = prog.add_task("simulate", total=total, rate="")
        self.t0 = time.perf_counter()

    def step(self, step: Step) -> None:
        e, s = step.experience, self.s
        s.outcomes[(e.action, e.outcome)] += 1
        s.experiences += 1
        s.reward += e.reward
        if s.experiences % 50 == 0 or s.experiences == self.total:
            el = time.perf_counter() - self.t0
            self.prog.update(self.bar, completed=s.experiences,
                             rate=f"{s.experiences / max(el, 1e-9):.0f} exp/s")

    def episode_end(self, end: EpisodeEnd) -> None:
        self.s.physics_steps += self.world.physics_steps


def run_simulate(world_cfg: Any, task: TaskConfig, run_dir: Path, experiences: int = 1000,
                 seed: int = 0, policy: str = "random", console: Console | None = None,
                 progress: bool = True, force: bool = False,
                 foxglove: bool = True) -> SimulateSummary:
    """Run episodes until ``experiences`` experiences are logged to ``run_dir/experiences.mcap``.

    ``foxglove``: also write the Foxglove channels (docs/logs.md); off only to measure their cost.

    ``run_dir`` must be new or empty, or hold a run to be replaced with ``force``; it appears
    only when the run has finished (see the module docstring)."""
    kind = kind_of(world_cfg)
    check_policy(policy, world_cfg)
    check_task(task, kind)
    if experiences < 1:
        raise AffordError(f"--experiences: expected >= 1, got {experiences}")
    if seed < 0:
        raise AffordError(f"--seed: expected >= 0, got {seed}")
    console = console or Console()
    run_dir = Path(run_dir)
    with staged_run_dir(run_dir, force=force) as tmp:
        summary = _simulate(world_cfg, task, tmp, experiences, seed, policy, console, progress,
                            foxglove)
    summary.path = run_dir / "experiences.mcap"
    return summary


def _simulate(world_cfg: Any, task: TaskConfig, run_dir: Path, experiences: int, seed: int,
              policy: str, console: Console, progress: bool,
              foxglove: bool = True) -> SimulateSummary:
    kind = kind_of(world_cfg)
    resolved = {"world": dump_config(world_cfg), "task": dump_config(task),
                "simulate": {"experiences": experiences, "seed": seed, "policy": policy}}
    write_yaml(run_dir / "config.yaml", resolved, header="# resolved config of this simulate run")
    metadata = run_metadata("simulate", seed, kind.name, yaml_text(resolved, sort_keys=False),
                            policy=policy)
    summary = SimulateSummary(skills=kind.skills, path=run_dir / "experiences.mcap")
    world = kind.make(world_cfg)
    chooser = (ExpertPolicy(kind.expert, world_cfg) if policy == "expert"
               else RandomPolicy(kind.skills, stream_rng(seed, POLICY_STREAM)))
    t0 = time.perf_counter()
    prog = progress_bar("simulate", console, progress, field="rate", remaining=True)
    with LogWriter(summary.path, metadata=metadata, snapshot_schema=kind.snapshot_schema,
                   skills=kind.skills, foxglove=for_world(world_cfg) if foxglove else None) as log, \
            prog:
        sinks = [LogSink(log), _Tally(summary, world, experiences, prog)]
        episode = 0
        while summary.experiences < experiences:
            run_episode(world, task, chooser, episode_rng(seed, episode), index=episode,
                        sinks=sinks, budget=experiences - summary.experiences, seed=seed)
            episode += 1
        summary.episodes = episode
    summary.seconds = time.perf_counter() - t0
    return summary


def outcome_table(summary: SimulateSummary) -> Table:
    t = Table(title="afford simulate")
    t.add_column("metric")
    t.add_column("value", justify="right")
    t.add_row("experiences", str(summary.experiences))
    t.add_row("episodes", str(summary.episodes))
    for a in summary.skills:
        n = summary.outcomes[(a, "success")] + summary.outcomes[(a, "failure")]
        rate = f"{summary.outcomes[(a, 'success')] / n:.1%} of {n}" if n else "-"
        t.add_row(f"{a} success rate", rate)
    t.add_row("total reward", f"{summary.reward:g}")
    if summary.path is not None and summary.path.exists():
        t.add_row("file", str(summary.path))
        t.add_row("file size", f"{summary.path.stat().st_size / 1024:.1f} KiB")
    t.add_row("experiences per second", f"{summary.experiences / max(summary.seconds, 1e-9):.0f}")
    return t
