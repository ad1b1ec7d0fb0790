"""``afford check-world`` / ``afford.check_world``: every shipped world passes every check, and a
world broken in one way fails exactly the check for it (Gymnasium's ``check_env`` is the model)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import afford
from afford.cli import app
from afford.conditions.features import FeatureLanguage
from afford.worlds.base import Event, SkillResult
from afford.worlds.check import CHECKS, check_world, schema_problems

fake_world = pytest.importorskip("fake_world")
CORRIDOR = fake_world.KIND


def _failed(verdicts: list[Any]) -> set[str]:
    return {v.check for v in verdicts if not v.passed}


@pytest.mark.parametrize("world", ["world/foraging", "world/sparse"])
def test_shipped_foraging_worlds_pass(world: str) -> None:
    res = CliRunner().invoke(app, ["check-world", world, "--episodes", "2", "--skills", "8"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert [ln.split(":")[0].split(None, 1)[1] for ln in lines[:-1]] == list(CHECKS)
    assert all(ln.startswith("ok ") for ln in lines[:-1])
    assert lines[-1] == "world 'foraging': all 7 checks passed"


@pytest.mark.parametrize("world", ["world/minigrid-doorkey", "world/minigrid-fetch"])
def test_shipped_minigrid_worlds_pass(world: str) -> None:
    pytest.importorskip("minigrid", reason="the minigrid extra is not installed")
    res = CliRunner().invoke(app, ["check-world", world, "--episodes", "2", "--skills", "12"])
    assert res.exit_code == 0, res.output


def test_corridor_passes_and_python_api() -> None:
    verdicts = afford.check_world(CORRIDOR)
    assert [v.check for v in verdicts] == list(CHECKS)
    assert _failed(verdicts) == set(), [v.line() for v in verdicts]


def test_unknown_world_is_one_line_error() -> None:
    res = CliRunner().invoke(app, ["check-world", "no-such-world"])
    assert res.exit_code == 2
    assert "WORLD: expected a world config file" in res.output
    assert len(res.output.strip().splitlines()) == 1


# ------------------------------------------------------------------ deliberately broken worlds
class GlobalRng(fake_world.Corridor):
    """Draws its layout from numpy's global RNG instead of the given generator."""

    def reset(self, rng: np.random.Generator, start_holding: bool | float = False) -> Any:
        return super().reset(np.random.default_rng(np.random.randint(1 << 30)), start_holding)


@dataclass  # not frozen
class MutableSnapshot:
    t: float
    seen: Any
    held: Any
    log: list[str]

    def to_dict(self) -> dict[str, Any]:
        return {"t": self.t, "n": len(self.log)}


class SharesState(fake_world.Corridor):
    """Its snapshots hold the world's own list, which grows as the world runs on."""

    def reset(self, rng: np.random.Generator, start_holding: bool | float = False) -> Any:
        self.log: list[str] = []
        super().reset(rng, start_holding)
        return self.snapshot()

    def snapshot(self) -> Any:
        s = super().snapshot()
        return MutableSnapshot(s.t, s.seen, s.held, self.log)

    def run_skill(self, skill: str) -> SkillResult:
        self.log.append(skill)
        return super().run_skill(skill)


def _lossy_from_dict(d: dict[str, Any]) -> Any:
    s = fake_world.CorridorSnapshot.from_dict(d)
    return replace(s, t=s.t + 0.5)


class BadOutcome(fake_world.Corridor):
    def run_skill(self, skill: str) -> SkillResult:
        return dataclasses.replace(super().run_skill(skill), outcome="ok")


class UndeclaredEvent(fake_world.Corridor):
    def run_skill(self, skill: str) -> SkillResult:
        r = super().run_skill(skill)
        return dataclasses.replace(r, events=(Event("vanished", {"id": 1}),))


def _short_row(s: Any) -> list[float]:
    return fake_world._row(s)[:-1]


BROKEN = {
    "determinism": replace(CORRIDOR, make=GlobalRng),
    "immutable snapshots": replace(CORRIDOR, make=SharesState,
                                   snapshot_schema={"type": "object"},
                                   language=FeatureLanguage("corridor", CORRIDOR.language.base.features,
                                                            lambda s: fake_world._row(s)),
                                   snapshot_from_dict=lambda d: d),
    "round trip": replace(CORRIDOR, snapshot_from_dict=_lossy_from_dict),
    "feature row": replace(CORRIDOR, language=FeatureLanguage(
        "corridor", CORRIDOR.language.base.features, _short_row)),
    "outcomes": replace(CORRIDOR, make=BadOutcome),
    "schema": replace(CORRIDOR, snapshot_schema={"type": "object", "required": ["t", "pose"]}),
    "declaration": replace(CORRIDOR, skills=("look", "look")),
}


@pytest.mark.parametrize("check", sorted(BROKEN))
def test_each_check_catches_its_broken_world(check: str) -> None:
    verdicts = check_world(BROKEN[check], fake_world.CorridorConfig())
    failed = _failed(verdicts)
    assert check in failed, [v.line() for v in verdicts]
    line = next(v.line() for v in verdicts if v.check == check)
    assert line.startswith(f"FAIL {check}: ") and "\n" not in line


def test_undeclared_event_fails_outcomes() -> None:
    verdicts = check_world(replace(CORRIDOR, make=UndeclaredEvent), fake_world.CorridorConfig())
    line = next(v.line() for v in verdicts if v.check == "outcomes")
    assert "event 'vanished': not one of the declared events ['grabbed']" in line


def test_a_world_that_raises_is_a_verdict_not_a_crash() -> None:
    class Crashes(fake_world.Corridor):
        def run_skill(self, skill: str) -> SkillResult:
            raise RuntimeError("boom")

    verdicts = check_world(replace(CORRIDOR, make=Crashes), fake_world.CorridorConfig())
    assert _failed(verdicts) == set(CHECKS[1:])
    assert "raised RuntimeError: boom" in verdicts[1].detail


def test_schema_subset() -> None:
    schema = {"type": "object", "required": ["a"],
              "properties": {"a": {"type": "array", "items": {"type": "integer"}},
                             "b": {"enum": ["x", "y"]}}}
    assert schema_problems(schema, {"a": [1, 2], "b": "x"}) is None
    assert schema_problems(schema, {"a": [1, 2.5]}) == "key 'a.1': expected integer, got 2.5"
    assert schema_problems(schema, {"b": "x"}) == "required key 'a' is missing"
    assert schema_problems(schema, {"a": [], "b": "z"}) == "key 'b': expected one of ['x', 'y'], got 'z'"
    assert "not checked" in schema_problems({"type": "object", "minProperties": 1}, {})
