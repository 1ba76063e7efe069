"""The changes of a replanning episode's world: pure functions (situation, rng) -> Event.

Each generator looks at what the robot is about to do (`Situation`: the scene in force, the
remaining route, where the robot stands, what the goal names) and returns one change of the
world, expressed as the session's `changes` body (`sgplan.scene.changes`) or, for a loop closure,
as a whole new scene; `None` when the situation offers nothing to change (no movable object, no
place left to close). The kinds (docs/changing-world.md):

- `obstacle`: a fixed object appears on the next stretch of path (its disk, grown by the robot's
  radius, meets the stretch ahead of the robot).
- `suspicious`: a suspicious object appears beside the route (its hazard disk stays clear of the
  remaining route: the plan still holds, the planner must know of it).
- `door`: a place the remaining route crosses becomes untraversable (a door closes).
- `moved`: a person moves an object (the one the robot put down first, else a movable one, else
  one near the route) by 0.6-2.5 m to a free spot.
- `drift`: a loop closure: every position moved by one rigid transform (up to 0.3 m and 2 deg)
  and each object by up to 5 cm more.
- `gone`: an object near the route disappears.
- `new-places`: places held back at the episode's start appear (`reveal`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from sgplan.scene.model import Place, SceneGraph, SceneObject

XY = tuple[float, float]
MAX_SHIFT_M = 0.3  # drift: the rigid transform's translation, at most
MAX_TURN_DEG = 2.0  # and its rotation
NOISE_M = 0.05  # each object's own displacement on top, at most
SEAM_M = 1e-7  # drift: how much each moved place grows so that neighbours still touch
NEW_ID = "ev"  # prefix of the objects an event adds (ids the scene does not have)


@dataclass(frozen=True)
class Situation:
    """What an event generator sees: the world in force and what the robot is about to do."""

    scene: SceneGraph
    at: XY  # where the robot stands
    radius: float  # the robot's footprint radius
    next_stretch: tuple[XY, ...]  # the next FollowPath's points (empty: no motion ahead)
    route: tuple[XY, ...]  # every remaining FollowPath's points, in order
    keep: frozenset[str] = frozenset()  # ids no event may remove, close or move (the goal's, the hand's)
    movable: tuple[str, ...] = ()
    placed: tuple[str, ...] = ()  # objects the robot has put down
    serial: int = 0  # makes the ids of added objects unique within an episode


@dataclass(frozen=True)
class Rigid:
    """x' = R(theta) (x - centre) + centre + shift."""

    theta: float
    shift: XY
    centre: XY

    def apply(self, xy: XY) -> XY:
        c, s = math.cos(self.theta), math.sin(self.theta)
        dx, dy = xy[0] - self.centre[0], xy[1] - self.centre[1]
        return (c * dx - s * dy + self.centre[0] + self.shift[0], s * dx + c * dy + self.centre[1] + self.shift[1])

    def coords(self, xy: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.theta), math.sin(self.theta)
        d = xy - np.asarray(self.centre)
        return np.column_stack((c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1])) + np.asarray(self.centre) + np.asarray(self.shift)


@dataclass(frozen=True)
class Event:
    """One change of the world. `changes` (the session's body) or `scene` (a whole snapshot);
    `suspicious`: objects it makes suspicious (the problem's side); `moved`: objects a person
    moved, with where they stand now; `transform`: the loop closure's, for the robot's position."""

    kind: str
    changes: Mapping[str, Any] | None = None
    scene: SceneGraph | None = None
    suspicious: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    moved: Mapping[str, XY] = field(default_factory=lambda: MappingProxyType({}))
    removed: tuple[str, ...] = ()
    transform: Rigid | None = None
    note: str = ""


# --- records of the session's changes body (sgplan-scene/1 nodes) --------------------------
def place_record(p: Place, polygon: Any = None, **overrides: Any) -> dict[str, Any]:
    poly = p.polygon if polygon is None else polygon
    rec: dict[str, Any] = {"id": p.id, "polygon": [list(c) for c in list(poly.exterior.coords)[:-1]],
                           "terrain": p.terrain, "traversable": p.traversable, "region": p.region}
    if poly.interiors:
        rec["holes"] = [[list(c) for c in list(h.coords)[:-1]] for h in poly.interiors]
    rec.update(overrides)
    return rec


def object_record(o: SceneObject) -> dict[str, Any]:
    rec: dict[str, Any] = {"id": o.id, "label": o.label, "position": list(o.position), "radius": o.radius, "place": o.place}
    if o.footprint is not None:
        rec["footprint"] = [list(c) for c in o.footprint]
    if o.z_range is not None:
        rec["z_range"] = list(o.z_range)
    return rec


# --- helpers -------------------------------------------------------------------------------
def _line(points: Sequence[XY]) -> LineString | Point:
    return LineString(points) if len(points) > 1 else Point(points[0])


def _point_along(points: Sequence[XY], s: float) -> XY:
    p = LineString(points).interpolate(s)
    return (p.x, p.y)


def _clear_of_objects(scene: SceneGraph, xy: XY, clearance: float, skip: str | None = None) -> bool:
    return all(o.id == skip or o.shape_at().distance(Point(xy)) > o.clearance(0.0) + clearance
               for o in scene.objects_intersecting(Point(xy), clearance + 2.0))


def _new_object(sit: Situation, label: str, xy: XY, radius: float) -> SceneObject:
    place = sit.scene.place_at(*xy)
    oid = f"{NEW_ID}{sit.serial}"
    while oid in sit.scene.object_index or oid in sit.scene.place_index:
        oid += "x"
    return SceneObject(id=oid, label=label, position=(xy[0], xy[1], 0.0), radius=radius, place=place.id if place else None)


def _near_route(sit: Situation, ids: Sequence[str], within: float) -> list[str]:
    if not sit.route:
        return []
    line = _line(sit.route)
    return [i for i in ids if sit.scene.object_index[i].shape_at().distance(line) <= within]


# --- the generators ----------------------------------------------------------------------
def obstacle(sit: Situation, rng: np.random.Generator) -> Event | None:
    """A fixed box on the next stretch, beyond the robot's reach of it."""
    if len(sit.next_stretch) < 2:
        return None
    length = LineString(sit.next_stretch).length
    radius = float(rng.uniform(0.25, 0.45))
    lo = radius + sit.radius + 0.6  # never on the robot
    for _ in range(20):
        if lo >= length:
            return None
        xy = _point_along(sit.next_stretch, float(rng.uniform(lo, min(length, lo + 5.0))))
        if math.dist(xy, sit.at) > lo and sit.scene.place_at(*xy) is not None:
            o = _new_object(sit, "box", xy, radius)
            return Event("obstacle", changes={"objects": {"add": [object_record(o)]}}, note=o.id)
    return None


def suspicious(sit: Situation, rng: np.random.Generator) -> Event | None:
    """A suspicious object off the route: its hazard disk clear of the remaining route."""
    if len(sit.route) < 2:
        return None
    line = LineString(sit.route)
    hazard = float(rng.uniform(0.5, 1.0))
    for _ in range(30):
        base = _point_along(sit.route, float(rng.uniform(0.0, line.length)))
        angle = float(rng.uniform(0.0, 2 * math.pi))
        off = hazard + sit.radius + float(rng.uniform(0.3, 1.2))
        xy = (base[0] + off * math.cos(angle), base[1] + off * math.sin(angle))
        if line.distance(Point(xy)) > hazard + sit.radius + 0.2 and math.dist(xy, sit.at) > hazard + sit.radius + 0.5 \
                and sit.scene.place_at(*xy) is not None:
            o = _new_object(sit, "suspicious_bag", xy, 0.2)
            return Event("suspicious", changes={"objects": {"add": [object_record(o)]}}, suspicious={o.id: hazard}, note=o.id)
    return None


def door(sit: Situation, rng: np.random.Generator) -> Event | None:
    """A place the remaining route crosses becomes untraversable: one whose closing cuts the
    route, leaves a way round to the route's end and is a door, as many of these as it can."""
    if len(sit.route) < 2:
        return None
    line, here = LineString(sit.route), Point(sit.at)
    crossed = [p for p in sit.scene.places_intersecting(line)
               if p.traversable and p.id not in sit.keep and p.polygon.distance(here) > sit.radius + 0.3
               and p.polygon.intersection(line).length > 0.05]
    if not crossed:
        return None
    # one that cuts the route (overlapping places may cover it), then one that leaves a way
    # round (a room with one door ends the task), then a door
    rank = {p.id: (not _cuts(sit, p, line), not _way_round(sit, p.id), p.terrain != "door") for p in crossed}
    best = min(rank.values())
    pool = sorted((p for p in crossed if rank[p.id] == best), key=lambda p: p.id)
    p = pool[int(rng.integers(len(pool)))]
    return Event("door", changes={"places": {"change": [place_record(p, traversable=False)]}}, note=p.id)


def _cuts(sit: Situation, place: Place, line: LineString) -> bool:
    """Whether the route leaves free space once `place` is closed: part of its stretch inside
    the place lies in no other traversable place."""
    inside = place.polygon.intersection(line)
    others = [p.polygon for p in sit.scene.places_intersecting(inside) if p.id != place.id and p.traversable]
    return (inside.difference(shapely.union_all(others)) if others else inside).length > 1e-3


def _way_round(sit: Situation, closed: str) -> bool:
    """Whether the route's end is still reachable from the robot's place without `closed`."""
    here, end = sit.scene.place_at(*sit.at), sit.scene.place_at(*sit.route[-1])
    if here is None or end is None or end.id == closed:
        return False
    return end.id in sit.scene.reachable(here.id, avoid={closed}, until={end.id})


def moved(sit: Situation, rng: np.random.Generator) -> Event | None:
    """A person moves an object: the first one the robot put down, else a movable one, else
    one within 3 m of the route; to a free spot 0.6-2.5 m away (beyond the 0.5 m at which
    a put-down object counts as moved)."""
    scene = sit.scene
    free = [o for o in scene.objects if o.id not in sit.keep]
    pool = [o for o in sit.placed if o in scene.object_index and o not in sit.keep][:1] \
        or sorted(set(sit.movable) & {o.id for o in free}) or _near_route(sit, [o.id for o in free], 3.0)
    if not pool:
        return None
    obj = scene.object_index[pool[int(rng.integers(len(pool)))]]
    for _ in range(30):
        d, a = float(rng.uniform(0.6, 2.5)), float(rng.uniform(0.0, 2 * math.pi))
        xy = (obj.xy[0] + d * math.cos(a), obj.xy[1] + d * math.sin(a))
        spot = scene.place_at(*xy)
        if spot is not None and spot.traversable and math.dist(xy, sit.at) > obj.clearance(sit.radius) + 0.5 + _extent(obj) \
                and _clear_of_objects(scene, xy, _extent(obj) + 0.1, skip=obj.id):
            new = _moved_object(obj, xy, spot.id)
            return Event("moved", changes={"objects": {"change": [object_record(new)]}}, moved={obj.id: xy}, note=obj.id)
    return None


def _extent(o: SceneObject) -> float:
    """How far the object reaches from its position."""
    if o.footprint is None:
        return o.radius
    return max(math.dist(o.xy, c) for c in o.footprint)


def _moved_object(o: SceneObject, xy: XY, place: str | None) -> SceneObject:
    fp = None if o.footprint is None else tuple((x - o.xy[0] + xy[0], y - o.xy[1] + xy[1]) for x, y in o.footprint)
    return replace(o, position=(xy[0], xy[1], o.position[2]), footprint=fp, place=place)


def gone(sit: Situation, rng: np.random.Generator) -> Event | None:
    """An object within 5 m of the route (else anywhere) disappears."""
    ids = [o.id for o in sit.scene.objects if o.id not in sit.keep and o.id not in sit.placed]
    pool = sorted(_near_route(sit, ids, 5.0) or ids)
    if not pool:
        return None
    oid = pool[int(rng.integers(len(pool)))]
    return Event("gone", changes={"objects": {"remove": [oid]}}, removed=(oid,), note=oid)


def drift(sit: Situation, rng: np.random.Generator) -> Event | None:
    """A loop closure: one rigid transform of everything about the scene's centre, each object
    (but those within reach of the robot, which keeps its clearance) moved by up to 5 cm more."""
    x0, y0, x1, y1 = sit.scene.bounds
    shift = rng.uniform(-1.0, 1.0, 2)
    shift *= float(rng.uniform(0.0, MAX_SHIFT_M)) / max(float(np.linalg.norm(shift)), 1e-9)
    t = Rigid(math.radians(float(rng.uniform(-MAX_TURN_DEG, MAX_TURN_DEG))), (float(shift[0]), float(shift[1])),
              ((x0 + x1) / 2, (y0 + y1) / 2))
    return Event("drift", scene=transformed(sit.scene, t, rng, near=sit.at, keep_clear=sit.radius + 0.3), transform=t,
                 note=f"{math.degrees(t.theta):.2f} deg, {math.hypot(*t.shift):.3f} m")


def transformed(scene: SceneGraph, t: Rigid, rng: np.random.Generator | None = None, near: XY | None = None,
                keep_clear: float = 0.0) -> SceneGraph:
    """`scene` moved by `t`; with `rng`, each object by up to NOISE_M more unless within
    `keep_clear` of its own reach from `near`."""
    polys = moved_polygons(scene.polygons, t)
    places = [replace(p, polygon=g) for p, g in zip(scene.places, polys.tolist())]
    objects = []
    for o in scene.objects:
        xy = t.apply(o.xy)
        if rng is not None and (near is None or math.dist(o.xy, near) > _extent(o) + keep_clear + 2 * NOISE_M):
            a, r = float(rng.uniform(0, 2 * math.pi)), NOISE_M * math.sqrt(float(rng.uniform()))
            xy = (xy[0] + r * math.cos(a), xy[1] + r * math.sin(a))
        fp = None if o.footprint is None else tuple(_rigid_about(t, o.xy, xy, c) for c in o.footprint)
        objects.append(replace(o, position=(xy[0], xy[1], o.position[2]), footprint=fp))
    return SceneGraph.assemble(scene.name, places, scene.edges, objects, scene.regions, dict(scene.metadata))


def moved_polygons(polygons: np.ndarray, t: Rigid) -> np.ndarray:
    """The polygons moved by `t`, each grown by SEAM_M (mitred: the same vertices): a rotation
    leaves a vertex that lay on a neighbour's edge a hair off it in floating point, and those
    slits would cut the free space (the union of the places) apart. The rare sliver that
    rounding makes self-intersect is repaired (buffer 0, its largest part)."""
    out = shapely.buffer(shapely.transform(polygons, t.coords), SEAM_M, join_style="mitre")
    for k in np.flatnonzero(~shapely.is_valid(out)).tolist():
        fixed = out[k].buffer(0)
        out[k] = max(getattr(fixed, "geoms", [fixed]), key=lambda g: g.area)
    return out


def _rigid_about(t: Rigid, old: XY, new: XY, corner: XY) -> XY:
    """A footprint corner turned with the transform and carried with its object's position."""
    c, s = math.cos(t.theta), math.sin(t.theta)
    dx, dy = corner[0] - old[0], corner[1] - old[1]
    return (new[0] + c * dx - s * dy, new[1] + s * dx + c * dy)


Generator = Callable[[Situation, np.random.Generator], "Event | None"]
GENERATORS: dict[str, Generator] = {
    "obstacle": obstacle, "suspicious": suspicious, "door": door, "moved": moved, "drift": drift, "gone": gone,
}
# the kinds after which the remaining task is possible as it was (the stability criterion:
# drift, an object off the route, new places)
TASK_KEPT = ("drift", "suspicious", "new-places")
KINDS = (*GENERATORS, "new-places")
