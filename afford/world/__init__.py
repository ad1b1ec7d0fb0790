"""The simulated foraging world (pymunk): arena, robot, objects, sensors and actions."""

from afford.world.actions import ActionResult, run_action
from afford.world.arena import World
from afford.world.objects import WorldObject

__all__ = ["ActionResult", "World", "WorldObject", "run_action"]
