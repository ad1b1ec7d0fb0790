"""``afford simulate``: run exploration episodes in a world and log every experience to MCAP.

The loop reads top to bottom as the paper's discrete event dynamic system: take the source
snapshot, choose an action (random or scripted expert), run the closed-loop controller until it
terminates, take the destination snapshot, compute the forage reward (1 when an object is
picked up), log the experience.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from afford import __version__
from afford.config import WorldConfig, dump_config
from afford.errors import AffordError
from afford.io import write_yaml
from afford.logs import SCHEMA_VERSION, LogWriter
from afford.tasks import FORAGE, TaskConfig, is_terminal, reward_for
from afford.types import ACTIONS, Experience, Rng, Snapshot
from afford.world import World, run_action
from afford.world.expert import expert_action

POLICIES = ("random", "expert")


def new_run_dir(prefix: str, root: Path | str = "runs") -> Path:
    """A fresh folder ``runs/<prefix>-<timestamp>[-k]``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    root = Path(root)
    for k in range(1000):
        d = root / (f"{prefix}-{stamp}" + (f"-{k}" if k else ""))
        if not d.exists():
            d.mkdir(parents=True)
            return d
    raise AffordError(f"{root}: could not create a new run folder")


def episode_rng(seed: int, episode: int) -> Rng:
    """Independent generator per episode, so episode k's layout depends only on (seed, k)."""
    return np.random.default_rng([seed, episode])


def choose(policy: str, snap: Snapshot, cfg: WorldConfig, rng: Rng) -> str:
    if policy == "expert":
        return expert_action(snap, cfg)
    return ACTIONS[int(rng.integers(len(ACTIONS)))]


@dataclass
class SimulateSummary:
    experiences: int = 0
    episodes: int = 0
    seconds: float = 0.0
    physics_steps: int = 0
    outcomes: Counter[tuple[str, str]] = field(default_factory=Counter)
    reward: float = 0.0
    path: Path | None = None


def run_simulate(cfg: WorldConfig, run_dir: Path, experiences: int = 1000, seed: int = 0,
                 policy: str = "random", task: TaskConfig = FORAGE, console: Console | None = None,
                 progress: bool = True) -> SimulateSummary:
    """Run episodes until ``experiences`` experiences are logged to ``run_dir/experiences.mcap``."""
    if policy not in POLICIES:
        raise AffordError(f"--policy: expected one of {list(POLICIES)}, got {policy!r}")
    if experiences < 1:
        raise AffordError(f"--experiences: expected >= 1, got {experiences}")
    console = console or Console()
    run_dir.mkdir(parents=True, exist_ok=True)
    resolved = {"world": dump_config(cfg), "simulate": {"experiences": experiences, "seed": seed,
                                                       "policy": policy}}
    write_yaml(run_dir / "config.yaml", resolved, header="# resolved config of this simulate run")
    metadata = {
        "afford": {"schema_version": SCHEMA_VERSION, "afford_version": __version__,
                   "kind": "simulate", "seed": str(seed), "policy": policy},
        "config": {"yaml": yaml.safe_dump(resolved, sort_keys=False)},
    }
    summary = SimulateSummary(path=run_dir / "experiences.mcap")
    world = World(cfg)
    policy_rng = np.random.default_rng([seed, 2**31 - 1])
    t0 = time.perf_counter()
    prog = Progress(TextColumn("simulate"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[rate]}"), TimeRemainingColumn(), console=console,
                    disable=not progress, transient=True)
    with LogWriter(summary.path, metadata=metadata) as log, prog:
        bar = prog.add_task("simulate", total=experiences, rate="")
        episode = 0
        while summary.experiences < experiences:
            snap = world.reset(episode_rng(seed, episode))
            log.episode({"episode": episode, "event": "start", "t": world.t, "seed": seed,
                         "layout": world.layout()})
            ret = 0.0
            step = 0
            terminated = truncated = False
            while not (terminated or truncated) and summary.experiences < experiences:
                action = choose(policy, snap, cfg, policy_rng)
                res = run_action(world, action)
                dest = world.snapshot()
                reward = reward_for(task, res, world.objects, world.held)
                terminated = cfg.episode.terminate_when_holding and is_terminal(task, world.held)
                truncated = not terminated and step + 1 >= cfg.episode.max_actions
                exp = Experience(episode=episode, step=step, action=action, outcome=res.outcome,
                                 degree=res.degree, reward=reward, src=snap, dest=dest,
                                 t_start=res.t_start, t_end=res.t_end, terminated=terminated,
                                 truncated=truncated)
                log.trajectory(episode, step, action, res.trace)
                log.experience(exp)
                summary.outcomes[(action, res.outcome)] += 1
                summary.experiences += 1
                summary.reward += reward
                ret += reward
                step += 1
                snap = dest
                if summary.experiences % 50 == 0 or summary.experiences == experiences:
                    el = time.perf_counter() - t0
                    prog.update(bar, completed=summary.experiences,
                                rate=f"{summary.experiences / max(el, 1e-9):.0f} exp/s")
            log.episode({"episode": episode, "event": "end", "t": world.t, "return": ret,
                         "length": step})
            summary.physics_steps += world.physics_steps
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
    for a in ACTIONS:
        n = summary.outcomes[(a, "success")] + summary.outcomes[(a, "failure")]
        rate = f"{summary.outcomes[(a, 'success')] / n:.1%} of {n}" if n else "-"
        t.add_row(f"{a} success rate", rate)
    t.add_row("total reward", f"{summary.reward:g}")
    if summary.path is not None and summary.path.exists():
        t.add_row("file", str(summary.path))
        t.add_row("file size", f"{summary.path.stat().st_size / 1024:.1f} KiB")
    t.add_row("experiences per second", f"{summary.experiences / max(summary.seconds, 1e-9):.0f}")
    return t
