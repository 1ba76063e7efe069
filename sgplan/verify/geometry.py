"""The verifier's geometry: one motion step's segments in bulk against the places (`bulk`,
`Segments`), and the traversable-space and entry tests of one verification (`Geometry`), the
convex places clipped in numpy (`sgplan.clip`) and what its error margins leave open asked of GEOS."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.clip import EPS, ROUNDING, SHRINK_ERROR, Distances, Edges, Spans, meets_box
from sgplan.scene.model import SceneGraph
from sgplan.space import dissolved
from sgplan.verify.index import SceneIndex

XY = tuple[float, float]
FEW_PAIRS = 64  # segment-place pairs of a motion step below which GEOS decides them all


@dataclass(frozen=True)
class Segments:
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


def _ends(path: Sequence[XY]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each segment's ends, and whether it has a length (a one-point path: one segment of none)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    a, b = (pts, pts) if len(pts) == 1 else (pts[:-1], pts[1:])
    return a, b, (a[:, 0] != b[:, 0]) | (a[:, 1] != b[:, 1])


def segment_geoms(path: Sequence[XY]) -> np.ndarray:
    """A path's segments as geometries: a Point where a segment has no length."""
    a, b, line = _ends(path)
    if line.all():
        return shapely.linestrings(np.stack([a, b], axis=1))
    geoms = np.empty(len(a), dtype=object)
    geoms[line] = shapely.linestrings(np.stack([a[line], b[line]], axis=1))
    geoms[~line] = shapely.points(a[~line])
    return geoms


def bulk(geo: Geometry, path: Sequence[XY]) -> Segments:
    a, b, line = _ends(path)
    geoms = segment_geoms(path)
    si, pi = geo.tree.query(geoms)  # boxes only: the clipping decides the convex places' pairs
    if len(si) < FEW_PAIRS:  # GEOS's own predicates cost less than setting the clipping up
        si, pi = geo.tree.query(geoms, predicate="intersects")
        return Segments(geoms, a, b, line, si, pi, np.zeros(len(si), dtype=bool), np.zeros_like(si), None)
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
    return Segments(geoms, a, b, line, si, pi, convex, at, edges)


class Geometry:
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
        # the polygons (a union per segment is what made long routes slow).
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

    def sure_free(self, sg: Segments) -> np.ndarray:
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

    def off_places(self, sg: Segments) -> dict[int, str]:
        """The segments that leave traversable space, with what to say of each: those the
        clipping does not clear are measured by GEOS, against the places they intersect."""
        sure = self.sure_free(sg)
        todo = np.nonzero(~sure)[0]
        if not len(todo):
            return {}
        arr, geo = sg.geoms, self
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

    def entry_spans(self, sg: Segments, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def deep_polygon(poly: BaseGeometry, tol: float) -> BaseGeometry:
    g = poly.buffer(-tol) if tol > 0 else poly
    return poly if g.is_empty else g  # a sliver thinner than the tolerance: its interior counts
