"""Free space of the execution semantics: traversable places minus obstacles.

Obstacles, each a shape the robot centre keeps a clearance from:
- an object: its footprint polygon (clearance robot radius) or, without one, its position
  (clearance radius + robot radius); only objects that reach below `robot.height`; carried
  objects excluded; a moved object is the same shape translated to where it stands now;
- a piece of the problem's mesh cut to the robot's height band (clearance robot radius);
- the hazard disk of a suspicious object that is not yet safe (hazard radius around its position).
Forbidden places are excluded by their interior. Grown shapes are polygons that *contain* the
true clearance region (circumscribed arcs plus a micrometre), so anything outside the polygon
is outside the region, whatever tolerance a verifier uses.

This module is the one producer of obstacle geometry: the motion level, the pose streams, the
verifier and the renderer all take their obstacles from here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property

import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.problem import Robot
from sgplan.scene.model import SceneGraph, SceneObject

XY = tuple[float, float]

QUAD_SEGS = 8  # 32-gon: coarse enough for fast unions, inflated below to stay conservative
EPS = 1e-6
FORBIDDEN_PAD = 1e-7  # keep paths off a forbidden border by a hair: "entering" is strict
MESH_PREFIX = "mesh:"  # ids of mesh pieces, "mesh:0", ...; `Obstacle.fixed` tells them from objects


def _grown(radius: float) -> float:
    return radius / math.cos(math.pi / (4 * QUAD_SEGS)) + EPS


def disk(xy: XY, radius: float) -> Polygon:
    """A polygon containing the closed disk of `radius` around `xy` (circumscribed)."""
    return Point(xy).buffer(_grown(radius), quad_segs=QUAD_SEGS)


@dataclass(frozen=True)
class Obstacle:
    """A shape the robot centre must keep `radius` away from.

    `footprint` is the shape (None: the point `xy`); `hazard` marks a suspicious object's hazard
    disk, `fixed` a piece of the mesh (never inspected, never moved, no scene object).
    """

    id: str
    xy: XY
    radius: float  # the true (un-inflated) clearance
    hazard: bool
    footprint: Polygon | None = None
    fixed: bool = False

    @property
    def shape(self) -> BaseGeometry:
        return Point(self.xy) if self.footprint is None else self.footprint

    @cached_property
    def polygon(self) -> Polygon:
        """A polygon containing every point closer than `radius` to the shape."""
        if self.footprint is None:
            return disk(self.xy, self.radius)
        return self.footprint.buffer(_grown(self.radius), quad_segs=QUAD_SEGS)

    def hits(self, xy: XY) -> bool:
        """Whether the robot centre at `xy` is too close (contact within 2 EPS counts)."""
        if self.footprint is None:
            return math.dist(self.xy, xy) <= self.radius + 2 * EPS
        return bool(shapely.dwithin(self.footprint, Point(xy), self.radius + 2 * EPS))


def object_obstacle(obj: SceneObject, robot: Robot, xy: XY | None = None) -> Obstacle | None:
    """The obstacle of `obj` standing at `xy` (default: its scene position); None if it is
    entirely above the robot's height band."""
    if not obj.blocks_below(robot.height):
        return None
    where = obj.xy if xy is None else (float(xy[0]), float(xy[1]))
    return Obstacle(obj.id, where, obj.clearance(robot.radius), False, footprint=obj.footprint_at(where))


def mesh_obstacles(scene: SceneGraph, robot: Robot, geom: BaseGeometry | None = None) -> list[Obstacle]:
    """The scene's mesh pieces (all, or those within the robot radius of `geom`)."""
    if geom is None:
        idx = range(len(scene.mesh_obstacles))
    else:
        idx = sorted(scene.mesh_tree.query(geom, predicate="dwithin", distance=robot.radius + 2 * EPS))
    return [_mesh_obstacle(scene, int(k), robot) for k in idx]


def _mesh_obstacle(scene: SceneGraph, k: int, robot: Robot) -> Obstacle:
    poly = scene.mesh_obstacles[k]
    c = poly.representative_point()
    return Obstacle(f"{MESH_PREFIX}{k}", (c.x, c.y), robot.radius, False, footprint=poly, fixed=True)


def scene_obstacles(scene: SceneGraph, robot: Robot) -> list[Obstacle]:
    """Every static obstacle of the scene for this robot: objects at their positions, mesh."""
    objs = [object_obstacle(o, robot) for o in scene.objects]
    return [ob for ob in objs if ob is not None] + mesh_obstacles(scene, robot)


def hazard_obstacles(scene: SceneGraph, hazards: Mapping[str, float], moved: Mapping[str, XY] = {}) -> list[Obstacle]:
    """Hazard disks around the (current) positions of the given suspicious objects."""
    return [
        Obstacle(oid, moved.get(oid, scene.object(oid).xy), float(r), True)
        for oid, r in sorted(hazards.items())
        if r > 0
    ]


def obstacles_near(
    scene: SceneGraph,
    robot: Robot,
    geom: BaseGeometry,
    carried: frozenset[str] = frozenset(),
    moved: Mapping[str, XY] = {},
) -> list[Obstacle]:
    """Object and mesh obstacles whose clearance region meets `geom`.

    `moved` maps objects that no longer stand at their scene position to where they are now.
    """
    margin = robot.radius + 2 * EPS
    out = []
    for o in scene.objects_intersecting(geom, margin=margin):
        if o.id not in carried and o.id not in moved:
            ob = object_obstacle(o, robot)
            if ob is not None:
                out.append(ob)
    for oid, xy in sorted(moved.items()):
        ob = None if oid in carried else object_obstacle(scene.object(oid), robot, xy)
        if ob is not None and ob.polygon.intersects(geom):
            out.append(ob)
    return out + mesh_obstacles(scene, robot, geom)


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
    moved: Mapping[str, XY] = {},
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
    if _in_hazard(scene, hazards, moved, (x, y)):
        return False
    return not any(ob.hits((x, y)) for ob in obstacles_near(scene, robot, pt, carried, moved))


def _in_hazard(scene: SceneGraph, hazards: Mapping[str, float], moved: Mapping[str, XY], xy: XY) -> bool:
    """`Obstacle.hits` for each of `hazard_obstacles`' disks, without building and sorting them
    on every call: pose streams test hundreds of candidate points per move."""
    return any(r > 0 and math.dist(moved.get(oid, scene.object(oid).xy), xy) <= float(r) + 2 * EPS for oid, r in hazards.items())
