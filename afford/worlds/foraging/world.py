"""The foraging world behind afford's world interface (:class:`afford.worlds.base.World`).

:class:`ForagingWorld` is the pymunk arena (:mod:`.arena`) plus ``run_skill``, which runs one of
the four skills (:mod:`.skills`) and reports what it did to objects as events: ``picked`` (the
object grasped) and ``dropped`` (the object put down, with the pose where it now lies).
"""

from __future__ import annotations

from afford.types import JSONDict
from afford.worlds.base import Event, SkillResult
from afford.worlds.foraging.arena import Arena
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.skills import run_action


class ForagingWorld(Arena):
    """The pymunk foraging world with the world interface's ``run_skill`` / ``held_object``."""

    def __init__(self, cfg: ForagingConfig) -> None:
        super().__init__(cfg)

    def run_skill(self, skill: str) -> SkillResult:
        res = run_action(self, skill)
        events: list[Event] = []
        if res.picked is not None and self.held is not None:
            events.append(Event("picked", self.held.layout()))
        if res.dropped is not None and res.dropped in self.objects:
            events.append(Event("dropped", self.objects[res.dropped].layout()))
        return SkillResult(skill=res.action, outcome=res.outcome, degree=res.degree,
                           t_start=res.t_start, t_end=res.t_end, events=tuple(events),
                           trace=res.trace)

    def held_object(self) -> JSONDict | None:
        return self.held.layout() if self.held is not None else None
