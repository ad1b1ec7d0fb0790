"""The log records as pydantic models: the one source of the channels' JSON schemas.

Each model states a record's keys, types and the bounds the reader enforces
(:mod:`afford.logs.records`): every number finite and within +-1e15 (``degree`` in [0, 1]),
every count an integer in [0, 2**63), no key besides the schema's. :func:`json_schema` gives the
JSON schema (draft 2020-12) written into every log's MCAP schema record; the records themselves
are checked by the hand-written field checks of :mod:`afford.logs.records`, which are faster than
validating a model per record (tests/test_logs.py checks that the two accept the same records).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from afford.logs.strictjson import MAX_INT, MAX_MAGNITUDE
from afford.types import JSONDict

#: A number of a record: finite, within +-1e15 (MAX_MAGNITUDE).
Number = Annotated[float, Field(ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE, allow_inf_nan=False)]
#: A count (episode, step, seed, length): an integer in [0, 2**63).
Count = Annotated[int, Field(ge=0, lt=MAX_INT)]


def _never_null(schema: JSONDict) -> None:
    """A key that may be absent but is never null: its schema is the value's alone."""
    schema.pop("default", None)
    (value,) = [s for s in schema.pop("anyOf") if s != {"type": "null"}]
    schema.update(value)


def _optional() -> Any:
    """An optional key of :class:`EpisodeRecord` (None: absent; null itself is an error)."""
    return Field(None, json_schema_extra=_never_null)


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, populate_by_name=True)


class ExperienceRecord(_Record):
    """afford experience: one execution of one action"""

    episode: Count
    step: Count
    action: str
    outcome: Literal["success", "failure"]
    degree: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
    reward: Number
    src: dict[str, Any] = Field(description="the world's snapshot before the action")
    dest: dict[str, Any] = Field(description="the world's snapshot after the action")
    t_start: Number
    t_end: Number
    terminated: bool
    truncated: bool
    src_state: str | None = None
    dest_state: str | None = None


class Event(_Record):
    kind: str
    object: dict[str, Any]


class TrajectoryRecord(_Record):
    """afford trajectory: robot pose during one action at the control rate"""

    episode: Count
    step: Count
    action: str
    t: list[Number]
    x: list[Number]
    y: list[Number]
    theta: list[Number]
    events: list[Event] = []


class EpisodeRecord(_Record):
    """afford episode event: start (layout) or end (return, length)"""

    episode: Count
    event: Literal["start", "end"]
    t: Number
    seed: Count | None = _optional()
    layout: dict[str, Any] | None = _optional()
    return_: Number | None = Field(None, alias="return", json_schema_extra=_never_null)
    discounted_return: Number | None = _optional()
    length: Count | None = _optional()
    evaluation: bool | None = _optional()

    @field_validator("seed", "layout", "return_", "discounted_return", "length", "evaluation",
                     mode="before")
    @classmethod
    def _not_null(cls, v: Any) -> Any:
        if v is None:  # given as null (an absent key keeps the default, not validated)
            raise ValueError("expected a value, got null")
        return v


def json_schema(model: type[_Record]) -> JSONDict:
    """The JSON schema of a record model (its docstring is the title)."""
    schema = model.model_json_schema(by_alias=True)
    schema["title"] = (model.__doc__ or model.__name__).strip()
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}
