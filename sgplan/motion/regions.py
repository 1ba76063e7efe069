"""Free regions by construction: where a put or grasp pose can be, as shapely regions.

A put pose's region is built from Minkowski sums, not found by sampling: the centres where the
object's outline lies in traversable space (the ground minus its boundary swept by the outline)
and keeps off every other outline (each grown by the reflected outline), and of those the ones
with free robot space within `reach`. Every set removed contains every centre that truly fails,
so an empty region is a proof that no spot exists; a spot drawn from a non-empty region is then
tested exactly, as before (`streams._spot_free`), and the robot's stand is taken from the exact
free space around it. Outlines are split into convex parts (a footprint may be any polygon):
the sum of two convex polygons is the convex hull of their vertex sums.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points, polylabel

from sgplan.scene.model import SceneGraph
from sgplan.space import FORBIDDEN_PAD, HAND_GAP, Robot, hazard_obstacles, minus, obstacles_near

XY = tuple[float, float]
GAP = HAND_GAP  # the streams' exact tests keep the same hair (sgplan.space's margin policy)
QUAD_SEGS = 8
ARC = math.cos(3 * math.pi / (8 * QUAD_SEGS))  # a buffer's corner arc side spans up to 1.5 pi/(2 QUAD_SEGS)


def grown(geom: BaseGeometry, distance: float) -> BaseGeometry:
    """A buffer that contains every point within `distance` of `geom` (circumscribed arcs)."""
    return geom.buffer(distance / ARC + 1e-9, quad_segs=QUAD_SEGS) if distance > 0 else geom


def convex_parts(poly: BaseGeometry) -> list[Polygon]:
    """Convex polygons whose union is `poly`: itself when convex, else its triangles."""
    parts = [g for g in getattr(poly, "geoms", [poly]) if not g.is_empty]
    out: list[Polygon] = []
    for g in parts:
        if g.convex_hull.area - g.area <= 1e-12 * max(1.0, g.area):
            out.append(g.convex_hull)
        else:
            out.extend(shapely.get_parts(shapely.constrained_delaunay_triangles(g)).tolist())
    return out


def _vertices(poly: Polygon) -> np.ndarray:
    return np.asarray(poly.exterior.coords)[:-1]


def minkowski(a: Sequence[Polygon], b: Sequence[Polygon]) -> BaseGeometry:
    """The Minkowski sum of two unions of convex polygons: the union of each pair's vertex-sum hull."""
    hulls = []
    for pa in a:
        va = _vertices(pa)
        for pb in b:
            vb = _vertices(pb)
            hulls.append(shapely.multipoints((va[:, None, :] + vb[None, :, :]).reshape(-1, 2)).convex_hull)
    return shapely.union_all(hulls) if hulls else Polygon()


def swept_boundary(ground: BaseGeometry, parts: Sequence[Polygon], near: BaseGeometry) -> BaseGeometry:
    """Every centre at which some part (in the object's frame) meets the boundary of `ground`,
    for the boundary edges near `near`: one hull per edge and convex part, made in one call."""
    edges = shapely.get_parts(shapely.intersection(shapely.boundary(ground), near))
    segs = []
    for e in edges:
        c = np.asarray(shapely.get_coordinates(e))
        segs.extend(zip(c[:-1], c[1:]))
    if not segs:
        return Polygon()
    a, b = np.array([s[0] for s in segs]), np.array([s[1] for s in segs])
    hulls = []
    for part in parts:
        v = _vertices(part)
        pts = np.concatenate([a[:, None, :] + v[None], b[:, None, :] + v[None]], axis=1)  # (edges, 2k, 2)
        idx = np.repeat(np.arange(len(segs)), pts.shape[1])
        hulls.extend(shapely.convex_hull(shapely.multipoints(pts.reshape(-1, 2), indices=idx)).tolist())
    return shapely.union_all(hulls)


def reflected(scene: SceneGraph, object_id: str) -> tuple[list[Polygon], list[Polygon], float]:
    """(the outline's convex parts with its centre at the origin, the same parts reflected
    through it, how far the outline reaches from its centre)."""
    obj = scene.object(object_id)
    rel = affinity.translate(obj.outline_at(), -obj.xy[0], -obj.xy[1])
    parts = convex_parts(rel)
    back = [affinity.scale(p, -1.0, -1.0, origin=(0, 0)) for p in parts]
    return parts, back, Point(0, 0).hausdorff_distance(rel)


def fit_region(scene: SceneGraph, object_id: str, poly: BaseGeometry, ground: BaseGeometry) -> BaseGeometry:
    """Centres in `poly` at which the object's outline lies inside `ground`: a point of the
    outline in the ground (its first vertex there) and no point of it on the ground's boundary."""
    parts, back, extent = reflected(scene, object_id)
    v0 = _vertices(parts[0])[0]
    inside = poly.intersection(affinity.translate(ground, -v0[0], -v0[1]))
    if inside.is_empty:
        return inside
    return inside.difference(swept_boundary(ground, back, poly.buffer(extent + 1e-6)))


def off_outlines(scene: SceneGraph, object_id: str, region: BaseGeometry, others: Sequence[tuple[str, XY | None]],
                 cache: dict | None = None) -> BaseGeometry:
    """`region` without the centres at which the object's outline comes within `GAP` of one of
    the `others` (object, where it stands; None: its scene position): each outline grown by the
    reflected outline and the gap, once per pair and position (`cache`)."""
    if region.is_empty or not others:
        return region
    _parts, back, _extent = reflected(scene, object_id)

    def summed(o: str, at: XY | None) -> BaseGeometry:
        return grown(minkowski(convex_parts(scene.object(o).outline_at(at)), back), 2 * GAP)

    sums = [memo(cache, ("sum", object_id, o, at), lambda o=o, at=at: summed(o, at)) for o, at in others]  # type: ignore[misc]
    return region.difference(shapely.union_all(sums))


def memo(cache: dict | None, key: tuple, make: Callable[[], Any]) -> Any:
    """`make()`, kept in `cache` under `key` (made again each time without a cache)."""
    if cache is None:
        return make()
    if key not in cache:
        cache[key] = make()
    return cache[key]


@dataclass(frozen=True)
class Scene:
    """One scene state a region is computed for: the objects not at their scene position
    (`removed`: held or carried; `placed`: moved, where they stand now), the hazards, the
    forbidden places."""

    removed: frozenset[str]
    placed: tuple[tuple[str, XY], ...] = ()
    hazards: tuple[tuple[str, float], ...] = ()
    forbidden: frozenset[str] = frozenset()

    @property
    def placed_at(self) -> dict[str, XY]:
        return dict(self.placed)


def robot_free(scene: SceneGraph, robot: Robot, area: BaseGeometry, state: Scene, carried: frozenset[str] = frozenset()) -> BaseGeometry:
    """Free robot space in `area`: traversable ground minus every obstacle's grown polygon (objects
    other than `carried`, those of `state.placed` where they stand now), the hazard disks and
    the forbidden places."""
    ground = [p.polygon for p in scene.places_intersecting(area) if p.traversable and p.id not in state.forbidden]
    if not ground:
        return Polygon()
    free = area.intersection(shapely.union_all(ground))
    gone = (state.removed | carried) - {o for o, _ in state.placed}
    obs = [*obstacles_near(scene, robot, free, gone, state.placed_at), *hazard_obstacles(scene, dict(state.hazards), state.placed_at)]
    bad = [scene.place(f).polygon.buffer(FORBIDDEN_PAD) for f in state.forbidden if scene.place(f).polygon.intersects(free)]
    free = minus(free, obs)  # the one "region minus obstacles" (sgplan.space)
    return free.difference(shapely.union_all(bad)) if bad else free


@dataclass(frozen=True)
class PutRegion:
    """Where the object's centre may go in the place (`spots`: the outline fits, off every other
    object), the part of it with free robot space within reach (`region`), and that free space
    (`free`, with the object itself not yet there)."""

    spots: BaseGeometry
    region: BaseGeometry
    free: BaseGeometry


def put_region(scene: SceneGraph, robot: Robot, object_id: str, place_id: str, state: Scene, ground: BaseGeometry,
               reserved: Sequence[tuple[str, XY]] = (), cache: dict | None = None) -> PutRegion:
    """The region of a put pose in one scene state; `reserved`: objects the skeleton will put
    here later, and where (kept off, as if they stood there). `cache` keeps the parts that do
    not depend on the state (the outline's fit in the ground, each other outline's sum)."""
    poly = scene.place(place_id).polygon
    spots = memo(cache, ("fit", object_id, place_id), lambda: fit_region(scene, object_id, poly, ground))
    if spots.is_empty:
        return PutRegion(spots, spots, Polygon())
    _parts, _back, extent = reflected(scene, object_id)
    placed = state.placed_at
    others: list[tuple[str, XY | None]] = [(o.id, None) for o in scene.objects_intersecting(poly, margin=extent + 2 * GAP)
                                           if o.id != object_id and o.id not in state.removed and o.id not in placed]
    others += [(o, at) for o, at in [*state.placed, *reserved] if o != object_id]
    spots = off_outlines(scene, object_id, spots, others, cache)
    if spots.is_empty:
        return PutRegion(spots, spots, Polygon())
    free = robot_free(scene, robot, spots.buffer(robot.reach + 1e-6), state, frozenset([object_id]))
    return PutRegion(spots, spots.intersection(grown(free, robot.reach)), free)


def stand_region(scene: SceneGraph, robot: Robot, object_id: str, spot: XY, free: BaseGeometry) -> BaseGeometry:
    """Free robot positions within reach of `spot` (less the gap) that keep the clearance from
    the object put there."""
    obj = scene.object(object_id)
    near = Point(spot).buffer(robot.reach - GAP, quad_segs=4 * QUAD_SEGS)  # inscribed: every point within reach
    own = grown(obj.shape_at(spot), obj.clearance(robot.radius) + GAP)
    return free.intersection(near).difference(own)


def nearest_inside(region: BaseGeometry, xy: XY, inset: float) -> XY | None:
    """The point of `region` shrunk by `inset` nearest `xy` (None where it shrinks away)."""
    inner = region.buffer(-inset)
    if inner.is_empty:
        return None
    p = nearest_points(inner, Point(xy))[0] if not inner.covers(Point(xy)) else Point(xy)
    return (float(p.x), float(p.y))


def clear_point(region: BaseGeometry) -> XY | None:
    """A point deep inside `region` (the pole of inaccessibility of its largest part)."""
    parts = sorted((g for g in shapely.get_parts(region) if isinstance(g, Polygon) and g.area > 0), key=lambda g: -g.area)
    if not parts:
        return None
    p = polylabel(parts[0], tolerance=max(1e-4, math.sqrt(parts[0].area) * 0.02))
    return (float(p.x), float(p.y))


def reachable_mask(scene: SceneGraph, xy: XY, forbidden: frozenset[str], cache: dict | None = None) -> np.ndarray:
    """The places the robot at `xy` can reach over the place graph without entering `forbidden`
    (a mask over `scene.places`): a pose in no such place has no motion to it (the motion level
    follows place-graph edges)."""
    here = tuple(p.id for p in scene.places_at(*xy) if p.traversable and p.id not in forbidden)

    def make() -> np.ndarray:
        mask = np.zeros(len(scene.places), dtype=bool)
        for pid in here:
            if not mask[scene.place_position[pid]]:
                mask |= scene.reach(pid, avoid=forbidden)
        return mask

    return memo(cache, ("reach", here, forbidden), make)  # type: ignore[no-any-return]


def within(scene: SceneGraph, region: BaseGeometry, mask: np.ndarray) -> BaseGeometry:
    """The part of `region` that lies in places of `mask`."""
    polys = [p.polygon for p in scene.places_intersecting(region) if mask[scene.place_position[p.id]]]
    return region.intersection(shapely.union_all(polys)) if polys else Polygon()


def in_mask(scene: SceneGraph, xy: XY, mask: np.ndarray) -> bool:
    return any(mask[scene.place_position[p.id]] for p in scene.places_at(*xy))


# --- drawing points from a region ----------------------------------------------------------------
def uniform_points(region: BaseGeometry, rng: random.Random, n: int) -> list[XY]:
    """n points drawn uniformly over the region's area (by its triangles)."""
    tris = [t for t in shapely.get_parts(shapely.constrained_delaunay_triangles(region)).tolist() if t.area > 0]
    if not tris:
        return []
    areas = np.array([t.area for t in tris])
    picks = rng.choices(range(len(tris)), weights=areas.tolist(), k=n)
    out = []
    for k in picks:
        (ax, ay), (bx, by), (cx, cy) = _vertices(tris[k])[:3]
        u, v = rng.random(), rng.random()
        if u + v > 1:
            u, v = 1 - u, 1 - v
        out.append((ax + u * (bx - ax) + v * (cx - ax), ay + u * (by - ay) + v * (cy - ay)))
    return out


def spread(cands: Sequence[XY], rank: Callable[[XY], tuple], region: BaseGeometry | None = None) -> Iterator[XY]:
    """`cands` spread out, lazily: the best ranked of each part of `region` first (parts in the
    order of their best candidate: a small part the ranking puts last may be the one reachable),
    then each next the farthest from those given among the better-ranked half of what is left
    (so the ranking still leads)."""
    left = sorted(cands, key=rank)
    given: list[XY] = []
    for k in _part_leaders(left, region):
        given.append(left[k])
    for g in given:
        left.remove(g)
        yield g
    if not given and left:
        given.append(left.pop(0))
        yield given[0]
    near = [min(math.dist(c, g) for g in given) for c in left]  # each candidate's distance to the nearest one given
    while left:
        half = max(1, (len(left) + 1) // 2)
        far = max(range(half), key=near.__getitem__)
        got = left.pop(far)
        near.pop(far)
        yield got
        near = [min(d, math.dist(c, got)) for d, c in zip(near, left)]


def _part_leaders(ranked: Sequence[XY], region: BaseGeometry | None) -> list[int]:
    """Per part of `region`, the index of its first candidate in `ranked`, in that order."""
    parts = [] if region is None else [g for g in shapely.get_parts(region) if g.area > 0]
    if len(parts) < 2 or not ranked:
        return []
    xy = np.asarray(ranked, dtype=float)
    firsts = []
    for part in parts:
        inside = np.flatnonzero(shapely.intersects_xy(part, xy[:, 0], xy[:, 1]))
        if len(inside):
            firsts.append(int(inside[0]))
    return sorted(set(firsts))


def sample_points(region: BaseGeometry, rng: random.Random, n: int) -> list[XY]:
    """n points drawn uniformly over the region's area and the clearest point of each of its
    (up to 16 largest) parts: every part gets a candidate however small."""
    parts = sorted((g for g in shapely.get_parts(region) if isinstance(g, Polygon) and g.area > 0), key=lambda g: -g.area)
    poles = [clear_point(g) for g in parts[:16]]
    return [*(p for p in poles if p is not None), *uniform_points(region, rng, n)]


def hazards_tuple(hazards: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
    return tuple(sorted((o, float(r)) for o, r in hazards.items()))
