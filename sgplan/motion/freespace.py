"""Free space of the execution semantics: traversable places minus obstacle disks.

An obstacle is an object's disk (radius + robot radius; carried objects excluded) or the hazard
disk of a suspicious object that is not yet safe (hazard radius, no robot radius). Forbidden
places are excluded by their interior. Disks are polygons that *circumscribe* the true circle
(plus a micrometre) so that anything outside the polygon is outside the circle, whatever
tolerance a verifier uses.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.problem import Robot
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]

QUAD_SEGS = 8  # 32-gon: coarse enough for fast unions, inflated below to stay conservative
EPS = 1e-6
FORBIDDEN_PAD = 1e-7  # keep paths off a forbidden border by a hair: "entering" is strict


def disk(xy: XY, radius: float) -> Polygon:
    """A polygon containing the closed disk of `radius` around `xy` (circumscribed)."""
    r = radius / math.cos(math.pi / (4 * QUAD_SEGS)) + EPS
    return Point(xy).buffer(r, quad_segs=QUAD_SEGS)


@dataclass(frozen=True)
class Obstacle:
    """One disk that blocks motion; `hazard` marks a suspicious object's hazard disk."""

    id: str
    xy: XY
    radius: float  # the true (un-inflated) radius the robot centre must stay out of
    hazard: bool

    @property
    def polygon(self) -> Polygon:
        return disk(self.xy, self.radius)


def hazard_obstacles(scene: SceneGraph, hazards: Mapping[str, float]) -> list[Obstacle]:
    return [Obstacle(oid, scene.object(oid).xy, float(r), True) for oid, r in sorted(hazards.items()) if r > 0]


def object_obstacles_near(
    scene: SceneGraph, robot: Robot, geom: BaseGeometry, carried: frozenset[str] = frozenset()
) -> list[Obstacle]:
    """Object disks (grown by the robot radius) that intersect `geom`."""
    return [
        Obstacle(o.id, o.xy, o.radius + robot.radius, False)
        for o in scene.objects_intersecting(geom, margin=robot.radius + 2 * EPS)
        if o.id not in carried
    ]


def union_of(obstacles: Iterable[Obstacle]) -> BaseGeometry:
    polys = [o.polygon for o in obstacles]
    return shapely.union_all(polys) if polys else Polygon()


def point_free(
    scene: SceneGraph,
    robot: Robot,
    xy: XY,
    *,
    hazards: Mapping[str, float],
    carried: frozenset[str] = frozenset(),
    forbidden: frozenset[str] = frozenset(),
) -> bool:
    """The execution-semantics test for one robot position, on the full scene."""
    x, y = float(xy[0]), float(xy[1])
    places = scene.places_at(x, y)
    if not any(p.traversable for p in places):
        return False
    pt = Point(x, y)
    for p in places:
        if p.id in forbidden and p.polygon.buffer(FORBIDDEN_PAD).contains(pt):
            return False
    for oid, r in hazards.items():
        if r > 0 and math.dist(scene.object(oid).xy, (x, y)) <= r + 2 * EPS:
            return False
    for o in scene.objects_intersecting(pt, margin=robot.radius + 2 * EPS):
        if o.id not in carried and math.dist(o.xy, (x, y)) <= o.radius + robot.radius + 2 * EPS:
            return False
    return True
