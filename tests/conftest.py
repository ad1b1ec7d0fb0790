from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from afford.tasks import TaskConfig, load_task
from afford.worlds.foraging.config import WorldConfig, load_world

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
#: The exploration task of ``afford simulate`` (episode rules of exploration runs).
EXPLORE: TaskConfig = load_task(CONFIGS / "tasks" / "explore.yaml")


@pytest.fixture(scope="session")
def foraging() -> WorldConfig:
    return load_world(CONFIGS / "world" / "foraging.yaml")


@pytest.fixture(scope="session")
def sparse() -> WorldConfig:
    return load_world(CONFIGS / "world" / "sparse.yaml")


@pytest.fixture(scope="session")
def small_log(tmp_path_factory: pytest.TempPathFactory, foraging: WorldConfig) -> Path:
    """A small random-policy foraging log shared by tests."""
    from afford.simulate import run_simulate

    d = tmp_path_factory.mktemp("small_log")
    run_simulate(foraging, EXPLORE, d, experiences=150, seed=3, progress=False)
    return d


def afford_command() -> list[str]:
    """The ``afford`` console script of this interpreter's environment (or ``python -m``)."""
    script = Path(sys.executable).parent / "afford"
    return [str(script)] if script.exists() else [sys.executable, "-m", "afford.cli"]


def cli_env() -> dict[str, str]:
    """Environment of CLI subprocesses: wide, plain output that tests can match line by line."""
    return {**os.environ, "COLUMNS": "250", "NO_COLOR": "1", "TERM": "dumb",
            "PYTHONDONTWRITEBYTECODE": "1"}
