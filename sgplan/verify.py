"""The plan verifier: replays a plan's motion sequence on the FULL scene graph and checks the
execution semantics (docs/semantics.md), independently of the motion planner.

State: robot position, held object, object positions, safe set, visited places. Free space is
the union of traversable place polygons, minus each (not held) object's footprint or disk grown
by the robot radius (objects entirely above the robot's height are none), minus the mesh's
obstacles grown by the robot radius, minus the hazard disk of each suspicious object not yet
safe; the obstacle shapes come from `sgplan.motion.freespace`, as the motion level's do. Segments are checked as
segments (not only their vertices), locally: spatial-tree queries around each segment give its
candidate places. Where these are convex, the segments are clipped against them in numpy
(`sgplan.clip`) for all (segment, place) pairs of a motion step at once: a segment surely inside
traversable space, a place surely entered or surely not, and bounds on where it is first
entered come out of that; only what its error margins leave open (and non-convex places, and
small steps) is asked of GEOS, by the same predicates as before, so the verdicts do not depend
on the arithmetic. A 100 km kitti route (3,000 segments, 25,000 places) takes about 0.1 s.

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
from operator import attrgetter
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry
from shapely.strtree import STRtree

from sgplan.clip import EPS, ROUNDING, SHRINK_ERROR, Distances, Edges, Spans, meets_box
from sgplan.errors import InputError
from sgplan.motion.freespace import MESH_PREFIX, Obstacle, dissolved, object_obstacle, scene_obstacles, too_close
from sgplan.plan import MAX_TOLERANCE, FollowPath, InspectObject, Pick, Plan, PlaceObject, Report
from sgplan.problem import Problem, Robot
from sgplan.scene.model import SceneGraph, SceneObject

if TYPE_CHECKING:
    from sgplan.motion import SceneContext

XY = tuple[float, float]
FEW_PAIRS = 64  # segment-place pairs of a motion step below which GEOS decides them all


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
        # per place, learnt on first use: 1 convex (clipped in numpy), 0 not (GEOS), -1 unknown
        self.convex = np.full(len(scene.places), -1, dtype=np.int8)

    @property
    def pos(self) -> dict[str, int]:
        """Place id -> index: the scene's own (the motion level's too), not a copy per index."""
        return self.scene.place_position

    @cached_property
    def obstacles(self) -> _Static:
        assert self.robot is not None
        static = scene_obstacles(self.scene, self.robot)
        shapes = _shapes(static)
        clear = np.array([ob.radius for ob in static], dtype=float)
        return _Static(static, shapes, clear, float(clear.max()) if len(static) else 0.0,
                       STRtree(shapes) if len(static) else None)

    @staticmethod
    def of(scene: SceneGraph, robot: Robot, context: SceneContext | None) -> SceneIndex:
        if context is None:
            return SceneIndex(scene, robot)
        return context.check(scene, robot).kept("verify.SceneIndex", lambda: SceneIndex(scene, robot))


def _shapes(static: list[Obstacle]) -> np.ndarray:
    """Each obstacle's `shape`: its footprint, or the Point at its position, made in one call
    (one Point at a time took 0.13 s of kitti 160's 8,559 barrels)."""
    shapes = np.array([ob.footprint for ob in static] + [None], dtype=object)[:-1]  # never 2D
    bare = np.array([ob.footprint is None for ob in static], dtype=bool)
    if bare.any():
        shapes[bare] = shapely.points(np.array([ob.xy for ob in static], dtype=float).reshape(-1, 2)[bare])
    return shapes


@dataclass(frozen=True)
class _Static:
    obstacles: list[Obstacle]
    shapes: np.ndarray
    clear: np.ndarray
    max_clear: float
    tree: STRtree | None


@dataclass(frozen=True)
class _Segments:
    """One motion step's segments in bulk: the geometries (a Point where a segment has no
    length), their ends, and the (segment, place) pairs to look at: every pair that intersects,
    and, for convex places (`convex`), some whose boxes only meet; `at`: a convex pair's place
    in `edges`, the clipping edges."""

    geoms: np.ndarray
    a: np.ndarray
    b: np.ndarray
    line: np.ndarray
    si: np.ndarray
    pi: np.ndarray
    convex: np.ndarray
    at: np.ndarray
    edges: Edges | None  # None: no pair is clipped

    @cached_property
    def length(self) -> np.ndarray:
        return np.hypot(*(self.b - self.a).T)

    @cached_property
    def clippable(self) -> np.ndarray:
        """The pairs of a line segment and a convex place, ascending."""
        return np.nonzero(self.line[self.si] & self.convex)[0]

    @cached_property
    def distances(self) -> Distances:
        """The clippable pairs' signed distances, shared by the free-space and visit checks."""
        k = self.clippable
        assert self.edges is not None  # there are clippable pairs
        return Distances.of(self.a[self.si[k]], self.b[self.si[k]], self.edges, self.at[k])

    def spans(self, k: np.ndarray, depth: float, slack: np.ndarray) -> Spans:
        """The clippable pairs `k` (ascending) clipped at `depth`."""
        return self.distances.spans(np.searchsorted(self.clippable, k), depth, slack)

    @cached_property
    def extent(self) -> np.ndarray:
        """Per pair, the largest absolute coordinate of the segment and the (convex) place:
        rounding errors of GEOS's own arithmetic scale with it."""
        ends = np.maximum(np.maximum(np.abs(self.a[:, 0]), np.abs(self.a[:, 1])),
                          np.maximum(np.abs(self.b[:, 0]), np.abs(self.b[:, 1])))[self.si]
        if self.edges is None or not self.convex.any():
            return ends
        return np.where(self.convex, np.maximum(ends, self.edges.extent[self.at]), ends)


def _bulk(geo: _Geometry, path: Sequence[XY]) -> _Segments:
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    a, b = (pts, pts) if len(pts) == 1 else (pts[:-1], pts[1:])
    line = (a[:, 0] != b[:, 0]) | (a[:, 1] != b[:, 1])
    if line.all():
        geoms = shapely.linestrings(np.stack([a, b], axis=1))
    else:
        geoms = np.empty(len(a), dtype=object)
        geoms[line] = shapely.linestrings(np.stack([a[line], b[line]], axis=1))
        geoms[~line] = shapely.points(a[~line])
    si, pi = geo.tree.query(geoms)  # boxes only: the clipping decides the convex places' pairs
    if len(si) < FEW_PAIRS:  # GEOS's own predicates cost less than setting the clipping up
        si, pi = geo.tree.query(geoms, predicate="intersects")
        return _Segments(geoms, a, b, line, si, pi, np.zeros(len(si), dtype=bool), np.zeros_like(si), None)
    places, inv = np.unique(pi, return_inverse=True)
    near = meets_box(a[si], b[si], shapely.bounds(geo.polys[places])[inv.reshape(-1)])  # a long
    si, pi = si[near], pi[near]  # diagonal's box holds many places the diagonal misses
    places = np.unique(pi)
    clip = places[geo.convex[places] != 0]
    edges = Edges.of(geo.polys[clip])
    geo.convex[clip] = edges.convex
    convex = geo.convex[pi] == 1
    if not convex.all():  # GEOS decides the others: only the pairs that intersect, as before
        keep = convex.copy()
        keep[~convex] = shapely.intersects(geo.polys[pi[~convex]], geoms[si[~convex]])
        si, pi, convex = si[keep], pi[keep], convex[keep]
    at = np.where(convex, np.searchsorted(clip, pi), 0)
    return _Segments(geoms, a, b, line, si, pi, convex, at, edges)


class _Geometry:
    """Spatial indexes of one scene, with caches for one verification."""

    def __init__(self, scene: SceneGraph, tolerance: float, index: SceneIndex) -> None:
        self.scene = scene
        self.tol = tolerance
        self.polys, self.trav, self.tree, self.convex = index.polys, index.trav, index.tree, index.convex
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

    def sure_free(self, sg: _Segments) -> np.ndarray:
        """Per segment: does it surely lie in traversable space up to the tolerance? The sure
        spans of the convex traversable places around it cover all of it but less than the
        tolerance, with room for the rounding of GEOS's measure; the other segments are GEOS's
        (`outside_length`), so no verdict turns on this arithmetic."""
        if not sg.convex.any():
            return np.zeros(len(sg.a), dtype=bool)
        k = np.nonzero(self.trav[sg.pi] & sg.line[sg.si] & sg.convex)[0]
        s = sg.si[k]
        sp = sg.spans(k, 0.0, np.zeros(len(k)))
        ok = sp.sure
        covered = _union_length(s[ok], sp.sure_lo[ok], sp.sure_hi[ok], len(sg.a))
        n = np.bincount(sg.si, minlength=len(sg.a))
        scale = np.zeros(len(sg.a))
        np.maximum.at(scale, sg.si, sg.extent)
        room = (ROUNDING * (scale + sg.length) + 8 * EPS * len(sg.a) * sg.length) * (n + 2)
        # a segment that meets no traversable place is off it however short (`outside_length`)
        meets = np.bincount(s[ok], minlength=len(sg.a)) > 0
        return sg.line & meets & ((1.0 - covered) * sg.length <= self.tol - room)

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
        if not len(seg_i):
            return seg_i, place_i, np.zeros(0)
        deep = self.deep_all(place_i)
        m = shapely.relate_pattern(deep, segs[seg_i], "T********")
        seg_i, place_i, deep = seg_i[m], place_i[m], deep[m]
        inter = shapely.intersection(segs[seg_i], deep)
        coords, owner = shapely.get_coordinates(segs, return_index=True)
        starts = shapely.points(coords[np.searchsorted(owner, np.arange(len(segs)))])  # first vertices
        d = np.where(shapely.is_empty(inter), 0.0, shapely.distance(starts[seg_i], inter))
        return seg_i, place_i, d

    def entry_spans(self, sg: _Segments, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For the pairs `k`: whether the segment enters the place (1: surely, as `entries` would
        say; 0: surely not; -1: ask `entries`) and bounds [lo, hi] on the distance along it of
        the first entry, as `entries` measures it (0 exactly where its start is surely inside)."""
        si, at = sg.si[k], sg.at[k]
        num = np.nonzero(sg.line[si] & sg.convex[k])[0]
        status = np.full(len(k), -1, dtype=np.int8)
        lo, hi = np.zeros(len(k)), np.zeros(len(k))
        s, e, ext = si[num], at[num], sg.extent[k[num]]
        assert sg.edges is not None  # the caller has convex pairs
        # GEOS's shrunk polygon against the exact one, and a polygon taken for convex that has a
        # vertex bent outwards by a rounding error
        slack = SHRINK_ERROR * self.tol + ROUNDING * (ext + sg.edges.perimeter[e])
        sp = sg.spans(k[num], self.tol, slack)
        # "surely not" needs the shrunk polygon not empty (an empty one is the place itself)
        thick = sg.edges.thicker_than(2 * (self.tol + slack), e)
        status[num] = np.where(sp.sure, 1, np.where(~sp.maybe & thick, 0, -1))
        length, err = sg.length[s], ROUNDING * (ext + sg.length[s])
        at_start = sp.sure_lo == 0.0
        lo[num] = np.where(at_start, 0.0, sp.maybe_lo * length - err)
        hi[num] = np.where(at_start, 0.0, sp.sure_lo * length + err)
        return status, lo, hi


def _union_length(seg: np.ndarray, lo: np.ndarray, hi: np.ndarray, n: int) -> np.ndarray:
    """Per segment (of n), the length in t of the union of its intervals [lo, hi]."""
    if not len(seg):
        return np.zeros(n)
    o = np.lexsort((lo, seg))
    seg, lo, hi = seg[o], lo[o], hi[o]
    base = 2.0 * seg  # t lies in [0, 1]: one running maximum over all segments, kept apart
    reach = np.maximum.accumulate(base + hi)
    before = np.concatenate(([-np.inf], reach[:-1])) - base  # negative at each segment's first interval
    return np.bincount(seg, weights=np.maximum(hi - np.maximum(lo, before), 0.0), minlength=n)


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


def visited_places(scene: SceneGraph, path: Sequence[XY], *, tolerance: float = 1e-6) -> list[str]:
    """Ids of the places whose interior the path enters, in order of first visit."""
    if not path:
        return []
    geo = _Geometry(scene, tolerance, SceneIndex(scene, None))
    return [scene.places[i].id for i in _visit_order(geo, _bulk(geo, path), set())]


def _visit_order(geo: _Geometry, sg: _Segments, already: set[int]) -> list[int]:
    """The places the segments enter, in order of first entry: segment by segment, each
    segment's places by distance of entry, then index (as `entries` measures it). Each place
    counts from its first entering segment; GEOS decides only the pairs the clipping leaves
    open that could come before that, and distances the clipping cannot tell apart."""
    if not len(sg.geoms):
        return []
    k = np.nonzero(~np.isin(sg.pi, np.fromiter(already, dtype=np.int64, count=len(already))))[0]
    si, pi = sg.si[k], sg.pi[k]
    if not sg.convex[k].any():  # nothing to clip: GEOS measures every pair
        return _by_entry(*geo.entries(sg.geoms, si, pi))
    status, lo, hi = geo.entry_spans(sg, k)
    places, inv = np.unique(pi, return_inverse=True)
    first = np.full(len(places), np.iinfo(np.int64).max)
    np.minimum.at(first, inv[status == 1], si[status == 1])
    ask = (status == -1) & (si < first[inv])
    gs, gp, gd = geo.entries(sg.geoms, si[ask], pi[ask])
    sure = status == 1
    seg, place = np.concatenate([si[sure], gs]), np.concatenate([pi[sure], gp])
    lo, hi = np.concatenate([lo[sure], gd]), np.concatenate([hi[sure], gd])
    if not len(seg):
        return []
    o = np.lexsort((seg, place))
    o = o[np.concatenate(([True], place[o][1:] != place[o][:-1]))]  # each place's first segment
    return _ordered(geo, sg, seg[o], place[o], lo[o], hi[o])


def _by_entry(seg: np.ndarray, place: np.ndarray, d: np.ndarray) -> list[int]:
    """Places in order of first entry, from every entering pair's exact distance."""
    order: list[int] = []
    seen: set[int] = set()
    for k in np.lexsort((place, d, seg)).tolist():
        p = int(place[k])
        if p not in seen:
            seen.add(p)
            order.append(p)
    return order


def _ordered(geo: _Geometry, sg: _Segments, seg: np.ndarray, place: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[int]:
    """Places by (segment, distance, index), the distances known within [lo, hi]: where two
    places of one segment have bounds that overlap (and are not one exact value), GEOS
    measures that segment's distances."""
    o = np.lexsort((place, lo, seg))
    seg, place, lo, hi = seg[o], place[o], lo[o], hi[o]
    tie = (lo[:-1] == hi[:-1]) & (lo[1:] == hi[1:]) & (hi[:-1] == lo[1:])
    mixed = (seg[1:] == seg[:-1]) & ~(hi[:-1] < lo[1:]) & ~tie
    if mixed.any():  # GEOS measured some already (lo == hi): the others of those segments
        redo = np.isin(seg, seg[1:][mixed]) & (lo != hi)
        es, ep, ed = geo.entries(sg.geoms, seg[redo], place[redo])
        exact = dict(zip(zip(es.tolist(), ep.tolist()), ed.tolist()))
        lo = lo.copy()
        pairs = list(zip(seg[redo].tolist(), place[redo].tolist()))
        assert all(q in exact for q in pairs), "a pair the clipping found entered is not entered for GEOS"
        lo[redo] = [exact[q] for q in pairs]
        o = np.lexsort((place, lo, seg))
        place = place[o]
    return place.tolist()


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

    def _off_places(self, sg: _Segments) -> dict[int, str]:
        """The segments that leave traversable space, with what to say of each: those the
        clipping does not clear are measured by GEOS, against the places they intersect."""
        sure = self.geo.sure_free(sg)
        todo = np.nonzero(~sure)[0]
        if not len(todo):
            return {}
        arr, geo = sg.geoms, self.geo
        m = ~sure[sg.si]
        seg_i, place_i, boxed = sg.si[m], sg.pi[m], sg.convex[m]
        hit = ~boxed  # the other pairs intersect (`_bulk`)
        if boxed.any():
            hit[boxed] = shapely.intersects(geo.polys[place_i[boxed]], arr[seg_i[boxed]])
        seg_i, place_i = seg_i[hit], place_i[hit]
        cand: dict[int, list[int]] = {}
        for s, p in zip(seg_i.tolist(), place_i.tolist()):
            cand.setdefault(s, []).append(p)
        # The common case, a segment inside one traversable place, for all segments in one call.
        inside = geo.trav[place_i]
        inside[inside] = shapely.covers(geo.polys[place_i[inside]], arr[seg_i[inside]])
        whole = set(seg_i[inside].tolist())
        whole |= geo.in_unions(arr, [(s, cand.get(s, [])) for s in todo.tolist() if s not in whole])
        problems: dict[int, str] = {}
        for s in todo.tolist():
            out = 0.0 if s in whole else geo.outside_length(arr[s], cand.get(s, []))
            if out > self.tol:
                extra = "" if math.isinf(out) else f" ({out:.3g} m outside)"
                problems[s] = f"leaves traversable space{extra}"
        return problems

    def _check_free(self, step: int, sg: _Segments, what: str) -> None:
        """Raise at the first segment (lowest index) that leaves free space."""
        segs = sg.geoms
        problems = self._off_places(sg)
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

    # --- steps ---------------------------------------------------------------------------
    def follow(self, step: int, m: FollowPath) -> None:
        st = self.state
        first = m.path[0]
        if math.dist(first, st.pos) > self.tol:
            raise _Violation(step, f"step {step} (FollowPath): path starts at {_fmt(first)} but the robot is at {_fmt(st.pos)}")
        for v in m.path:
            if not all(math.isfinite(c) for c in v):
                raise _Violation(step, f"step {step} (FollowPath): non-finite vertex {v!r}")
        sg = _bulk(self.geo, m.path)
        self._check_free(step, sg, "FollowPath")
        for p in _visit_order(self.geo, sg, st.visited_set):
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
        self._check_free(step, _bulk(self.geo, [st.pos]), "InspectObject")  # e.g. a plan starting in a hazard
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
    at = scene.place_position
    atoms: set[Any] = {a for a in wanted if a.pred == VISITED_PLACE and at.get(a.args[0], -1) in st.visited_set}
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
            visited=tuple(map(attrgetter("id"), map(rep.scene.places.__getitem__, st.visited))),  # C loops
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
