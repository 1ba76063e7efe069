"""Low level, fast path: the shortest path through a chain of convex places (the funnel algorithm).

A route over tiling convex places (kitti's road cells, the city's blocks) crosses from place to
place through straight borders, the *portals*. Inside a convex place the segment between two of
its points stays in it, so the shortest path through the chain's places comes out of the funnel
algorithm (Lee and Preparata; Mononen's "simple stupid funnel") in one pass of arithmetic over
the portals, with no corridor geometry (the corridor windows' GEOS work was most of a long
route's). An obstacle that cuts a place is kept out by a half-plane (the
place's region stays convex, a little smaller): the portals of that place are clipped to it.

The path that comes out is checked independently of how it was built: every segment meets each
portal between its ends (with convex places, that puts it inside their union: the pieces between
consecutive crossings each lie in one place) and meets no obstacle (one STRtree query). Whatever
does not fit (a place that is not convex or has holes, places that overlap, an obstacle that no
half-plane keeps out, a failed check) returns None, and the corridor windows plan the route.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.space import Obstacle

XY = tuple[float, float]

MAX_VERTICES = 16  # per place ring for the vectorised shared-edge search (P x m x m arrays)
KEEP_OUT = 1e-6  # metres between a half-plane and the obstacle it keeps out (rounding of clips)
SLACK = 1e-9  # metres: how far a checked segment may miss a portal (rounding of computed ends)


@dataclass
class Channel:
    """Portals 0..n of a chain of n convex cells: portal 0 is the start, n the goal, k (between
    them) the border from cell k-1 into cell k, as its left and right end seen travelling on.
    `ends` holds them as they were built, (n + 1, 2, 2) left then right; the lists are what
    `keep_out` clips and the funnel reads."""

    ends: np.ndarray
    left: list[XY]
    right: list[XY]

    @classmethod
    def of(cls, ends: np.ndarray) -> Channel:
        lx, ly, rx, ry = (ends[:, i, j].tolist() for i in (0, 1) for j in (0, 1))
        return cls(ends, list(zip(lx, ly)), list(zip(rx, ry)))

    def copy(self) -> Channel:
        return Channel(self.ends, list(self.left), list(self.right))


def rings(polys: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The exterior rings as a (P, m, 2) array padded with NaN, and their vertex counts; None when
    a polygon has holes or a ring more than MAX_VERTICES vertices."""
    if len(polys) == 0 or bool((shapely.get_num_interior_rings(polys) > 0).any()):
        return None
    cnt = shapely.get_num_coordinates(polys)  # without holes: the exterior ring's
    if int(cnt.max()) > MAX_VERTICES:
        return None
    xy, owner = shapely.get_coordinates(polys, return_index=True)
    col = np.arange(len(xy)) - (np.cumsum(cnt) - cnt)[owner]
    out = np.full((len(polys), int(cnt.max()), 2), np.nan)
    out[owner, col] = xy
    return out, cnt


def convex(ring: np.ndarray, cnt: np.ndarray) -> np.ndarray:
    """Per ring (closed, as `rings` gives them), whether every turn goes the same way (valid
    polygons: then convex); False for a ring with a repeated vertex."""
    e = ring[:, 1:] - ring[:, :-1]  # edge k runs from vertex k to k + 1; k < cnt - 1 are real
    k = np.arange(e.shape[1])[None, :]
    edges = (cnt - 1)[:, None]
    nxt = np.where(k + 1 < edges, k + 1, 0)
    f = np.take_along_axis(e, nxt[:, :, None], axis=1)
    cross = e[..., 0] * f[..., 1] - e[..., 1] * f[..., 0]
    # A turn whose vertex lies within SLACK of the line through its neighbours (|cross| is twice
    # the triangle's area, |e + f| its base) is straight: rounding, not a reflex corner.
    tol = SLACK * np.hypot(e[..., 0] + f[..., 0], e[..., 1] + f[..., 1])
    real = k < edges
    left = np.where(real, cross >= -tol, True).all(axis=1)
    right = np.where(real, cross <= tol, True).all(axis=1)
    # A repeated vertex (an edge of no length) hides the turn around it: not known to be convex.
    repeated = (real & (e == 0).all(axis=2)).any(axis=1)
    return (left | right) & ~repeated


def shared_edges(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per pair of rings (a[p], b[p]), the longest piece that an axis-parallel edge of one shares
    with an edge of the other, as (P, 2, 2) end points; NaN where they share none. Exact: the
    ends are the rings' own coordinates, so the piece lies on both boundaries."""
    n = len(a)
    out = np.full((n, 2, 2), np.nan)
    if n == 0:
        return out
    best = np.zeros(n)
    a0, a1 = a[:, :-1, None, :], a[:, 1:, None, :]
    b0, b1 = b[:, None, :-1, :], b[:, None, 1:, :]
    rows = np.arange(n)
    for fixed in (0, 1):  # 0: edges where x is constant, 1: where y is
        run = 1 - fixed
        same = (a0[..., fixed] == a1[..., fixed]) & (b0[..., fixed] == b1[..., fixed]) & (a0[..., fixed] == b0[..., fixed])
        lo = np.maximum(np.minimum(a0[..., run], a1[..., run]), np.minimum(b0[..., run], b1[..., run]))
        hi = np.minimum(np.maximum(a0[..., run], a1[..., run]), np.maximum(b0[..., run], b1[..., run]))
        length = np.where(same, hi - lo, 0.0).reshape(n, -1)
        k = length.argmax(axis=1)
        got = length[rows, k]
        better = got > best
        at = np.broadcast_to(a0[..., fixed], same.shape).reshape(n, -1)[rows, k]
        ends = np.stack([lo.reshape(n, -1)[rows, k], hi.reshape(n, -1)[rows, k]], axis=1)
        out[better, :, fixed] = at[better, None]
        out[better, :, run] = ends[better]
        best = np.where(better, got, best)
    return out


def longest_edge(border: BaseGeometry) -> np.ndarray | None:
    """The longest straight piece (two consecutive coordinates) of a border's lines, or None
    (an area or a point: places that overlap or only touch)."""
    lines = [g for g in getattr(border, "geoms", [border]) if g.geom_type == "LineString"]
    best, out = 0.0, None
    for g in lines:
        c = shapely.get_coordinates(g)
        d = np.hypot(*(c[1:] - c[:-1]).T)
        if len(d) and float(d.max()) > best:
            k = int(d.argmax())
            best, out = float(d[k]), c[k:k + 2]
    return out


def oriented(portals: np.ndarray, before: np.ndarray, start: XY, goal: XY) -> Channel:
    """The channel of (P, 2, 2) portals, each seen from a point `before` it (inside the cell it
    leaves): its left end is left of the way from that point to the portal's middle."""
    mid = portals.mean(axis=1)
    d = mid - before
    a = portals[:, 0] - mid
    swap = d[:, 0] * a[:, 1] - d[:, 1] * a[:, 0] <= 0
    ends = np.concatenate([np.array([[start, start]], dtype=float), portals, np.array([[goal, goal]], dtype=float)])
    ends[1:-1][swap] = ends[1:-1][swap][:, ::-1]
    return Channel.of(ends)


def _clip(a: XY, b: XY, n: XY, c: float) -> tuple[XY, XY] | None:
    """The part of segment a-b where n . x >= c (None: no part)."""
    fa = n[0] * a[0] + n[1] * a[1] - c
    fb = n[0] * b[0] + n[1] * b[1] - c
    if fa >= 0 and fb >= 0:
        return a, b
    if fa < 0 and fb < 0:
        return None
    t = fa / (fa - fb)
    p = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    return (a, p) if fa >= 0 else (p, b)


def normals(ch: Channel, cells: np.ndarray) -> np.ndarray:
    """(len(cells), 6, 2): the half-plane directions worth trying in each cell, across the way
    through it (from the middle of its entry portal to the middle of its exit) both ways, then
    the four axes."""
    mid = ch.ends.mean(axis=1)
    d = mid[cells + 1] - mid[cells]
    h = np.hypot(d[:, 0], d[:, 1])
    d = np.divide(d, h[:, None], out=np.zeros_like(d), where=h[:, None] > 0)
    across = np.stack([-d[:, 1], d[:, 0]], axis=1)
    axes = np.broadcast_to(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), (len(cells), 4, 2))
    return np.concatenate([across[:, None], -across[:, None], axes], axis=1)


def supports(shapes: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(len(shapes), k): the largest n . v over each shape's vertices v, for each of its k
    directions n (`dirs`, (len(shapes), k, 2)), plus KEEP_OUT: where its half-plane starts."""
    if len(shapes) == 0:
        return np.zeros((0, dirs.shape[1]))
    xy, owner = shapely.get_coordinates(shapes, return_index=True)
    proj = np.einsum("vj,vkj->vk", xy, dirs[owner])
    starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
    return np.maximum.reduceat(proj, starts, axis=0) + KEEP_OUT


def keep_out(ch: Channel, k: int, dirs: Sequence[XY], starts: Sequence[float]) -> bool:
    """Clip cell k's two portals (k and k + 1) to the half-plane n . x >= c, among the (n, c)
    offered (each keeps one obstacle out), that keeps the most of both; False if none keeps a
    part of each. A point portal (the start, the goal) is kept or lost whole."""
    best: tuple[float, tuple[XY, XY], tuple[XY, XY]] | None = None
    for n, c in zip(dirs, starts):
        into = _clip(ch.left[k], ch.right[k], n, c)
        out = _clip(ch.left[k + 1], ch.right[k + 1], n, c)
        if into is None or out is None:
            continue
        score = min(math.dist(*into), math.dist(*out))
        if best is None or score > best[0]:
            best = (score, into, out)
    if best is None:
        return False
    _s, (ch.left[k], ch.right[k]), (ch.left[k + 1], ch.right[k + 1]) = best
    return True


def funnel(ch: Channel) -> tuple[list[XY], list[int]]:
    """The shortest path from the start through every portal in order to the goal, and for each
    vertex the portal it lies on. Each step narrows the funnel (apex and its two sides) to the
    next portal, the right side then the left, one code for both (`sign` turns the left's
    cross products into the right's); when one side would cross the other, the other side's end
    becomes a vertex (the apex) and the scan resumes after the portal it came from. (The cross
    products are written out: this loop runs twice per portal, 25,000 times on a long kitti
    route.)"""
    sides = ((ch.right, 0, 1, 1.0), (ch.left, 1, 0, -1.0))
    n = len(ch.left)
    (ax, ay) = apex = ch.left[0]
    ends, at_end = [apex, apex], [0, 0]  # the funnel's right and left ends, and their portals
    pts, at = [apex], [0]
    i = 1
    while i < n:
        for side, s, o, sign in sides:
            (px, py) = p = side[i]
            near = ends[s]
            if sign * ((near[0] - ax) * (py - ay) - (near[1] - ay) * (px - ax)) >= 0:  # p does not widen this side
                far = ends[o]
                if apex == near or sign * ((far[0] - ax) * (py - ay) - (far[1] - ay) * (px - ax)) < 0:
                    ends[s], at_end[s] = p, i
                else:  # this side crosses the other: the other's end is a corner of the path
                    apex = ends[s] = ends[o]
                    (ax, ay), at_end[s] = apex, at_end[o]
                    pts.append(apex)
                    at.append(at_end[o])
                    i = at_end[o]
                    break
        i += 1
    if at[-1] != n - 1:
        pts.append(ch.left[-1])
        at.append(n - 1)
    return pts, at


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points p to segments a-b, row by row."""
    ab = b - a
    den = (ab * ab).sum(axis=1)
    t = np.clip(np.divide(((p - a) * ab).sum(axis=1), den, out=np.zeros(len(p)), where=den > 0), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * ab - p).T)


def segments_meet(p: np.ndarray, q: np.ndarray, u: np.ndarray, v: np.ndarray, slack: float = SLACK) -> np.ndarray:
    """Row by row, whether segment p-q comes within `slack` of segment u-v."""
    def orient(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (a[:, 0] - o[:, 0]) * (b[:, 1] - o[:, 1]) - (a[:, 1] - o[:, 1]) * (b[:, 0] - o[:, 0])

    proper = (orient(p, q, u) * orient(p, q, v) < 0) & (orient(u, v, p) * orient(u, v, q) < 0)
    near = np.minimum.reduce([_point_segment(u, p, q), _point_segment(v, p, q), _point_segment(p, u, v), _point_segment(q, u, v)])
    return proper | (near <= slack)


def chords_in_cells(a: np.ndarray, c: np.ndarray, ia: np.ndarray, ic: np.ndarray, ch: Channel) -> np.ndarray:
    """Per row, whether segment a-c (a on portal ia, c on portal ic >= ia) meets every portal
    strictly between them (of the channel before clipping): with convex cells, the pieces
    between consecutive crossings each lie in one cell, so the segment lies in their union."""
    span = np.maximum(ic - ia - 1, 0)
    row = np.repeat(np.arange(len(a)), span)
    k = ia[row] + 1 + np.arange(int(span.sum())) - np.repeat(np.cumsum(span) - span, span)
    meet = segments_meet(a[row], c[row], ch.ends[k, 0], ch.ends[k, 1])
    out = np.ones(len(a), dtype=bool)
    out[row[~meet]] = False
    return out


def in_cells(pts: Sequence[XY], at: Sequence[int], ch: Channel) -> bool:
    """Whether each vertex lies on its portal (at[j]: portal 0 the start, the last the goal, in
    order) and each segment meets every portal between its ends: the path lies in the cells."""
    p, a = np.asarray(pts, dtype=float), np.asarray(at)
    if len(p) < 2 or a[0] != 0 or a[-1] != len(ch.left) - 1 or bool((np.diff(a) < 0).any()):
        return False
    if not bool((_point_segment(p, ch.ends[a, 0], ch.ends[a, 1]) <= SLACK).all()):
        return False
    return bool(chords_in_cells(p[:-1], p[1:], a[:-1], a[1:], ch).all())


class ObstacleTree:
    """The scene's static obstacles (grown polygons) in one STRtree, for the fast path's checks;
    built once per scene and body (`SceneContext.kept`)."""

    def __init__(self, obstacles: Sequence[Obstacle]) -> None:
        self.ids = np.array([o.id for o in obstacles], dtype=object)
        self.polygons = np.array([o.polygon for o in obstacles], dtype=object)
        self.tree = shapely.STRtree(self.polygons)

    def hits(self, geoms: np.ndarray, carried: frozenset[str]) -> tuple[np.ndarray, np.ndarray]:
        """(geometry, obstacle) index pairs that intersect, obstacles carried left out."""
        if len(self.ids) == 0 or len(geoms) == 0:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        g, o = self.tree.query(geoms, predicate="intersects")
        if carried:
            keep = np.array([i not in carried for i in self.ids[o].tolist()], dtype=bool)
            g, o = g[keep], o[keep]
        return g, o
