# The plan verifier as it was at commit bd7a5c9 (GEOS on every segment-place pair), kept
# unchanged as the oracle of tests/test_verify_bulk.py: the numpy clipping of sgplan/verify.py
# must give the same verdicts. Not used by the package.
"""The plan verifier: replays a plan's motion sequence on the FULL scene graph and checks the
execution semantics (docs/semantics.md), independently of the motion planner.

State: robot position, held object, object positions, safe set, visited places. Free space is
the union of traversable place polygons, minus each (not held) object's footprint or disk grown
by the robot radius (objects entirely above the robot's height are none), minus the mesh's
obstacles grown by the robot radius, minus the hazard disk of each suspicious object not yet
safe; the obstacle shapes come from `sgplan.motion.freespace`, as the motion level's do. Segments are checked as
segments (not only their vertices), locally: spatial-tree queries around each segment and cached
unions of the few nearby traversable polygons keep a city-scale path well under a second.

Tolerance policy (one number, `tolerance`): contact is allowed (a segment may touch a disk or run
along a boundary), a path may leave traversable space by at most `tolerance` of length (float
noise between adjacent polygons), and a place counts as visited only when the path reaches more
than `tolerance` deep into its interior, so a path along a shared boundary visits neither side.
The tolerance must be finite and within [0, MAX_TOLERANCE]: a larger slack would accept plans that
clip walls and hazards.

`Reported` holds only after a `Report` motion step executed while the robot's centre is in one of
the problem's `home` places; the action list is the planner's account and proves nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from collections.abc import Set
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry
from shapely.strtree import STRtree

from sgplan.errors import InputError
from sgplan.motion.freespace import MESH_PREFIX, Obstacle, dissolved, object_obstacle, scene_obstacles, too_close
from sgplan.plan import MAX_TOLERANCE, FollowPath, InspectObject, Pick, Plan, PlaceObject, Report
from sgplan.problem import Problem, Robot
from sgplan.scene.model import SceneGraph, SceneObject

if TYPE_CHECKING:
    from sgplan.motion import SceneContext

XY = tuple[float, float]


@dataclass(frozen=True)
class Verdict:
    """The outcome of replaying a plan; `violation` is the first one, as one line."""

    valid: bool
    violation: str | None
    step: int | None
    visited: tuple[str, ...]  # place ids in order of first visit
    safe: tuple[str, ...]
    goal_satisfied: bool
    reported: bool = False
    steps: int = 0
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "valid": self.valid,
            "violation": self.violation,
            "step": self.step,
            "steps": self.steps,
            "visited": list(self.visited),
            "safe": list(self.safe),
            "goal_satisfied": self.goal_satisfied,
            "reported": self.reported,
            "notes": list(self.notes),
        }


class _Violation(Exception):
    def __init__(self, step: int | None, message: str) -> None:
        super().__init__(message)
        self.step = step
        self.message = message


def _fmt(p: XY) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


class SceneIndex:
    """What verification reads of a scene for one robot body and never changes: the places'
    spatial tree and (on first use) the static obstacles' (objects at their scene positions,
    the mesh). Built per verification, or kept in a `SceneContext` by a caller that verifies
    many plans on one scene (about 0.06 s of a city verification)."""

    def __init__(self, scene: SceneGraph, robot: Robot | None) -> None:
        self.scene, self.robot = scene, robot
        self.polys = scene.polygons  # the scene's own array and tree: built once per scene
        self.trav = np.array([p.traversable for p in scene.places], dtype=bool)
        self.tree = scene.place_tree

    @cached_property
    def pos(self) -> dict[str, int]:
        """Place id -> index."""
        return {p.id: i for i, p in enumerate(self.scene.places)}

    @cached_property
    def obstacles(self) -> _Static:
        assert self.robot is not None
        static = scene_obstacles(self.scene, self.robot)
        shapes = np.array([ob.shape for ob in static], dtype=object)
        clear = np.array([ob.radius for ob in static], dtype=float)
        return _Static(static, shapes, clear, float(clear.max()) if len(static) else 0.0,
                       STRtree(shapes) if len(static) else None)

    @staticmethod
    def of(scene: SceneGraph, robot: Robot, context: SceneContext | None) -> SceneIndex:
        if context is None:
            return SceneIndex(scene, robot)
        return context.check(scene, robot).kept("verify.SceneIndex", lambda: SceneIndex(scene, robot))


@dataclass(frozen=True)
class _Static:
    obstacles: list[Obstacle]
    shapes: np.ndarray
    clear: np.ndarray
    max_clear: float
    tree: STRtree | None


class _Geometry:
    """Spatial indexes of one scene, with caches for one verification."""

    def __init__(self, scene: SceneGraph, tolerance: float, index: SceneIndex) -> None:
        self.scene = scene
        self.tol = tolerance
        self.polys, self.trav, self.tree = index.polys, index.trav, index.tree
        self._unions: dict[tuple[int, ...], BaseGeometry] = {}
        self._deep: dict[int, BaseGeometry] = {}

    # --- traversable space -------------------------------------------------------------
    def union(self, idx: Sequence[int]) -> BaseGeometry:
        key = tuple(sorted(int(i) for i in idx))
        u = self._unions.get(key)
        if u is None:
            u = shapely.union_all(self.polys[list(key)]) if key else shapely.Polygon()
            shapely.prepare(u)
            self._unions[key] = u
        return u

    def outside_length(self, geom: BaseGeometry, cand: Sequence[int]) -> float:
        """Length (or, for a point, distance) of `geom` outside the traversable candidates."""
        cand = [int(i) for i in cand if self.trav[i]]
        if not cand:
            return math.inf
        for i in cand:  # the common case: the segment lies inside one place
            if self.polys[i].covers(geom):
                return 0.0
        if isinstance(geom, Point):
            return float(self.union(cand).distance(geom))
        # Cut the places out of the segment one by one: line-polygon overlays, not a union of
        # the polygons (1,100 such unions took 1.7 s on a kitti 100x100 route).
        rest = geom
        for g in self.polys[cand].tolist():
            rest = rest.difference(g)
            if rest.is_empty:
                return 0.0
        return float(rest.length)

    def in_unions(self, segs: np.ndarray, todo: list[tuple[int, list[int]]]) -> set[int]:
        """Of the segments `todo` (index, candidate places), those (not points) that the union of
        their traversable candidates covers when these tile, all decided in one coverage union
        and one covers call; the others are measured by `outside_length`. A long segment crosses tens of places: cutting
        them out one by one took most of a kitti 160 verification."""
        rows = [(s, c) for s, cand in todo if segs[s].geom_type == "LineString" and len(c := [i for i in cand if self.trav[i]]) > 1]
        if not rows:
            return set()
        grid = np.full((len(rows), max(len(c) for _s, c in rows)), None, dtype=object)
        for r, (_s, c) in enumerate(rows):
            grid[r, :len(c)] = self.polys[c]
        idx = np.array([s for s, _c in rows])
        try:  # overlapping places (3D-place disks) are left to `outside_length`: their overlay
            unions = shapely.coverage_union_all(grid, axis=1)  # unions cost more than its cuts
        except GEOSException:  # "incorrectly noded": a vertex of one place inside another's edge
            return set()
        ok = dissolved(grid, unions, 1)
        ok[ok] = shapely.covers(unions[ok], segs[idx[ok]])
        return set(idx[ok].tolist())

    def covered(self, geom: BaseGeometry) -> bool:
        """Is the point/area `geom` inside traversable space, up to the tolerance?"""
        cand = self.tree.query(geom, predicate="intersects").tolist()
        if isinstance(geom, Point):
            return self.outside_length(geom, cand) <= self.tol
        cand = [i for i in cand if self.trav[i]]
        if any(self.polys[i].covers(geom) for i in cand):
            return True
        u = self.union(cand)
        return u.covers(geom) or float(geom.difference(u).area) <= self.tol * max(1.0, geom.length)

    # --- visits ------------------------------------------------------------------------
    def deep_all(self, idx: np.ndarray) -> np.ndarray:
        """`deep` of each place index, the missing ones shrunk in one vectorised call."""
        need = sorted({int(i) for i in idx.tolist()} - self._deep.keys())
        if need:
            shrunk = _deep_polygons(self.polys[need], self.tol)
            shapely.prepare(shrunk)
            self._deep.update(zip(need, shrunk.tolist()))
        return np.array([self._deep[i] for i in idx.tolist()], dtype=object)

    def entries(self, segs: np.ndarray, seg_i: np.ndarray, place_i: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Of the (segment, place) pairs, those where the segment enters the place's interior
        (by more than the tolerance), with the distance along the segment of the first entry."""
        # interior(place) ∩ interior(geom) non-empty; for a point its interior is itself
        m = shapely.relate_pattern(self.polys[place_i], segs[seg_i], "T********")
        seg_i, place_i = seg_i[m], place_i[m]
        deep = self.deep_all(place_i)
        m = shapely.relate_pattern(deep, segs[seg_i], "T********")
        seg_i, place_i, deep = seg_i[m], place_i[m], deep[m]
        inter = shapely.intersection(segs[seg_i], deep)
        coords, owner = shapely.get_coordinates(segs, return_index=True)
        starts = shapely.points(coords[np.searchsorted(owner, np.arange(len(segs)))])  # first vertices
        d = np.where(shapely.is_empty(inter), 0.0, shapely.distance(starts[seg_i], inter))
        return seg_i, place_i, d


def _deep_polygons(polys: np.ndarray, tol: float) -> np.ndarray:
    """`_deep_polygon` of each polygon, in one GEOS call."""
    if tol <= 0:
        return polys.copy()
    g = shapely.buffer(polys, -tol, quad_segs=16)  # Polygon.buffer's default, as _deep_polygon's
    return np.where(shapely.is_empty(g), polys, g)


def _deep_polygon(poly: BaseGeometry, tol: float) -> BaseGeometry:
    g = poly.buffer(-tol) if tol > 0 else poly
    return poly if g.is_empty else g  # a sliver thinner than the tolerance: its interior counts


def start_visits(scene: SceneGraph, xy: XY, *, tolerance: float = 1e-6) -> list[str]:
    """Ids of the places visited at time 0: those whose interior (shrunk by the tolerance) holds
    the start, or, on a shared boundary with no such place, every place covering it. The solver
    simplifies the goal with exactly these facts."""
    pt = Point(xy)
    cand = scene.places_at(*xy)
    inside = [p.id for p in cand if shapely.relate_pattern(_deep_polygon(p.polygon, tolerance), pt, "T********")]
    return inside or [p.id for p in cand]


def _segments(path: Sequence[XY]) -> list[BaseGeometry]:
    if len(path) == 1:
        return [Point(path[0])]
    return [Point(a) if a == b else LineString([a, b]) for a, b in zip(path[:-1], path[1:])]


def visited_places(scene: SceneGraph, path: Sequence[XY], *, tolerance: float = 1e-6) -> list[str]:
    """Ids of the places whose interior the path enters, in order of first visit."""
    if not path:
        return []
    geo = _Geometry(scene, tolerance, SceneIndex(scene, None))
    return [scene.places[i].id for i in _visit_order(geo, _segments(path), set())]


def _visit_order(geo: _Geometry, segs: list[BaseGeometry], already: set[int],
                 near: tuple[np.ndarray, np.ndarray] | None = None) -> list[int]:
    """The places the segments enter, in order of first entry; `near`: the (segment, place)
    pairs of the places' tree query on these segments, if already made."""
    if not segs:
        return []
    arr = np.array(segs, dtype=object)
    seg_i, place_i = geo.tree.query(arr, predicate="intersects") if near is None else near
    fresh = ~np.isin(place_i, np.fromiter(already, dtype=np.int64, count=len(already)))
    seg_i, place_i, d = geo.entries(arr, seg_i[fresh], place_i[fresh])
    order: list[int] = []
    seen = set(already)
    # segment by segment, each segment's places by distance of entry (then index)
    for k in np.lexsort((place_i, d, seg_i)).tolist():
        p = int(place_i[k])
        if p not in seen:
            seen.add(p)
            order.append(p)
    return order


@dataclass
class _State:
    pos: XY
    held: str | None = None
    positions: dict[str, XY] = field(default_factory=dict)
    safe: set[str] = field(default_factory=set)
    safe_order: list[str] = field(default_factory=list)
    visited: list[int] = field(default_factory=list)
    visited_set: set[int] = field(default_factory=set)


class _Replay:
    def __init__(self, problem: Problem, tolerance: float, index: SceneIndex) -> None:
        self.problem = problem
        self.scene = problem.scene
        self.tol = tolerance
        self.R = problem.robot.radius
        self.index = index
        self.geo = _Geometry(self.scene, tolerance, index)
        objs = self.scene.objects
        self.robot = problem.robot
        # Static obstacles at the scene's positions (objects below the robot's height, mesh).
        st = index.obstacles
        self.static, self.shapes, self.clear, self.max_clear, self.obj_tree = st.obstacles, st.shapes, st.clear, st.max_clear, st.tree
        self.state = _State(pos=problem.robot.start_xy, positions={o.id: o.xy for o in objs})
        self.moved: set[str] = set()  # objects whose position differs from the scene's
        self.reported = False

    # --- free space ----------------------------------------------------------------------
    def _object_hits(self, segs: list[BaseGeometry]) -> dict[int, tuple[str, float, float]]:
        """First colliding object per segment index: (object id, clearance, required)."""
        st = self.state
        hits: dict[int, tuple[str, float, float]] = {}
        arr = np.array(segs, dtype=object)
        if self.obj_tree is not None:
            si, oi = self.obj_tree.query(arr, predicate="dwithin", distance=self.max_clear)
            if len(si):
                d = shapely.distance(arr[si], self.shapes[oi])
                bad = too_close(d, self.clear[oi], -self.tol)
                for s, o, dd in zip(si[bad].tolist(), oi[bad].tolist(), d[bad].tolist()):
                    ob = self.static[o]
                    if ob.id in self.moved or ob.id == st.held:
                        continue
                    if s not in hits or dd < hits[s][1]:
                        hits[s] = (ob.id, dd, ob.radius)
        for oid in self.moved:  # moved objects: the same shape, at their current position
            ob = None if oid == st.held else object_obstacle(self.scene.object(oid), self.robot, st.positions[oid])
            if ob is None:
                continue
            d = shapely.distance(arr, ob.shape)
            for s in np.nonzero(too_close(d, ob.radius, -self.tol))[0].tolist():
                if s not in hits or d[s] < hits[s][1]:
                    hits[s] = (oid, float(d[s]), ob.radius)
        return hits

    def _hazard_hits(self, segs: list[BaseGeometry]) -> dict[int, tuple[str, float, float]]:
        st = self.state
        hits: dict[int, tuple[str, float, float]] = {}
        arr = np.array(segs, dtype=object)
        for oid, hz in self.problem.suspicious.items():
            if oid in st.safe or hz <= 0:
                continue
            # a held, un-inspected object carries its hazard along with the robot
            centre = st.pos if oid == st.held else st.positions[oid]
            d = shapely.distance(arr, Point(centre))
            for s in np.nonzero(too_close(d, hz, -self.tol))[0].tolist():
                if s not in hits:
                    hits[s] = (oid, float(d[s]), hz)
        return hits

    def _check_free(self, step: int, segs: list[BaseGeometry], what: str) -> tuple[np.ndarray, np.ndarray]:
        """Raise at the first segment (lowest index) that leaves free space; else return the
        (segment, place) pairs of the places' tree query (the visits need them too)."""
        arr = np.array(segs, dtype=object)
        seg_i, place_i = self.geo.tree.query(arr, predicate="intersects")
        cand: dict[int, list[int]] = {}
        for s, p in zip(seg_i.tolist(), place_i.tolist()):
            cand.setdefault(s, []).append(p)
        problems: dict[int, str] = {}
        # The common case, a segment inside one traversable place, for all segments in one call.
        inside = self.geo.trav[place_i]
        inside[inside] = shapely.covers(self.geo.polys[place_i[inside]], arr[seg_i[inside]])
        whole = set(seg_i[inside].tolist())
        whole |= self.geo.in_unions(arr, [(s, cand.get(s, [])) for s in range(len(segs)) if s not in whole])
        for s, g in enumerate(segs):
            if s in whole:
                continue
            out = self.geo.outside_length(g, cand.get(s, []))
            if out > self.tol:
                extra = "" if math.isinf(out) else f" ({out:.3g} m outside)"
                problems[s] = f"leaves traversable space{extra}"
        for s, (oid, d, need) in self._object_hits(segs).items():
            what_hit = "the mesh" if oid.startswith(MESH_PREFIX) else f"object {oid!r}"
            problems.setdefault(s, f"collides with {what_hit} (clearance {d:.3f} < {need:.3f})")
        for s, (oid, d, hz) in self._hazard_hits(segs).items():
            problems.setdefault(s, f"enters the hazard of un-inspected object {oid!r} (distance {d:.3f} < {hz:.3f})")
        if problems:
            s = min(problems)
            g = segs[s]
            if isinstance(g, Point):
                where = f"point {_fmt((g.x, g.y))}"
            else:
                (ax, ay), (bx, by) = g.coords
                where = f"segment {s} {_fmt((ax, ay))}->{_fmt((bx, by))}"
            raise _Violation(step, f"step {step} ({what}): {where} {problems[s]}")
        return seg_i, place_i

    # --- steps ---------------------------------------------------------------------------
    def follow(self, step: int, m: FollowPath) -> None:
        st = self.state
        first = m.path[0]
        if math.dist(first, st.pos) > self.tol:
            raise _Violation(step, f"step {step} (FollowPath): path starts at {_fmt(first)} but the robot is at {_fmt(st.pos)}")
        for v in m.path:
            if not all(math.isfinite(c) for c in v):
                raise _Violation(step, f"step {step} (FollowPath): non-finite vertex {v!r}")
        segs = _segments(m.path)
        near = self._check_free(step, segs, "FollowPath")
        for p in _visit_order(self.geo, segs, st.visited_set, near):
            st.visited_set.add(p)
            st.visited.append(p)
        st.pos = m.path[-1]

    def _object(self, step: int, kind: str, oid: str) -> None:
        if oid not in self.state.positions:
            raise _Violation(step, f"step {step} ({kind}): unknown object {oid!r}")

    def inspect(self, step: int, m: InspectObject) -> None:
        st = self.state
        self._object(step, "InspectObject", m.object)
        if m.object not in self.problem.suspicious:
            raise _Violation(step, f"step {step} (InspectObject): object {m.object!r} is not suspicious")
        d = math.dist(st.pos, st.positions[m.object] if m.object != st.held else st.pos)
        rng = self.problem.robot.inspect_range
        if d > rng + self.tol:
            raise _Violation(step, f"step {step} (InspectObject): object {m.object!r} is {d:.3f} m away, beyond inspect_range {rng:g}")
        self._check_free(step, [Point(st.pos)], "InspectObject")  # e.g. a plan starting in a hazard
        if m.object not in st.safe:
            st.safe.add(m.object)
            st.safe_order.append(m.object)

    def _stands_at(self, step: int, kind: str, robot: XY | None) -> None:
        """A Pick or Place that says where the robot stands must say where it is."""
        if robot is not None and math.dist(robot, self.state.pos) > self.tol:
            raise _Violation(step, f"step {step} ({kind}): robot given at {_fmt(robot)} but it is at {_fmt(self.state.pos)}")

    def pick(self, step: int, m: Pick) -> None:
        st = self.state
        self._object(step, "Pick", m.object)
        self._stands_at(step, "Pick", m.robot)
        if st.held is not None:
            raise _Violation(step, f"step {step} (Pick): the hand already holds {st.held!r}")
        if m.object not in self.problem.movable:
            raise _Violation(step, f"step {step} (Pick): object {m.object!r} is not movable")
        if m.object in self.problem.suspicious and m.object not in st.safe:
            raise _Violation(step, f"step {step} (Pick): object {m.object!r} is suspicious and not inspected")
        d = math.dist(st.pos, st.positions[m.object])
        reach = self.problem.robot.reach
        if d > reach + self.tol:
            raise _Violation(step, f"step {step} (Pick): object {m.object!r} is {d:.3f} m away, beyond reach {reach:g}")
        st.held = m.object
        self.moved.add(m.object)

    def place(self, step: int, m: PlaceObject) -> None:
        st = self.state
        self._object(step, "Place", m.object)
        if st.held != m.object:
            raise _Violation(step, f"step {step} (Place): object {m.object!r} is not held")
        self._stands_at(step, "Place", m.robot)
        pos = m.position
        if not all(math.isfinite(c) for c in pos):
            raise _Violation(step, f"step {step} (Place): non-finite position {pos!r}")
        d = math.dist(st.pos, pos)
        reach = self.problem.robot.reach
        if d > reach + self.tol:
            raise _Violation(step, f"step {step} (Place): position {_fmt(pos)} is {d:.3f} m away, beyond reach {reach:g}")
        obj = self.scene.object(m.object)
        if too_close(shapely.distance(obj.shape_at(pos), Point(st.pos)), obj.clearance(self.R), -self.tol):
            raise _Violation(step, f"step {step} (Place): object {m.object!r} at {_fmt(pos)} would overlap the robot")
        for oid, q in st.positions.items():
            if oid != m.object and _overlap(obj, pos, self.scene.object(oid), q, self.tol):
                raise _Violation(step, f"step {step} (Place): object {m.object!r} at {_fmt(pos)} overlaps object {oid!r}")
        area = obj.footprint_at(pos) or (Point(pos).buffer(obj.radius, 32) if obj.radius > 0 else Point(pos))
        if not self.geo.covered(area):
            raise _Violation(step, f"step {step} (Place): object {m.object!r} at {_fmt(pos)} is not inside traversable space")
        st.positions[m.object] = pos
        st.held = None

    def report(self, step: int) -> None:
        pos = Point(self.state.pos)
        home = [self.scene.place_index[h] for h in self.problem.home]
        if not home:
            raise _Violation(step, f"step {step} (Report): the problem has no home place to report at")
        if not any(p.traversable and p.polygon.distance(pos) <= self.tol for p in home):
            names = ", ".join(self.problem.home[:5])
            raise _Violation(step, f"step {step} (Report): robot at {_fmt(self.state.pos)} is in no home place ({names})")
        self.reported = True

    def final_positions(self) -> dict[str, XY]:
        """Where each object stands at the end; a held object stands in no place."""
        st = self.state
        return {o: xy for o, xy in st.positions.items() if o != st.held}


def _overlap(a: SceneObject, pa: XY, b: SceneObject, pb: XY, tol: float) -> bool:
    """Whether two objects at these positions overlap by more than the tolerance."""
    if a.footprint is None and b.footprint is None:
        return math.dist(pa, pb) < a.radius + b.radius - tol
    ga = a.shape_at(pa).buffer(a.clearance(0.0) - tol)
    gb = b.shape_at(pb).buffer(b.clearance(0.0))
    return bool(ga.intersects(gb))  # an empty ga (shrunk away by the tolerance) meets nothing


def _true_atoms(rep: _Replay, wanted: Set[Any]) -> set[Any]:
    """The atoms of `wanted` (the goal's) that hold on the final state: a long route visits tens
    of thousands of places, the goal names a few."""
    from sgplan.goals import OBJECT_AT_PLACE, VISITED_PLACE, object_at, reported, safe

    st = rep.state
    scene = rep.scene
    ids = {scene.places[i].id for i in st.visited}
    atoms: set[Any] = {a for a in wanted if a.pred == VISITED_PLACE and a.args[0] in ids}
    atoms |= {safe(o) for o in st.safe}
    final = rep.final_positions()
    if final and any(a.pred == OBJECT_AT_PLACE for a in wanted):
        objs = list(final)
        pts = shapely.points(np.array([final[o] for o in objs], dtype=float))
        oi, pi = rep.geo.tree.query(pts, predicate="intersects")
        for o, p in zip(oi.tolist(), pi.tolist()):
            atoms.add(object_at(objs[o], scene.places[p].id))
    if rep.reported:
        atoms.add(reported())
    return atoms


def verify_plan(plan: Plan, problem: Problem, *, tolerance: float = 1e-6, context: SceneContext | None = None) -> Verdict:
    """Replay `plan` on the full scene of `problem`; the Verdict names the first violation.
    `context`: the scene's `SceneContext`, which keeps the verifier's `SceneIndex` across calls."""
    from sgplan.goals import REPORTED, atoms_of, evaluate, read_goal

    if not (isinstance(tolerance, (int, float)) and 0 <= tolerance <= MAX_TOLERANCE):  # NaN fails too
        raise InputError(f"tolerance must be a finite number in [0, {MAX_TOLERANCE:g}] m, got {tolerance!r}")
    # a bad goal is bad input (GoalError), not an invalid plan
    formula = read_goal(problem.goal, problem.scene, problem.suspicious)
    rep = _Replay(problem, float(tolerance), SceneIndex.of(problem.scene, problem.robot, context))
    st = rep.state
    notes: list[str] = []

    # Time 0: the start place(s) whose interior holds the start; on a shared boundary, the
    # places covering it (the compiler treats the start place as visited in any case).
    at0 = set(start_visits(rep.scene, st.pos, tolerance=float(tolerance)))
    for i in sorted(rep.index.pos[p] for p in at0):
        st.visited_set.add(i)
        st.visited.append(i)

    def verdict(violation: str | None, step: int | None, goal_ok: bool) -> Verdict:
        return Verdict(
            valid=violation is None and goal_ok,
            violation=violation,
            step=step,
            visited=tuple(rep.scene.places[i].id for i in st.visited),
            safe=tuple(st.safe_order),
            goal_satisfied=goal_ok,
            reported=rep.reported,
            steps=len(plan.motion),
            notes=tuple(notes),
        )

    if plan.status != "solved":
        return verdict(f"plan status is {plan.status!r}", None, False)
    try:
        for k, m in enumerate(plan.motion):
            if isinstance(m, FollowPath):
                rep.follow(k, m)
            elif isinstance(m, InspectObject):
                rep.inspect(k, m)
            elif isinstance(m, Pick):
                rep.pick(k, m)
            elif isinstance(m, PlaceObject):
                rep.place(k, m)
            elif isinstance(m, Report):
                rep.report(k)
            else:  # pragma: no cover - plan.py only builds the four kinds
                raise _Violation(k, f"step {k}: unknown motion step {m!r}")
    except _Violation as v:
        return verdict(v.message, v.step, False)

    if rep.reported:
        notes.append(f"{REPORTED} is true: the robot reported from a home place")
    ok = bool(evaluate(formula, _true_atoms(rep, set(atoms_of(formula)))))
    if not ok:
        goal = " ".join(problem.goal.split())
        goal = goal if len(goal) <= 120 else goal[:117] + "..."
        return verdict(f"goal not satisfied on the final state: {goal}", None, False)
    return verdict(None, None, True)
