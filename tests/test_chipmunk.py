"""The foraging world steps its physics through pymunk's public ``Space.step`` (issue 23: a
private-API shortcut stays only with a measured >= 20 % on the whole command; the direct
``cpSpaceStep`` call measured no faster, bench/chipmunk_step.py)."""

from __future__ import annotations

from typing import Any

import pymunk
import pytest

from afford.worlds.foraging import chipmunk as cp


def test_the_physics_step_is_pymunks_public_one(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[float] = []
    public = pymunk.Space.step

    def counted(self: pymunk.Space, dt: float) -> Any:
        calls.append(dt)
        return public(self, dt)

    monkeypatch.setattr(pymunk.Space, "step", counted)
    space = pymunk.Space()
    body = pymunk.Body(1.0, 1.0)
    body.velocity = (10.0, 0.0)
    space.add(body)
    cp.step(space, 0.02, 5)
    assert calls == [0.02] * 5
    assert body.position.x == pytest.approx(1.0)
