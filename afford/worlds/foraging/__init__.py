"""The foraging world of the paper (section 4): a pymunk arena, a differential-drive robot with a
camera, sonar and a gripper, objects of random colour, shape and size, and four skills
(find, goto, pick, drop). docs/foraging.md describes it; this module declares it to afford.

Modules: :mod:`.config` (the YAML model), :mod:`.arena` (physics and sensors), :mod:`.objects`,
:mod:`.skills` (the closed-loop controllers), :mod:`.world` (the world interface),
:mod:`.language` (the feature language), :mod:`.representations` (expert, discretized),
:mod:`.expert` (scripted expert), :mod:`.observation` (Gymnasium), :mod:`.drawing` (replay).
"""

from __future__ import annotations

from typing import Any

from afford.worlds.base import WorldKind
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.expert import expert_action
from afford.worlds.foraging.language import LANGUAGE
from afford.worlds.foraging.observation import OBSERVATION
from afford.worlds.foraging.representations import REPRESENTATIONS
from afford.worlds.foraging.types import COLORS, SHAPES, SKILLS, Snapshot
from afford.worlds.foraging.world import ForagingWorld

_NUM = {"type": "number"}
_POSE = {"type": "object", "required": ["x", "y", "theta"],
         "properties": {"x": _NUM, "y": _NUM, "theta": _NUM}}
_SEEN = {"type": "object", "required": ["id", "color", "shape", "size", "distance", "bearing"],
         "properties": {"id": {"type": "integer"}, "color": {"type": "string"},
                        "shape": {"type": "string"}, "size": _NUM, "distance": _NUM, "bearing": _NUM}}
_HELD = {"type": ["object", "null"],
         "properties": {"id": {"type": "integer"}, "color": {"type": "string"},
                        "shape": {"type": "string"}, "size": _NUM}}
#: JSON schema of a logged foraging snapshot (``Snapshot.to_dict``).
SNAPSHOT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["t", "pose", "sonar", "holding", "held", "visible"],
    "properties": {"t": _NUM, "pose": _POSE, "sonar": {"type": "array", "items": _NUM},
                   "holding": {"type": "boolean"}, "held": _HELD,
                   "visible": {"type": "array", "items": _SEEN}},
}


def _drawing() -> Any:
    try:
        from afford.worlds.foraging.drawing import DRAWING
    except ImportError:  # pragma: no cover - replay draws nothing world-specific then
        return None
    return DRAWING


KIND = WorldKind(
    name="foraging",
    config=ForagingConfig,
    make=ForagingWorld,
    skills=SKILLS,
    language=LANGUAGE,
    snapshot_from_dict=Snapshot.from_dict,
    snapshot_schema=SNAPSHOT_SCHEMA,
    object_properties={"color": COLORS, "shape": SHAPES, "size": None},
    events=("picked", "dropped"),
    expert=expert_action,
    representations=REPRESENTATIONS,
    observation=OBSERVATION,
    drawing=_drawing(),
    description="the paper's pymunk foraging arena (find, goto, pick, drop)",
    exploration_task="tasks/forage-explore",
    task="tasks/forage",
)

__all__ = ["KIND", "ForagingWorld", "ForagingConfig"]
