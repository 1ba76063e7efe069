"""Pose streams: free poses inside a place, and inspection poses around a suspicious object.

Both are seeded by the caller's `random.Random` so a refinement run is reproducible, and both
test candidates against free space on the full scene (every place, every object).
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.motion import regions
from sgplan.scene.model import SceneGraph
from sgplan.space import HAND_GAP, Obstacle, Robot, hazard_obstacles, mesh_obstacles, minus, object_obstacle, obstacles_near, point_free

XY = tuple[float, float]
Placed = Mapping[str, XY]  # objects moved so far -> where they stand now (held ones are absent)


@dataclass(frozen=True)
class Draw:
    """What every pose stream takes from the refinement that asks: the hazards in force, its
    random source (so a run is reproducible), how many poses at most, and the places the robot
    may not enter."""

    hazards: Mapping[str, float]
    rng: random.Random
    n: int
    forbidden: frozenset[str] = frozenset()

    def up_to(self, n: int) -> Draw:
        return replace(self, n=n)


def sample_poses_in_place(
    scene: SceneGraph,
    robot: Robot,
    place_id: str,
    draw: Draw,
    *,
    attempts_per_pose: int = 40,
    held: frozenset[str] = frozenset(),
    placed: Placed = {},
) -> list[XY]:
    """Up to n distinct free points in the place: its representative point first, then samples;
    `held` and `placed` (objects put down, where they stand now) are not where the scene has them.

    Candidates outside the place's free part (the polygon minus the obstacles' clearance regions)
    are dropped before the exact test, and a place with no free part gives none at once: a place
    that objects cover took 40 n full tests per call, on every backtrack of a refinement."""
    hazards, rng, n, forbidden = draw.hazards, draw.rng, draw.n, draw.forbidden
    place = scene.place(place_id)
    if not place.traversable or place_id in forbidden or n <= 0:
        return []
    poly = place.polygon
    free = free_part(scene, robot, poly, hazards=hazards, carried=held | frozenset(placed))
    if free.is_empty:
        return []
    shapely.prepare(free)
    out: list[XY] = []

    def ok(xy: XY) -> bool:
        pt = _pt(xy)
        return free.covers(pt) and poly.covers(pt) and _robot_free(scene, robot, xy, hazards, held, placed, forbidden)

    for cand in (place.centroid, _xy(free.representative_point())):
        if ok(cand) and cand not in out:
            out.append(cand)
            break
    x0, y0, x1, y1 = free.bounds  # sampling where the free part is, not over the whole place
    tries = attempts_per_pose * n
    while len(out) < n and tries > 0:
        tries -= 1
        cand = (rng.uniform(x0, x1), rng.uniform(y0, y1))
        if ok(cand):
            out.append(cand)
    return out[:n]


def free_part(scene: SceneGraph, robot: Robot, poly: Polygon, *, hazards: Mapping[str, float] = {},
              carried: frozenset[str] = frozenset()) -> BaseGeometry:
    """`poly` minus the clearance region of every obstacle near it (objects other than `carried`,
    the mesh, the hazard disks): where the robot's centre may be (up to the obstacles' polygons,
    which contain their true regions)."""
    obs = [*obstacles_near(scene, robot, poly, carried), *hazard_obstacles(scene, hazards)]
    return minus(poly, obs)


def inspection_poses(
    scene: SceneGraph,
    robot: Robot,
    object_id: str,
    hazard_radius: float,
    draw: Draw,
    *,
    from_xy: XY,
    samples_per_sector: int = 6,
    toward: XY | None = None,
    held: frozenset[str] = frozenset(),
    placed: Placed = {},
) -> list[XY]:
    """Free poses within inspect_range of the object and outside its hazard disk (`held`,
    `placed`: as for `sample_poses_in_place`).

    Candidates lie on rings between hazard_radius + margin and inspect_range - margin, one per
    angular sector (so they cover different sides of the object); each sector keeps its free
    candidate with the shortest way through it (`route_detour`), and the result is in that order.
    """
    hazards, rng, n, forbidden = draw.hazards, draw.rng, draw.n, draw.forbidden
    obj = scene.object(object_id)
    ox, oy = obj.xy
    lo_r, hi_r = float(hazard_radius), float(robot.inspect_range)
    margin = min(0.25, 0.1 * (hi_r - lo_r))
    r_in, r_out = lo_r + margin, hi_r - margin
    if n <= 0 or r_out <= r_in:
        return []
    sectors = max(8, n)
    offset = rng.uniform(0.0, 2 * math.pi)
    best: list[XY] = []
    for s in range(sectors):
        found: XY | None = None
        found_d = math.inf
        for _ in range(samples_per_sector):
            a = offset + (s + rng.random()) * 2 * math.pi / sectors
            r = rng.uniform(r_in, r_out)
            cand = (ox + r * math.cos(a), oy + r * math.sin(a))
            if not _robot_free(scene, robot, cand, hazards, held, placed, forbidden):
                continue
            d = route_detour(cand, from_xy, toward)
            if d < found_d:
                found, found_d = cand, d
        if found is not None:
            best.append(found)
    best.sort(key=lambda p: route_detour(p, from_xy, toward))
    return best[:n]


def route_detour(p: XY, from_xy: XY, toward: XY | None) -> float:
    """How long the way from `from_xy` through `p` is, on to `toward` (where the route goes next,
    when known) in straight lines: poses near the route come first."""
    return math.dist(from_xy, p) + (math.dist(p, toward) if toward is not None else 0.0)


def _pt(xy: XY):
    from shapely.geometry import Point

    return Point(xy)


def _xy(p) -> XY:
    return (float(p.x), float(p.y))


# --- manipulation ------------------------------------------------------------------------------


def placed_obstacles(scene: SceneGraph, robot: Robot, placed: Placed) -> list[Obstacle]:
    """The moved objects as obstacles where they stand now (their footprints translated)."""
    obs = [object_obstacle(scene.object(o), robot, at) for o, at in sorted(placed.items())]
    return [ob for ob in obs if ob is not None]


def clear_of_placed(scene: SceneGraph, robot: Robot, xy: XY, placed: Placed) -> bool:
    """The robot at `xy` keeps its clearance from every moved object at its new position."""
    return not any(ob.hits(xy) for ob in placed_obstacles(scene, robot, placed))


def _robot_free(scene: SceneGraph, robot: Robot, xy: XY, hazards: Mapping[str, float], held: frozenset[str], placed: Placed, forbidden: frozenset[str]) -> bool:
    return point_free(scene, robot, xy, hazards=hazards, carried=held, forbidden=forbidden, moved=placed)


def _inner(scene: SceneGraph, robot: Robot, object_id: str) -> float:
    """No robot position closer than this to the object's centre can be free."""
    obj = scene.object(object_id)
    return obj.radius + robot.radius + HAND_GAP if obj.footprint is None else robot.radius


def grasp_poses(
    scene: SceneGraph,
    robot: Robot,
    object_id: str,
    draw: Draw,
    *,
    held: frozenset[str],
    placed: Placed,
    from_xy: XY,
    attempts: int = 60,
    toward: XY | None = None,
    cache: dict | None = None,
) -> list[XY]:
    """Free robot positions within `reach` of the object's centre, spread over the free part of
    the ring around it (`regions.spread`): those in places the robot at `from_xy` can reach over
    the place graph first (a ring whose larger part lies where no edge leads got every sample
    there), then the shortest way through them (`route_detour`).

    Drawn from the ring minus the obstacles' clearance regions (computed once per scene state,
    `cache`), so a small free part is found and a ring without one gives none at once."""
    hazards, rng, n, forbidden = draw.hazards, draw.rng, draw.n, draw.forbidden
    r_in, r_out = _inner(scene, robot, object_id), robot.reach - HAND_GAP
    if n <= 0 or r_out <= r_in:
        return []
    state = regions.Scene(held, tuple(sorted(placed.items())), regions.hazards_tuple(hazards), forbidden)
    free = regions.memo(cache, ("grasp", object_id, state), lambda: _grasp_free(scene, robot, object_id, r_in, r_out, state))
    if free.is_empty:
        return []
    cands = regions.sample_points(free, rng, attempts)
    mask = regions.reachable_mask(scene, from_xy, forbidden, cache)
    out: list[XY] = []
    for c in regions.spread(cands, lambda p: (not regions.in_mask(scene, p, mask), route_detour(p, from_xy, toward))):
        if len(out) == n:
            break
        if free.covers(_pt(c)) and _robot_free(scene, robot, c, hazards, held, placed, forbidden):
            out.append(c)
    return out


def _grasp_free(scene: SceneGraph, robot: Robot, object_id: str, r_in: float, r_out: float, state: regions.Scene) -> BaseGeometry:
    centre = _pt(scene.object(object_id).xy)
    ring = _on_ground(scene, centre.buffer(r_out).difference(centre.buffer(r_in)))
    placed = state.placed_at
    obs = [*obstacles_near(scene, robot, ring, state.removed, placed), *hazard_obstacles(scene, dict(state.hazards))]
    free = minus(ring, obs)
    shapely.prepare(free)
    return free


def placements(
    scene: SceneGraph,
    robot: Robot,
    object_id: str,
    place_id: str,
    draw: Draw,
    *,
    held: frozenset[str],
    placed: Placed,
    attempts: int = 80,
    leave: BaseGeometry | None = None,
    reserved: tuple[tuple[str, XY], ...] = (),
    prefer: XY | None = None,
    cache: dict | None = None,
    from_xy: XY | None = None,
) -> list[tuple[XY, XY]]:
    """(robot position, object position) pairs for putting the held object into the place.

    The object's centre lies in the place and its outline inside traversable space, clear of
    every other object where it stands now (and of the `reserved` spots of objects put here
    later); the robot position is free, within `reach` and clear of the object put down. The
    spots are drawn from the put region (`regions.put_region`, once per scene state: `cache`):
    `prefer` first (a spot chosen with the other objects put here), then spread out, those whose
    outline covers less of `leave` (where objects put here later may stand) and those far from
    the place's borders with its neighbours first: paths cross a place through those borders,
    so a spot away from them keeps the way open. A stand is taken, where it can be, in places
    the robot at `from_xy` can reach over the place graph.
    """
    hazards, rng, n, forbidden = draw.hazards, draw.rng, draw.n, draw.forbidden
    place = scene.place(place_id)
    if n <= 0 or not place.traversable or _inner(scene, robot, object_id) >= robot.reach - HAND_GAP:
        return []
    reg = put_region_of(scene, robot, object_id, place_id, hazards=hazards, held=held, placed=placed, forbidden=forbidden,
                        reserved=reserved, cache=cache)
    if reg.region.is_empty:
        return []
    borders = _borders(scene, place_id)
    obj = scene.object(object_id)

    def rank(spot: XY) -> tuple[float, ...]:
        taken = 0.0 if leave is None else float(obj.outline_at(spot).intersection(leave).area)
        return (spot != prefer, round(taken, 6), -borders.distance(_pt(spot)) if not borders.is_empty else 0.0)

    cands = [*([prefer] if prefer is not None else []), *regions.sample_points(reg.region, rng, attempts)]
    ground = regions.memo(cache, ("ground", object_id, place_id), lambda: ground_for(scene, object_id, place.polygon))
    keep = {**placed, **dict(reserved)}
    free = _stand_space(scene, reg.free, from_xy, forbidden, cache)
    out: list[tuple[XY, XY]] = []
    for spot in regions.spread(cands, rank, reg.region):
        if len(out) == n:
            break
        if not _spot_free(scene, object_id, place.polygon, ground, spot, keep, held):
            continue
        stand = _stand_for(scene, robot, object_id, spot, free, hazards, held, {**placed, object_id: spot}, forbidden, rng, from_xy=from_xy)
        if stand is not None:
            out.append((stand, spot))
    return out


def _stand_space(scene: SceneGraph, free: BaseGeometry, from_xy: XY | None, forbidden: frozenset[str], cache: dict | None) -> BaseGeometry:
    """Where stands are taken: the part of `free` the robot at `from_xy` can reach over the
    place graph, when there is one (else all of it: the motion then says why not)."""
    if from_xy is None:
        return free
    reached = regions.within(scene, free, regions.reachable_mask(scene, from_xy, forbidden, cache))
    return reached if not reached.is_empty else free


def put_region_of(scene: SceneGraph, robot: Robot, object_id: str, place_id: str, *, hazards: Mapping[str, float],
                  held: frozenset[str], placed: Placed, forbidden: frozenset[str] = frozenset(),
                  reserved: tuple[tuple[str, XY], ...] = (), cache: dict | None = None) -> regions.PutRegion:
    """The put region of `object_id` in `place_id` in this scene state (cached per state: the
    state as far as it matters, the objects, hazards and places within the region's reach)."""
    poly = scene.place(place_id).polygon
    obj = scene.object(object_id)
    far = _pt(obj.xy).hausdorff_distance(obj.outline_at()) + robot.reach + robot.radius + scene.max_disk_radius + 0.1
    area = poly.buffer(far)
    near = {o.id for o in scene.objects_intersecting(area)}
    hz = {o: r for o, r in hazards.items() if o in placed or shapely.distance(area, _pt(scene.object(o).xy)) <= r + 0.1}
    state = regions.Scene(frozenset(o for o in held | frozenset(placed) if o in near) | {object_id},
                          tuple(sorted((o, at) for o, at in placed.items() if o in near or _reaches(scene, o, at, area))),
                          regions.hazards_tuple(hz), frozenset(f for f in forbidden if scene.place(f).polygon.intersects(area)))
    key = ("put", object_id, place_id, state, reserved)

    def make() -> regions.PutRegion:
        ground = regions.memo(cache, ("ground", object_id, place_id), lambda: ground_for(scene, object_id, scene.place(place_id).polygon))
        return regions.put_region(scene, robot, object_id, place_id, state, ground, reserved, cache)

    return regions.memo(cache, key, make)  # type: ignore[no-any-return]


def _reaches(scene: SceneGraph, object_id: str, at: XY, area: BaseGeometry) -> bool:
    """Whether the object standing at `at` may meet `area` (its outline's reach, and a margin)."""
    obj = scene.object(object_id)
    return bool(area.distance(_pt(at)) <= _pt(obj.xy).hausdorff_distance(obj.outline_at()) + 0.1)


def _borders(scene: SceneGraph, place_id: str) -> BaseGeometry:
    poly = scene.place(place_id).polygon
    parts = [poly.boundary.intersection(scene.place(nb).polygon.buffer(1e-6)) for nb in scene.neighbors(place_id)]
    return shapely.union_all(parts)  # empty for a place without neighbours


def ground_for(scene: SceneGraph, object_id: str, poly: Polygon) -> BaseGeometry:
    """Traversable space wherever the object's outline can reach with its centre in `poly`:
    one union per placement query, not one per candidate spot (overlapping 3D-place disks made
    that union most of a retrieval solve)."""
    obj = scene.object(object_id)
    extent = _pt(obj.xy).hausdorff_distance(obj.outline_at())
    ground = shapely.union_all([p.polygon for p in scene.places_intersecting(poly.buffer(extent)) if p.traversable])
    shapely.prepare(ground)
    return ground


def _spot_free(scene: SceneGraph, object_id: str, poly: Polygon, ground: BaseGeometry, spot: XY, placed: Placed,
               gone: frozenset[str] = frozenset()) -> bool:
    """The object at `spot`: centre in the place, outline in `ground` (traversable space), no
    overlap with the objects `placed` where they stand now, or with the others (but `gone`) where
    the scene has them."""
    if not poly.contains(_pt(spot)):
        return False
    shape = scene.object(object_id).outline_at(spot)
    if not ground.covers(shape):
        return False
    margin = HAND_GAP
    others = [o for o in scene.objects_intersecting(shape, margin=margin) if o.id != object_id and o.id not in placed and o.id not in gone]
    if any(o.outline_at().distance(shape) <= margin for o in others):
        return False
    return all(o == object_id or scene.object(o).outline_at(at).distance(shape) > margin for o, at in placed.items())


def _stand_for(scene: SceneGraph, robot: Robot, object_id: str, spot: XY, free: BaseGeometry, hazards: Mapping[str, float],
               held: frozenset[str], placed: Placed, forbidden: frozenset[str], rng: random.Random, tries: int = 6,
               from_xy: XY | None = None) -> XY | None:
    """A free robot position within reach of `spot` and clear of the object put there
    (`placed` already holds it at `spot`; the hand no longer does), in the free space around the
    spot (`regions.stand_region`): its point nearest `from_xy` (where the robot comes from), a
    few centimetres inside it (the drive there is short: the clearest point cost b45's crowded
    goals a third more motion planning), else its clearest point, else points drawn from it."""
    stand = regions.stand_region(scene, robot, object_id, spot, free)
    if stand.is_empty:
        return None
    near = regions.nearest_inside(stand, from_xy, min(0.05, robot.radius / 4)) if from_xy is not None else None
    obj = scene.object(object_id)
    # An object above the robot's height is no obstacle, but the robot may not stand inside it
    # when it puts it down (the verifier's rule for Place).
    shape, clearance = obj.shape_at(spot), obj.clearance(robot.radius) + HAND_GAP
    pole = regions.clear_point(stand)
    for cand in [*(p for p in (near, pole) if p is not None), *regions.uniform_points(stand, rng, tries)]:
        if (math.dist(cand, spot) <= robot.reach - HAND_GAP and shapely.distance(shape, _pt(cand)) >= clearance
                and _robot_free(scene, robot, cand, hazards, held - {object_id}, placed, forbidden)):
            return cand
    return None


# --- why a stream gives nothing ----------------------------------------------------------------
@dataclass(frozen=True)
class PoseCover:
    """Why no spot of a pose's region is free. `dead`: the fixed obstacles (objects that are not
    movable, the mesh) alone leave none, so the pose is never usable; else `blockers` are movable
    or suspicious objects that must be moved or inspected first (empty: not known). `objects` and
    `mesh` say what occupies the region, for explanations; `sampled`: the region is not empty,
    but the stream found no spot in it at its largest sample count."""

    dead: bool
    blockers: frozenset[str] = frozenset()
    objects: tuple[str, ...] = ()
    mesh: bool = False
    sampled: bool = False  # dead because every sample count failed, not by the geometry alone
    crowded: str = ""  # dead (a guess, so `sampled`) because of where the skeleton put an object: how
    stays: tuple[str, ...] = ()  # movable objects of `objects` that nothing can pick (`sgplan.solve.relaxation`)


def pose_region(scene: SceneGraph, robot: Robot, kind: str, place: str | None, obj: str | None, hazard_radius: float = 0.0) -> BaseGeometry | None:
    """Where the robot's centre may stand for an optimistic pose (a region containing every
    candidate its stream can give), or None for the start pose (a point the caller knows)."""
    if kind == "place" and place is not None:
        p = scene.place(place)
        return p.polygon if p.traversable else Polygon()
    if kind == "put" and place is not None:  # within reach of a spot in the place
        return _on_ground(scene, scene.place(place).polygon.buffer(robot.reach))
    if kind not in ("grasp", "inspect") or obj is None:
        return None
    centre = _pt(scene.object(obj).xy)
    lo, hi = (_inner(scene, robot, obj), robot.reach) if kind == "grasp" else (hazard_radius, robot.inspect_range)
    return _on_ground(scene, centre.buffer(hi).difference(centre.buffer(lo)) if hi > lo else Polygon())


def _on_ground(scene: SceneGraph, area: BaseGeometry) -> BaseGeometry:
    ground = [p.polygon for p in scene.places_intersecting(area) if p.traversable]
    return area.intersection(shapely.union_all(ground)) if ground else Polygon()


def pose_cover(scene: SceneGraph, robot: Robot, free_of: Callable[[frozenset[str], Mapping[str, float]], bool],
               region: BaseGeometry, every: frozenset[str], movable: frozenset[str], hazards: Mapping[str, float]) -> PoseCover:
    """Classify an empty pose region. `free_of(removed, hazards)`: whether some spot is free with
    the objects `removed` out of the way and `hazards` present; `every`: all movable objects.
    The candidates to blame are the `movable` objects still in place and the `hazards` that meet
    the region (greedy: remove all, put each back and keep it there while a spot stays free)."""
    objects = tuple(o.id for o in scene.objects_intersecting(region, robot.radius))
    mesh = bool(mesh_obstacles(scene, robot, region)) if len(scene.mesh_obstacles) else False
    if not free_of(every, {}):
        return PoseCover(True, objects=objects, mesh=mesh)
    near_m = [o for o in objects if o in movable]
    near_h = sorted(h.id for h in hazard_obstacles(scene, hazards) if h.polygon.intersects(region))  # as planning sees them
    back_m: set[str] = set()
    back_h: dict[str, float] = {}
    needed: set[str] = set()
    for o in sorted(set(near_m) | set(near_h)):
        m = back_m | ({o} if o in near_m else set())
        h = {**back_h, **({o: hazards[o]} if o in near_h else {})}
        if free_of(every - m, h):
            back_m, back_h = m, h
        else:
            needed.add(o)
    return PoseCover(False, frozenset(needed), objects, mesh)
