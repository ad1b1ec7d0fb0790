from __future__ import annotations

import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from afford.tasks import TaskConfig, load_task
from afford.worlds.foraging.config import ForagingConfig, load_world

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
#: The exploration task of ``afford simulate`` (episode rules of exploration runs).
EXPLORE: TaskConfig = load_task(CONFIGS / "tasks" / "forage-explore.yaml")


@pytest.fixture(scope="session")
def foraging() -> ForagingConfig:
    return load_world(CONFIGS / "world" / "foraging.yaml")


@pytest.fixture(scope="session")
def sparse() -> ForagingConfig:
    return load_world(CONFIGS / "world" / "sparse.yaml")


@pytest.fixture(scope="session")
def small_log(tmp_path_factory: pytest.TempPathFactory, foraging: ForagingConfig) -> Path:
    """A small random-policy foraging log shared by tests."""
    from afford.simulate import run_simulate

    d = tmp_path_factory.mktemp("small_log")
    run_simulate(foraging, EXPLORE, d, experiences=150, seed=3, progress=False)
    return d


@pytest.fixture
def sigint_raises() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt during the test, whatever the disposition pytest started
    with. A background job of a non-interactive shell (``pytest &`` in a script, a CI step,
    ``nohup``) starts with SIGINT *ignored*, and afford's log writer keeps an ignored SIGINT
    ignored (afford/logs/writer.py), so a test that sends itself SIGINT would see nothing."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def default_sigint() -> None:
    """``preexec_fn`` of a child process a test interrupts with SIGINT: the default disposition
    (so Python in the child raises KeyboardInterrupt), not the ignored one pytest may have
    inherited (see :func:`sigint_raises`)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def afford_command() -> list[str]:
    """The ``afford`` console script of this interpreter's environment (or ``python -m``)."""
    script = Path(sys.executable).parent / "afford"
    return [str(script)] if script.exists() else [sys.executable, "-m", "afford.cli"]


def cli_env() -> dict[str, str]:
    """Environment of CLI subprocesses: wide, plain output that tests can match line by line."""
    return {**os.environ, "COLUMNS": "250", "NO_COLOR": "1", "TERM": "dumb",
            "PYTHONDONTWRITEBYTECODE": "1"}


#: The episode engine writing straight into a LogWriter (no staged run folder around it), so that
#: what a signal leaves in the file can be read back. Arguments: world config, output folder (the
#: log is FOLDER/experiences.mcap), task config, the writer's flush_every.
ENGINE_UNDER_SIGNAL = """
import sys
from pathlib import Path
from afford.episode import LogSink, run_episode
from afford.logs import LogWriter
from afford.seeds import POLICY_STREAM, episode_rng, stream_rng
from afford.simulate import RandomPolicy
from afford.tasks import load_task
from afford.worlds import kind_of
from afford.worlds.foraging.config import load_world
cfg = load_world(sys.argv[1])
task = load_task(sys.argv[3])
kind = kind_of(cfg)
world = kind.make(cfg)
policy = RandomPolicy(kind.skills, stream_rng(5, POLICY_STREAM))
md = {"afford": {"schema_version": "1", "kind": "simulate", "world": kind.name}}
out = Path(sys.argv[2]) / "experiences.mcap"
try:
    with LogWriter(out, metadata=md, snapshot_schema=kind.snapshot_schema, skills=kind.skills,
                   flush_every=int(sys.argv[4])) as log:
        sink = LogSink(log)
        k = 0
        while True:
            run_episode(world, task, policy, episode_rng(5, k), index=k, sinks=[sink])
            k += 1
except KeyboardInterrupt:
    sys.exit(130)
"""
