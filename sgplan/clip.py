"""Segments against convex polygons in bulk, in numpy: the verifier's fast path (`sgplan/verify/`).

For each (segment, polygon) pair, the parameters t in [0, 1] of the segment A + t (B - A) whose
point lies at least `depth` inside the polygon (depth 0: in the closed polygon; depth = the
tolerance: in the polygon shrunk by it, as GEOS's `buffer(-tolerance)` makes it). A convex
polygon is the intersection of its edges' half-planes, so that set is one interval, cut from
[0, 1] by one linear constraint per edge (Cyrus-Beck clipping). It is computed twice: with a
margin that makes it `sure` (every t in it is that deep in exact arithmetic, and inside GEOS's
shrunk polygon), and with the margin the other way, `maybe` (every t that is, is in it). The
margins bound the rounding of this arithmetic and the error of GEOS's shrunk polygon; the caller
leaves what falls between the two to GEOS, so that no verdict depends on rounding.

A pair of a Point-like or non-convex polygon is not clipped here (`Edges.convex` is False): the
caller asks GEOS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

EPS = float(np.finfo(float).eps)
ROUNDING = 64 * EPS  # per unit of coordinate: a loose bound on what GEOS's own arithmetic rounds
SHRINK_ERROR = 0.05  # GEOS's buffer drops vertices closer than 1 % of the distance to a line


@dataclass(frozen=True)
class Spans:
    """Per pair, `sure` and `maybe` intervals [lo, hi] of t (empty where lo > hi)."""

    sure_lo: np.ndarray
    sure_hi: np.ndarray
    maybe_lo: np.ndarray
    maybe_hi: np.ndarray

    @property
    def sure(self) -> np.ndarray:
        return self.sure_lo <= self.sure_hi

    @property
    def maybe(self) -> np.ndarray:
        return self.maybe_lo <= self.maybe_hi


@dataclass(frozen=True)
class Edges:
    """The edges of some polygons, each polygon's counter-clockwise and contiguous (`first`),
    with what the clipping needs to know of each polygon."""

    start: np.ndarray  # (m, 2) first vertex of each edge
    vec: np.ndarray  # (m, 2) end - start, never zero
    length: np.ndarray  # (m,)
    first: np.ndarray  # (k + 1,) polygon j's edges are first[j]:first[j + 1]
    convex: np.ndarray  # (k,) a simple convex polygon without holes (else: ask GEOS)
    area: np.ndarray  # (k,)
    perimeter: np.ndarray  # (k,)
    extent: np.ndarray  # (k,) largest absolute coordinate

    @staticmethod
    def of(polys: np.ndarray) -> Edges:
        # (columns apart: numpy's reductions along an axis of length 2 are slow)
        # a polygon's coordinates: its exterior ring, then its holes (a polygon with holes is
        # not clipped, so its mixed-up edges are never used)
        coords, owner = shapely.get_coordinates(polys, return_index=True)
        x, y = coords[:, 0], coords[:, 1]
        keep = (owner[:-1] == owner[1:]) & ((x[1:] != x[:-1]) | (y[1:] != y[:-1]))
        start, end, own = coords[:-1][keep], coords[1:][keep], owner[:-1][keep]
        vec = end - start
        k = len(polys)
        count = np.bincount(own, minlength=k)
        first = np.concatenate(([0], np.cumsum(count)))
        ring_first = np.concatenate(([0], np.nonzero(owner[1:] != owner[:-1])[0] + 1))  # each ring's first vertex
        origin = coords[ring_first[np.searchsorted(owner[ring_first], own)]] if len(own) else start
        rel = start - origin  # the shoelace from each ring's first vertex: little cancellation
        area = np.bincount(own, weights=rel[:, 0] * vec[:, 1] - rel[:, 1] * vec[:, 0], minlength=k) / 2
        ccw = area >= 0
        convex = _convex(vec, first, count, ccw) & (shapely.get_num_interior_rings(polys) == 0) & (count >= 3)
        if not ccw.all():  # clockwise rings are walked backwards
            back = np.repeat(~ccw, count)[:, None]
            start, vec = np.where(back, end, start), np.where(back, -vec, vec)
        length = np.hypot(vec[:, 0], vec[:, 1])
        b = np.abs(shapely.bounds(polys))
        extent = np.maximum(np.maximum(b[:, 0], b[:, 1]), np.maximum(b[:, 2], b[:, 3]))
        return Edges(start, vec, length, first, convex, np.abs(area), np.bincount(own, weights=length, minlength=k), extent)

    def thicker_than(self, r: np.ndarray, which: np.ndarray) -> np.ndarray:
        """Of the polygons `which`, those with a point deeper than r (each its own) inside: the
        area exceeds that of the band within r of the edges (a stadium per edge), so some point
        lies outside the band."""
        n = np.diff(self.first)[which]
        return self.area[which] > 2 * r * self.perimeter[which] + n * np.pi * r * r


def meets_box(a: np.ndarray, b: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Per pair, may the segment a[i] -> b[i] meet the box (xmin, ymin, xmax, ymax)? False only
    where it surely misses (a segment's box can meet a place's box far from the segment)."""
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    grow = 1e-9 * (1.0 + np.abs(box).max(axis=1)) if len(box) else np.zeros(0)
    for axis in (0, 1):
        p, q = a[:, axis], b[:, axis] - a[:, axis]
        low, high = box[:, axis] - grow - p, box[:, axis + 2] + grow - p
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = low / q, high / q
        flat = q == 0
        lo = np.maximum(lo, np.where(flat, np.where(low <= 0, 0.0, np.inf), np.minimum(t0, t1)))
        hi = np.minimum(hi, np.where(flat, np.where(high >= 0, 1.0, -np.inf), np.maximum(t0, t1)))
    return lo <= hi


def _convex(vec: np.ndarray, first: np.ndarray, count: np.ndarray, ccw: np.ndarray) -> np.ndarray:
    """Per polygon: every turn one way (left for a counter-clockwise ring) or straight on, and
    the turns together one full turn (a ring winding twice turns one way throughout too)."""
    k = len(count)
    nxt = np.arange(len(vec)) + 1
    last = first[1:] - 1
    nxt[last[count > 0]] = first[:-1][count > 0]
    nv = vec[nxt] if len(vec) else vec
    own = np.repeat(np.arange(k), count)
    turn = (vec[:, 0] * nv[:, 1] - vec[:, 1] * nv[:, 0]) * np.where(ccw[own], 1.0, -1.0)
    dot = vec[:, 0] * nv[:, 0] + vec[:, 1] * nv[:, 1]
    bad = (turn < 0) | ((turn == 0) & (dot <= 0))
    total = np.bincount(own, weights=np.arctan2(turn, dot), minlength=k)
    return (np.bincount(own, weights=bad, minlength=k) == 0) & (np.abs(total - 2 * np.pi) < 1.0)


@dataclass(frozen=True)
class Distances:
    """For (segment, convex polygon) pairs, one row per edge of the pair's polygon (a pair's rows
    contiguous): the signed distances of the segment's two ends to the edge's line and a bound on
    their rounding. `spans` clips any of the pairs from them, at any depth."""

    fa: np.ndarray
    fb: np.ndarray
    err: np.ndarray
    rows: np.ndarray  # row -> pair
    count: np.ndarray  # pair -> its number of rows

    @staticmethod
    def of(a: np.ndarray, b: np.ndarray, edges: Edges, poly: np.ndarray) -> Distances:
        """Segments a[i] -> b[i] (arrays (n, 2)) against the convex polygons `poly[i]` of `edges`."""
        rows, edge = _rows(edges, poly)
        c, d, ln = edges.start[edge], edges.vec[edge], edges.length[edge]
        fa, ea = _signed(d, ln, a[rows] - c)
        fb, eb = _signed(d, ln, b[rows] - c)
        return Distances(fa, fb, np.maximum(ea, eb), rows, edges.first[poly + 1] - edges.first[poly])

    def spans(self, pairs: np.ndarray, depth: float, slack: np.ndarray) -> Spans:
        """The pairs `pairs` (ascending positions) clipped to their points at least `depth`
        inside; `slack[j]`: the error of the polygon the answer for pairs[j] stands for (GEOS's
        shrunk polygon) besides this arithmetic's own."""
        keep = np.zeros(len(self.count), dtype=bool)
        keep[pairs] = True
        sel = keep[self.rows]
        count = self.count[pairs]
        rows = np.repeat(np.arange(len(pairs)), count)
        fa, fb = self.fa[sel], self.fb[sel]
        m = 2 * (self.err[sel] + slack[rows]) + 4 * EPS * depth
        lo_s, hi_s = _clip(fa - depth - m, fb - fa, rows, count)
        lo_m, hi_m = _clip(fa - depth + m, fb - fa, rows, count)
        return Spans(lo_s, hi_s, lo_m, hi_m)


def _rows(edges: Edges, poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One row per (pair, edge of its polygon), the rows of a pair contiguous."""
    count = edges.first[poly + 1] - edges.first[poly]
    rows = np.repeat(np.arange(len(poly)), count)
    starts = np.cumsum(count) - count
    edge = np.arange(len(rows)) - np.repeat(starts - edges.first[poly], count)
    return rows, edge


def _signed(d: np.ndarray, ln: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of the points `w` (relative to the edges' starts) to the edges' lines,
    positive on the left (inside), and a bound on its rounding error. A difference of two
    doubles is rounded to within EPS of itself, so the error is a few EPS of the two products'
    magnitudes (about 3.6 EPS; twice that is allowed, and as much again for the clipping's own
    steps): exactly 0 where the products are, as for a point on an axis-parallel edge."""
    p, q = d[:, 0] * w[:, 1], d[:, 1] * w[:, 0]
    f = (p - q) / ln
    return f, 16 * EPS * (np.abs(p) + np.abs(q)) / ln


def _clip(a: np.ndarray, b: np.ndarray, rows: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pair, the interval of t in [0, 1] where a + t b >= 0 on every row of the pair."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -a / b
    lower = np.where(b > 0, t, -np.inf)
    upper = np.where(b < 0, t, np.inf)
    blocked = (b == 0) & (a < 0)
    at = np.cumsum(count) - count  # every pair has rows (a convex polygon has 3 edges or more)
    lo = np.maximum(np.maximum.reduceat(lower, at), 0.0) if len(rows) else np.zeros(len(count))
    hi = np.minimum(np.minimum.reduceat(upper, at), 1.0) if len(rows) else np.zeros(len(count))
    shut = np.bincount(rows, weights=blocked, minlength=len(count)) > 0
    return np.where(shut, np.inf, lo), np.where(shut, -np.inf, hi)
