"""Expert and discretized representations on hand-made snapshots; representation specs."""

from __future__ import annotations

import pytest

from afford.errors import AffordError
from afford.policy.states import Representation, build_representation, parse_spec
from afford.worlds.foraging import KIND
from afford.worlds.foraging.config import ForagingConfig, GripperConfig
from afford.worlds.foraging.representations import (
    EXPERT_STATES,
    DiscretizedRepresentation,
    ExpertRepresentation,
)
from afford.worlds.foraging.types import HeldObject, Pose, SeenObject, Snapshot


def parse_representation(spec: str, world: ForagingConfig,
                         acquired: Representation | None = None) -> Representation:
    return build_representation(spec, KIND, world, acquired=acquired)



def obj(
    size: float, distance: float, color: str = "red", shape: str = "circle", i: int = 1
) -> SeenObject:
    return SeenObject(id=i, color=color, shape=shape, size=size, distance=distance, bearing=0.1)


def snap(*visible: SeenObject, held: HeldObject | None = None) -> Snapshot:
    return Snapshot(
        t=0.0,
        pose=Pose(0.0, 0.0, 0.0),
        sonar=(1000.0,) * 8,
        holding=held is not None,
        held=held,
        visible=tuple(sorted(visible, key=lambda o: o.distance)),
    )


WORLD = ForagingConfig()  # gripper.max_size = 250, gripper.reach = 500


@pytest.mark.parametrize(
    ("snapshot", "expected"),
    [
        (snap(), "nothing_visible"),
        (snap(obj(300, 100)), "large_visible"),
        (snap(obj(300, 900)), "large_visible"),
        (snap(obj(200, 900)), "small_far"),
        (snap(obj(200, 400)), "small_reach"),
        (snap(obj(250, 500)), "small_reach"),  # limits are inclusive (Table 1: <=)
        (snap(obj(250.1, 500)), "large_visible"),
        (snap(obj(250, 500.1)), "small_far"),
        (snap(obj(300, 300), obj(100, 400, i=2)), "large_visible"),  # only the closest counts
        (snap(obj(100, 400), held=HeldObject(9, "blue", "square", 120)), "holding"),
        (snap(held=HeldObject(9, "blue", "square", 120)), "holding"),
    ],
)
def test_expert_labels(snapshot: Snapshot, expected: str) -> None:
    rep = ExpertRepresentation(WORLD)
    assert rep.name == "expert"
    assert rep.label(snapshot) == expected
    assert expected in EXPERT_STATES


def test_expert_uses_world_gripper_limits() -> None:
    world = ForagingConfig(gripper=GripperConfig(max_size=150, reach=1000))
    rep = ExpertRepresentation(world)
    assert rep.label(snap(obj(200, 400))) == "large_visible"
    assert rep.label(snap(obj(100, 900))) == "small_reach"
    assert rep.labels([snap(), snap(obj(100, 1200))]) == ["nothing_visible", "small_far"]


def test_discretized_labels() -> None:
    rep = DiscretizedRepresentation(10)
    assert rep.name == "discretized:10"
    assert rep.label(snap(obj(245, 513))) == "h=-|x=red,circle,s24,d51"
    assert rep.label(snap()) == "h=-|x=-"
    held = HeldObject(3, "green", "triangle", 199.9)
    s = snap(obj(100, 20, "blue", "square"), obj(300, 900, i=2), held=held)
    assert rep.label(s) == "h=green,triangle,s19|x=blue,square,s10,d2"
    assert rep.label(snap(held=held)) == "h=green,triangle,s19|x=-"
    # bin k covers [k N, (k + 1) N)
    assert DiscretizedRepresentation(100).label(snap(obj(200, 99.99))) == "h=-|x=red,circle,s2,d0"
    assert DiscretizedRepresentation(1).label(snap(obj(245.7, 513.2))).endswith("s245,d513")
    assert DiscretizedRepresentation(2.5).name == "discretized:2.5"


def test_discretized_finer_bins_separate_more() -> None:
    shots = [snap(obj(200 + k, 400 + 7 * k)) for k in range(40)]
    n = {w: len(set(DiscretizedRepresentation(w).labels(shots))) for w in (1, 10, 50, 100)}
    assert n[1] == 40 and n[1] >= n[10] >= n[50] >= n[100] and n[100] == 3  # d4, d5, d6


def test_bad_bin_width() -> None:
    with pytest.raises(ValueError, match="bin_mm"):
        DiscretizedRepresentation(0)


class _Acquired(Representation):
    name = "acquired"

    def label(self, snapshot: Snapshot) -> str:
        return "11110011"


def test_parse_representation() -> None:
    assert isinstance(parse_representation("expert", WORLD), ExpertRepresentation)
    rep = parse_representation("discretized:50", WORLD)
    assert isinstance(rep, DiscretizedRepresentation) and rep.bin_mm == 50
    assert parse_spec("discretized:0.5", ("acquired", "discretized")) == ("discretized", "0.5")
    acq = _Acquired()
    assert parse_representation("acquired", WORLD, acquired=acq) is acq
    with pytest.raises(AffordError, match="'acquired'"):
        parse_representation("acquired", WORLD)


@pytest.mark.parametrize(
    "spec",
    [
        "",
        "foo",
        "discretized",
        "discretized:",
        "discretized:0",
        "discretized:-5",
        "discretized:abc",
        "discretized:nan",
        "discretized:inf",
        "expert:3",
        "Expert",
    ],
)
def test_parse_rejects_bad_specs(spec: str) -> None:
    with pytest.raises(AffordError) as info:
        parse_representation(spec, WORLD)
    msg = str(info.value)
    assert "\n" not in msg
    assert "expected 'acquired', 'expert' or 'discretized:N'" in msg and repr(spec) in msg
    assert msg.startswith("representation: ")
