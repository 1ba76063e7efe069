"""The robot and free space of the execution semantics: traversable places minus obstacles.

A leaf of the package (it imports only the scene model): the planner, the problem's start
check and the verifier all take the robot and these rules from here, and none of them from
each other.

Obstacles, each a shape the robot centre keeps a clearance from:
- an object: its footprint polygon (clearance robot radius) or, without one, its position
  (clearance radius + robot radius); only objects that reach below `robot.height`; carried
  objects excluded; a moved object is the same shape translated to where it stands now;
- a piece of the problem's mesh cut to the robot's height band (clearance robot radius);
- the hazard disk of a suspicious object that is not yet safe (hazard radius around its position).
Forbidden places are excluded by their interior.

The margin policy. The semantics lets the robot centre touch a clearance boundary: a point
violates an obstacle only when closer to its shape than the clearance, less the verifier's
tolerance (`too_close(d, clearance, -tolerance)`). Planning treats each obstacle as its *grown
polygon* (`Obstacle.polygon`): a buffer that contains every point within clearance + `CONTACT`
(2 micrometres) and reaches at most `Obstacle.reach` from the shape (a disk's 32-gon 0.5 % of the
clearance more, plus 3 micrometres: 8.4 mm for a 1.75 m hazard disk; a footprint's buffer 1.1 %,
as its corner arcs may have longer sides). The piece search and OMPL avoid these
polygons, and every point test of planning is `Obstacle.hits` (point in the polygon; for a
hazard `in_hazard`): the pose streams, the motion level's start and goal check and the problem's
start check. So whatever is planned keeps more than `CONTACT` from every boundary and verifies
under any tolerance, and a start that the check accepts is one the motion level can leave. A
start on the edge of a hazard disk (distance = hazard radius), or in the polygon's margin beyond
it, is therefore bad input (exit 2, naming the object), not a problem to solve: accepting it
would need a special first step out of the margin in the piece search, OMPL and the streams.

Picking and placing keep `HAND_GAP` (1 mm) more than the rules ask: between an object put down
and every other object, inside `reach`, and beyond the clearance from the object just put
down (the verifier allows contact only up to its tolerance).

This module is the one producer of obstacle geometry: the motion level, the pose streams and
the verifier take their obstacles from here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.scene.model import SceneGraph, SceneObject

XY = tuple[float, float]

QUAD_SEGS = 8  # 32-gon: coarse enough for fast unions, inflated below to stay conservative
EPS = 1e-6
CONTACT = 2 * EPS  # m: what planning keeps beyond every clearance (the margin policy above)
FORBIDDEN_PAD = 1e-7  # keep paths off a forbidden border by a hair: "entering" is strict
HAND_GAP = 1e-3  # m the pose streams keep between objects put down, inside reach and beyond a put object's clearance
MESH_PREFIX = "mesh:"  # ids of mesh pieces, "mesh:0", ...; `Obstacle.fixed` tells them from objects


@dataclass(frozen=True)
class Robot:
    start: tuple[float, float, float]
    radius: float = 0.3
    inspect_range: float = 3.0
    reach: float = 1.0
    height: float = 1.0  # m above the floor: objects entirely above it are no obstacle

    @property
    def start_xy(self) -> tuple[float, float]:
        return (self.start[0], self.start[1])


def too_close(distance: float, clearance: float, margin: float) -> bool:
    """The clearance comparison: closer to a shape than `clearance` + `margin`. The verifier's
    margin is -tolerance; planning's is `CONTACT`, refined by the grown polygon (`Obstacle.hits`).
    Elementwise on arrays of distances."""
    return distance < clearance + margin


def in_hazard(centre: XY, radius: float, xy: XY) -> bool:
    """The planning hazard test: the robot centre at `xy` is in the hazard disk of `radius`
    around `centre`, as the motion level sees it (`Obstacle.hits`; a radius of 0 is no hazard)."""
    return radius > 0 and Obstacle("", centre, radius, True).hits(xy)


def _grown(radius: float, corners: bool = False) -> float:
    """The buffer distance of a grown polygon, whose sides then keep `radius` + `CONTACT` from
    the shape. A point's buffer is a regular 32-gon: a side spans pi/16, half of it pi/32. A
    polygon's corner arc gets round(angle / (pi/16)) sides (GEOS rounds to the nearest), so one
    side may span up to 1.5 pi/16 (`corners`: half of it 3 pi/64); without that, a point at the
    clearance from a footprint's corner could lie outside its grown polygon."""
    half = (3 if corners else 2) * math.pi / (8 * QUAD_SEGS)
    return (radius + CONTACT) / math.cos(half) + EPS


def disk(xy: XY, radius: float) -> Polygon:
    """A polygon containing the closed disk of `radius` + `CONTACT` around `xy` (circumscribed)."""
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

    @property
    def reach(self) -> float:
        """How far `polygon` may reach from the shape (its buffer distance)."""
        return _grown(self.radius, corners=self.footprint is not None)

    @cached_property
    def polygon(self) -> Polygon:
        """The obstacle as planning sees it: every point within `radius` + `CONTACT` of the shape,
        and at most `reach` from it."""
        if self.footprint is None:
            return disk(self.xy, self.radius)
        return self.footprint.buffer(self.reach, quad_segs=QUAD_SEGS)

    def distance(self, xy: XY) -> float:
        return math.dist(self.xy, xy) if self.footprint is None else float(shapely.distance(self.footprint, Point(xy)))

    def hits(self, xy: XY) -> bool:
        """The one planning test of a point: the robot centre at `xy` is in `polygon`, the
        region the piece search and OMPL avoid. The distance decides outside the thin band
        between the true clearance and the polygon's outer circle; the polygon, inside it."""
        d = self.distance(xy)
        if d > self.reach:
            return False
        return too_close(d, self.radius, CONTACT) or bool(self.polygon.covers(Point(xy)))

    def touches(self, geom: BaseGeometry) -> bool:
        """Whether some point of `geom` (a path) comes within `radius` + `CONTACT` of the shape."""
        return too_close(float(shapely.distance(self.shape, geom)), self.radius, CONTACT)


def object_obstacle(obj: SceneObject, robot: Robot, xy: XY | None = None) -> Obstacle | None:
    """The obstacle of `obj` standing at `xy` (default: its scene position); None if it is
    entirely above the robot's height band."""
    if not obj.blocks_below(robot.height):
        return None
    where = obj.xy if xy is None else (float(xy[0]), float(xy[1]))
    return Obstacle(obj.id, where, obj.clearance(robot.radius), False, footprint=obj.footprint_at(where))


def mesh_obstacles(scene: SceneGraph, robot: Robot, geom: BaseGeometry | None = None) -> list[Obstacle]:
    """The scene's mesh pieces (all, or those whose grown polygon may meet `geom`)."""
    if geom is None:
        idx = range(len(scene.mesh_obstacles))
    else:
        idx = sorted(scene.mesh_tree.query(geom, predicate="dwithin", distance=_grown(robot.radius, corners=True)))
    return [_mesh_obstacle(scene, int(k), robot) for k in idx]


def _mesh_obstacle(scene: SceneGraph, k: int, robot: Robot) -> Obstacle:
    poly = scene.mesh_obstacles[k]
    c = poly.representative_point()
    return Obstacle(f"{MESH_PREFIX}{k}", (c.x, c.y), robot.radius, False, footprint=poly, fixed=True)


def scene_obstacles(scene: SceneGraph, robot: Robot) -> list[Obstacle]:
    """Every static obstacle of the scene for this robot: objects at their positions, mesh.
    What `object_obstacle` makes of each object, the footprint polygons built in one call (one
    at a time they cost every cold solve)."""
    return object_obstacles(scene.objects, robot) + mesh_obstacles(scene, robot)


def object_obstacles(objects: Iterable[SceneObject], robot: Robot) -> list[Obstacle]:
    """`scene_obstacles` of these objects (those the robot's height meets), in their order."""
    objs = [o for o in objects if o.blocks_below(robot.height)]
    feet = iter(_footprints([o for o in objs if o.footprint is not None]))
    return [Obstacle(o.id, o.xy, o.clearance(robot.radius), False, footprint=None if o.footprint is None else next(feet))
            for o in objs]


def _footprints(objs: list[SceneObject]) -> list[Polygon]:
    """The objects' footprint polygons where they stand (`footprint_at()`), in one call."""
    if not objs:
        return []
    counts = [len(o.footprint) for o in objs]  # type: ignore[arg-type]
    flat = np.array([xy for o in objs for xy in o.footprint], dtype=float).reshape(-1, 2)  # type: ignore[union-attr]
    rings = shapely.linearrings(flat, indices=np.repeat(np.arange(len(objs)), counts))
    return shapely.polygons(rings).tolist()


def grow_all(obstacles: list[Obstacle]) -> np.ndarray:
    """Every obstacle's `polygon`, made in vectorised buffers and kept as its cached value: the
    same GEOS buffers as one at a time, without a Python call per obstacle."""
    for kind in (False, True):
        group = [ob for ob in obstacles if (ob.footprint is not None) is kind]
        if not group:
            continue
        shapes = np.array([ob.footprint for ob in group] if kind else shapely.points([ob.xy for ob in group]), dtype=object)
        grown = shapely.buffer(shapes, np.array([ob.reach for ob in group]), quad_segs=QUAD_SEGS)
        for ob, g in zip(group, grown.tolist()):
            ob.__dict__["polygon"] = g  # where functools.cached_property keeps its value
    return np.array([ob.polygon for ob in obstacles], dtype=object)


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
    """Object and mesh obstacles whose grown polygon may meet `geom` (every one that does).

    `moved` maps objects that no longer stand at their scene position to where they are now.
    """
    r = scene.max_disk_radius  # a disk's polygon reaches _grown(radius + robot radius) from its centre
    margin = max(_grown(robot.radius + r) - r, _grown(robot.radius, corners=True))  # a footprint's, its reach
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


def minus(region: BaseGeometry, obstacles: Iterable[Obstacle]) -> BaseGeometry:
    """A region minus the obstacles' grown polygons (`region` itself where there are none)."""
    obs = list(obstacles)
    return region.difference(union_of(obs)) if obs else region


def union_of_places(polys: np.ndarray) -> BaseGeometry:
    """The union of place polygons. Tiling places (a kitti road's cells) form a coverage, which
    GEOS dissolves by matching edges, 7 times faster than an overlay union; overlapping places
    (3D-place disks) or places whose shared edges do not match vertex for vertex are refused
    (an exception, or an invalid result or one whose area is not the sum of the parts'): then
    the overlay union."""
    geom = coverage_union(polys)
    return shapely.union_all(polys) if geom is None else geom


def coverage_union(polys: np.ndarray) -> BaseGeometry | None:
    """The coverage union of the polygons, or None where GEOS refuses it (`union_of_places`)."""
    try:
        geom = shapely.coverage_union_all(polys)
    except GEOSException:  # "incorrectly noded": a vertex of one place inside another's edge
        return None
    return geom if dissolved(polys, geom) else None


def dissolved(polys: np.ndarray, geom: Any, axis: int | None = None) -> Any:
    """Whether a coverage union (with `axis`, each row's of a 2D array padded with None) is the
    union: valid, with the area of its parts together."""
    total = np.nansum(shapely.area(polys), axis=axis)  # padding has no area (NaN)
    return shapely.is_valid(geom) & (np.abs(shapely.area(geom) - total) <= 1e-9 * np.maximum(total, 1.0))


def point_free(scene: SceneGraph, robot: Robot, xy: XY, **where: Any) -> bool:
    """The execution-semantics test for one robot position, on the full scene, with the
    planning margin; `where`: `point_conflict`'s keywords (which says what is in the way)."""
    return point_conflict(scene, robot, xy, **where) is None


def point_conflict(
    scene: SceneGraph,
    robot: Robot,
    xy: XY,
    *,
    hazards: Mapping[str, float],
    carried: frozenset[str] = frozenset(),
    forbidden: frozenset[str] = frozenset(),
    moved: Mapping[str, XY] = {},
) -> str | None:
    """What keeps the robot centre from `xy` (a phrase naming it), or None where it is free."""
    x, y = float(xy[0]), float(xy[1])
    places = scene.places_at(x, y)
    if not any(p.traversable for p in places):
        return "lies outside every traversable place"
    pt = Point(x, y)
    for p in places:
        if p.id in forbidden and p.polygon.buffer(FORBIDDEN_PAD).contains(pt):
            return f"lies in forbidden place {p.id!r}"
    for oid, r in hazards.items():  # not `hazard_obstacles`: pose streams test hundreds of points
        centre = moved.get(oid, scene.object(oid).xy)
        if in_hazard(centre, float(r), (x, y)):
            return (f"lies in the hazard disk of suspicious object {oid!r} or within the planning margin around it "
                    f"(distance {math.dist(centre, (x, y)):.6g} m, hazard radius {float(r):g} m, margin at most "
                    f"{_grown(float(r)) - float(r):.2g} m)")
    for ob in obstacles_near(scene, robot, pt, carried, moved):
        if ob.hits((x, y)):
            if ob.fixed:
                return "is within the robot radius of the mesh (or its planning margin)"
            return f"collides with object {ob.id!r} (distance {ob.distance((x, y)):.6g} m, clearance {ob.radius:g} m and the planning margin)"
    return None
