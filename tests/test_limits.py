"""One bound per size, shared by the CLI and the experiment config (afford.constants, issue 20):
``simulate --experiences`` took 10 million while an experiment's log sizes stopped at 1 million."""

from __future__ import annotations

import pytest
from pydantic import BaseModel, ValidationError
from typer.testing import CliRunner

from afford import cli, experiment
from afford import constants as limits

LOG_FIELDS = [
    (experiment.ExplorationConfig, "experiences"),
    (experiment.Figure1Config, "experiences"),
    (experiment.LabellingConfig, "experiences"),
    (experiment.FullConfig, "exploration_experiences"),
    (experiment.FullConfig, "figure1_experiences"),
]


def _le(model: type[BaseModel], name: str) -> int:
    return next(m.le for m in model.model_fields[name].metadata if hasattr(m, "le"))


def test_the_cli_uses_the_shared_bounds() -> None:
    for name in ("MAX_LOG_EXPERIENCES", "MAX_TASK_EXPERIENCES", "MAX_SEEDS", "MAX_SEED"):
        assert getattr(cli, name) == getattr(limits, name), name


@pytest.mark.parametrize(("model", "name"), LOG_FIELDS)
def test_experiment_log_sizes_take_what_simulate_takes(model: type[BaseModel], name: str) -> None:
    assert _le(model, name) == limits.MAX_LOG_EXPERIENCES
    model.model_validate({name: limits.MAX_LOG_EXPERIENCES})
    with pytest.raises(ValidationError):
        model.model_validate({name: limits.MAX_LOG_EXPERIENCES + 1})
    assert str(limits.MAX_LOG_EXPERIENCES) in (model.model_fields[name].description or "")


def test_task_sizes_and_seeds_share_their_bounds() -> None:
    assert _le(experiment.FullConfig, "experiences") == limits.MAX_TASK_EXPERIENCES
    assert _le(experiment.FullConfig, "seeds") == limits.MAX_SEEDS
    assert _le(experiment.ExplorationConfig, "seed") == limits.MAX_SEED


def test_simulate_rejects_one_over_the_shared_bound() -> None:
    r = CliRunner().invoke(cli.app, ["simulate", "--experiences",
                                     str(limits.MAX_LOG_EXPERIENCES + 1)])
    assert r.exit_code != 0
    assert f"--experiences: expected an integer <= {limits.MAX_LOG_EXPERIENCES}," in r.output
