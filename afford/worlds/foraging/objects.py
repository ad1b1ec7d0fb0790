"""World objects: small classes holding colour, shape, size and pose, and their pymunk shapes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymunk

from afford.worlds.foraging.types import HeldObject

#: Collision categories (bit masks) for shape filters.
CAT_ROBOT = 0b001
CAT_OBJECT = 0b010
CAT_WALL = 0b100


def triangle_vertices(side: float) -> list[tuple[float, float]]:
    """Equilateral triangle with the given side, centred on its centroid."""
    r = side / math.sqrt(3.0)  # circumradius
    return [(r * math.cos(a), r * math.sin(a)) for a in (math.pi / 2, math.pi / 2 + 2 * math.pi / 3,
                                                          math.pi / 2 + 4 * math.pi / 3)]


#: (cos, sin) of the 24 outline points of a circle, k * 15 degrees (computed once).
_CIRCLE_24 = tuple((math.cos(2 * math.pi * k / 24), math.sin(2 * math.pi * k / 24))
                   for k in range(24))


@dataclass
class WorldObject:
    """A pickable (or too large to pick) object lying in the arena.

    ``size`` is the diameter of a circle, the side of a square or of an equilateral triangle (mm).
    """

    id: int
    color: str
    shape: str
    size: float
    x: float
    y: float
    angle: float = 0.0
    body: pymunk.Body | None = field(default=None, repr=False)
    pm_shape: pymunk.Shape | None = field(default=None, repr=False)
    #: query filter that skips this object's own shape (occlusion tests of the camera)
    sight_filter: pymunk.ShapeFilter = field(default=pymunk.ShapeFilter(mask=CAT_OBJECT),
                                             repr=False, compare=False)

    @property
    def radius(self) -> float:
        """Radius of the bounding circle, mm."""
        if self.shape == "circle":
            return self.size / 2.0
        if self.shape == "square":
            return self.size / math.sqrt(2.0)
        return self.size / math.sqrt(3.0)

    def make_shape(self) -> tuple[pymunk.Body, pymunk.Shape]:
        """Create a static pymunk body + shape at the object's pose."""
        body = pymunk.Body(body_type=pymunk.Body.STATIC)
        body.position = (self.x, self.y)
        body.angle = self.angle
        if self.shape == "circle":
            shape: pymunk.Shape = pymunk.Circle(body, self.size / 2.0)
        elif self.shape == "square":
            shape = pymunk.Poly.create_box(body, (self.size, self.size))
        elif self.shape == "triangle":
            shape = pymunk.Poly(body, triangle_vertices(self.size))
        else:  # validated in config; defensive
            raise ValueError(f"object shape: expected circle, square or triangle, got {self.shape!r}")
        shape.friction = 0.8
        shape.elasticity = 0.0
        # each object in a group of its own: sight_filter finds the *other* objects on a line
        shape.filter = pymunk.ShapeFilter(group=self.id + 1, categories=CAT_OBJECT)
        self.sight_filter = pymunk.ShapeFilter(group=self.id + 1, mask=CAT_OBJECT)
        shape.object_id = self.id  # type: ignore[attr-defined]
        self.body, self.pm_shape = body, shape
        return body, shape

    def outline(self) -> list[tuple[float, float]]:
        """World-frame outline polygon (for drawing); circles approximated by 24 points."""
        if self.shape == "circle":
            r = self.size / 2.0
            return [(self.x + r * c, self.y + r * s) for c, s in _CIRCLE_24]
        if self.shape == "square":
            h = self.size / 2.0
            local = [(-h, -h), (h, -h), (h, h), (-h, h)]
        else:
            local = triangle_vertices(self.size)
        c, s = math.cos(self.angle), math.sin(self.angle)
        return [(self.x + c * px - s * py, self.y + s * px + c * py) for px, py in local]

    def as_held(self) -> HeldObject:
        return HeldObject(id=self.id, color=self.color, shape=self.shape, size=self.size)

    def layout(self) -> dict[str, float | int | str]:
        return {"id": self.id, "color": self.color, "shape": self.shape, "size": self.size,
                "x": self.x, "y": self.y, "angle": self.angle}
