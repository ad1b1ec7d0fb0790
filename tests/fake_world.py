"""A tiny two-skill world written only for the tests, with no foraging code involved.

A corridor of cells 0..9; the agent stands at cell 0 and sees one token somewhere along it.
Skills:

- ``look`` — re-draws which token is in view (the corridor holds several; each look shows the
  next one in a cyclic order drawn at reset); fails when the corridor is empty;
- ``grab`` — takes the token in view iff it is within reach (distance <= 3) and light
  (weight <= 2) and nothing is held; success = holding a token afterwards.

With ``time_limit`` the world ends an episode itself after that many skills, as a truncation
(Gymnasium's ``truncated``). Its feature language has a boolean, two numbers, a categorical colour of the token in view and
of the held token, and the relational feature ``same_color`` (held colour == colour in view).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field

from afford.conditions.features import Feature, FeatureLanguage, Relation
from afford.config import StrictModel
from afford.types import JSONDict
from afford.worlds.base import Event, SkillResult, WorldKind
from afford.worlds.representation import Representation

COLORS = ("red", "blue")
SKILLS = ("look", "grab")


class CorridorConfig(StrictModel):
    kind: Literal["corridor"] = "corridor"
    name: str = "corridor"
    tokens: int = Field(4, ge=0, le=20)
    #: the world's own time limit in skill executions (its ``world_truncated``); None: none
    time_limit: int | None = Field(None, ge=1, le=1000)


@dataclass(frozen=True)
class Token:
    id: int
    color: str
    weight: float
    distance: float

    def layout(self) -> JSONDict:
        return {"id": self.id, "color": self.color, "weight": self.weight,
                "x": self.distance, "y": 0.0, "angle": 0.0}


@dataclass(frozen=True)
class CorridorSnapshot:
    t: float
    seen: Token | None
    held: Token | None

    def to_dict(self) -> JSONDict:
        return {"t": self.t, "seen": None if self.seen is None else self.seen.layout(),
                "held": None if self.held is None else self.held.layout()}

    @staticmethod
    def from_dict(d: JSONDict) -> CorridorSnapshot:
        def tok(x: Any) -> Token | None:
            if x is None:
                return None
            return Token(int(x["id"]), str(x["color"]), float(x["weight"]), float(x["x"]))

        return CorridorSnapshot(float(d["t"]), tok(d["seen"]), tok(d["held"]))


class Corridor:
    """The running corridor world (implements afford.worlds.base.World)."""

    def __init__(self, cfg: CorridorConfig) -> None:
        self.cfg = cfg
        self.t = 0.0
        self.physics_steps = 0
        self.tokens: list[Token] = []
        self.order: list[int] = []
        self.k = 0
        self.holding: Token | None = None

    def reset(self, rng: np.random.Generator, start_holding: bool | float = False) -> Any:
        self.t, self.physics_steps, self.k, self.holding = 0.0, 0, 0, None
        self.tokens = [Token(i, COLORS[int(rng.integers(2))], float(rng.integers(1, 5)),
                             float(rng.integers(1, 8))) for i in range(self.cfg.tokens)]
        self.order = [int(i) for i in rng.permutation(len(self.tokens))]
        if not isinstance(start_holding, bool):
            start_holding = bool(rng.random() < start_holding)
        if start_holding:
            self.holding = Token(99, COLORS[int(rng.integers(2))], 1.0, 0.0)
        return self.snapshot()

    def _seen(self) -> Token | None:
        left = [self.tokens[i] for i in self.order if self.tokens[i] is not None]
        return left[self.k % len(left)] if left else None

    def snapshot(self) -> CorridorSnapshot:
        return CorridorSnapshot(round(self.t, 6), self._seen(), self.holding)

    def run_skill(self, skill: str) -> SkillResult:
        t0 = self.t
        self.t += 1.0
        self.physics_steps += 1
        events: tuple[Event, ...] = ()
        if skill == "look":
            self.k += 1
            outcome = "success" if self._seen() is not None else "failure"
        elif skill == "grab":
            x = self._seen()
            if self.holding is None and x is not None and x.distance <= 3 and x.weight <= 2:
                self.holding = x
                self.tokens = [t for t in self.tokens if t.id != x.id]
                self.order = [i for i in range(len(self.tokens))]
                events = (Event("grabbed", x.layout()),)
            outcome = "success" if self.holding is not None else "failure"
        else:
            raise ValueError(f"skill: expected one of {SKILLS}, got {skill!r}")
        trace = [(t0, 0.0, 0.0, 0.0), (self.t, 0.0, 0.0, 0.0)]
        limit = self.cfg.time_limit
        return SkillResult(skill, outcome, 1.0 if outcome == "success" else 0.0, t0, self.t,
                           events, trace,
                           world_truncated=limit is not None and self.physics_steps >= limit)

    def held_object(self) -> JSONDict | None:
        return None if self.holding is None else self.holding.layout()

    def layout(self) -> JSONDict:
        return {"tokens": [t.layout() for t in self.tokens],
                "held": None if self.holding is None else self.holding.layout()}


_NAN = float("nan")


def _row(s: CorridorSnapshot) -> list[float]:
    x, h = s.seen, s.held
    return [1.0 if x is not None else 0.0,
            x.distance if x is not None else _NAN,
            x.weight if x is not None else _NAN,
            float(COLORS.index(x.color)) if x is not None else _NAN,
            1.0 if h is not None else 0.0,
            float(COLORS.index(h.color)) if h is not None else _NAN]


LANGUAGE = FeatureLanguage(
    "corridor",
    (Feature("seen", "bool", "a token is in view", "{name}(x)"),
     Feature("distance", "num", "cells to the token", "{name}(x)", unit="cells"),
     Feature("weight", "num", "the token's weight", "{name}(x)", unit="kg"),
     Feature("color", "cat", "colour of the token in view", "{name}(x)", COLORS),
     Feature("holding", "bool", "a token is held"),
     Feature("held_color", "cat", "colour of the held token", "{name}", COLORS)),
    _row,
    relations=(Relation("same_color", "held_color", "color", "held colour == colour of x",
                        "same_color(held, x)"),),
)


class NaiveRepresentation(Representation):
    """A comparison representation of the corridor: the token's distance in cells."""

    name = "naive"

    def label(self, snapshot: Any) -> str:
        x = snapshot.seen
        return "held" if snapshot.held is not None else ("none" if x is None else f"d{int(x.distance)}")


def _naive(arg: str | None, cfg: Any) -> Representation:
    if arg is not None:
        raise ValueError("naive takes no argument")
    return NaiveRepresentation()


KIND = WorldKind(
    name="corridor",
    config=CorridorConfig,
    make=Corridor,
    skills=SKILLS,
    language=LANGUAGE,
    snapshot_from_dict=CorridorSnapshot.from_dict,
    snapshot_schema={"type": "object", "required": ["t", "seen", "held"]},
    object_properties={"color": COLORS, "weight": None},
    events=("grabbed",),
    representations={"naive": _naive},
)
