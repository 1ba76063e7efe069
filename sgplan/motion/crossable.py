"""Which places a robot centre can cross between: traversable places whose polygons meet along a
line or an area (not only at a corner), scene edge or not (`FreePieces.neighbours`); the exact
tests vectorised, most pairs settled by cheap ones first."""

from __future__ import annotations

import math

import numpy as np
import shapely

from sgplan.motion.places import PlaceIndex
from sgplan.scene.placegraph import neighbour_lists

MIN_LENGTH = 1e-9  # a free border piece shorter than this (and without area) is no crossing
VERTEX_TRIES = 8  # vertices per polygon tried inside the other (_vertex_inside)


def crossable(index: PlaceIndex, polys: np.ndarray, tree: shapely.STRtree | None = None) -> list[list[tuple[int, float]]]:
    """Per place: the traversable places it can be crossed to, as (place, centroid distance):
    its scene edges, and other places it meets along a line or an area (not at a corner)."""
    n = len(polys)
    # Boxes only: a GEOS predicate on every pair of 3D-place disks (83,000 on uhumans2) cost
    # seconds; cheap exact tests below settle most pairs first.
    a, b = (shapely.STRtree(polys) if tree is None else tree).query(polys)
    trav = np.asarray(index.traversable, dtype=bool)
    bounds = shapely.bounds(polys)
    # Places that meet only at a corner have boxes that meet at a point: skip them cheaply.
    extent = np.minimum(bounds[a, 2:], bounds[b, 2:]) - np.maximum(bounds[a, :2], bounds[b, :2])
    pick = (a < b) & trav[a] & trav[b] & (extent.max(axis=1) > MIN_LENGTH)
    a, b = a[pick], b[pick]
    known = index.edges[:, 0] * n + index.edges[:, 1]
    # Unique (one key per pair a < b; one per scene edge, which the scene checks): saying so
    # skips np.unique, whose check for masked arrays imports numpy.ma (tens of milliseconds).
    new = ~np.isin(a.astype(np.int64) * n + b, known, assume_unique=True)
    a, b = a[new], b[new]
    # The index's own lists where nothing is added, not a copy per place.
    if not len(a):
        return index.adj
    ok = _meeting(polys, a, b)
    more = neighbour_lists(a[ok].tolist(), b[ok].tolist(), index.xy)  # after the scene edges'
    return [e + m if m else e for e, m in zip(index.adj, more)]


def crossable_of(index: PlaceIndex, polys: np.ndarray, tree: shapely.STRtree, qs: list[int]) -> dict[int, list[tuple[int, float]]]:
    """`crossable`'s lists of the places `qs` alone, in its order: a place's scene edges, then
    the places below it it meets (ascending), then those above it in the tree's order (which
    is the order the whole query gives each place's hits)."""
    k, other = tree.query(polys[qs])
    q = np.asarray(qs, dtype=np.int64)[k]
    lo, hi = np.minimum(q, other), np.maximum(q, other)
    trav = np.asarray(index.traversable, dtype=bool)
    bl, bh = shapely.bounds(polys[lo]), shapely.bounds(polys[hi])
    extent = np.minimum(bl[:, 2:], bh[:, 2:]) - np.maximum(bl[:, :2], bh[:, :2])
    pick = (lo < hi) & trav[lo] & trav[hi] & (extent.max(axis=1) > MIN_LENGTH)
    near = index.graph.neighbours(qs)  # a pick of two traversable places along an edge is an index edge
    pick &= ~np.array([o in near[i] for i, o in zip(q.tolist(), other.tolist())], dtype=bool)
    q, other, lo, hi = q[pick], other[pick], lo[pick], hi[pick]
    used = np.array(sorted(set(lo.tolist()) | set(hi.tolist())), dtype=np.int64)  # np.union1d would import numpy.ma
    ok = _meeting(polys[used], np.searchsorted(used, lo), np.searchsorted(used, hi)) if len(used) else np.zeros(0, dtype=bool)
    xy = index.xy
    out: dict[int, list[tuple[int, float]]] = {}
    for i in qs:
        mine = ok & (q == i)
        below = sorted(other[mine & (other < i)].tolist())
        above = other[mine & (other > i)].tolist()
        more = [(j, math.dist(xy[min(i, j)], xy[max(i, j)])) for j in below + above]
        out[i] = index.adj[i] + more if more else index.adj[i]
    return out


def _meeting(polys: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether polygons a[k] and b[k] share an area or a line longer than MIN_LENGTH."""
    centre, rho = _inner_disks(polys)
    xy = shapely.get_coordinates(centre)
    # Two open disks inside the polygons that overlap, or one's centre strictly inside the
    # other polygon: the interiors meet (exact, no overlay).
    ok = np.hypot(*(xy[a] - xy[b]).T) < rho[a] + rho[b]
    rest = np.flatnonzero(~ok)
    if len(rest):
        ok[rest] = _meeting_slowly(polys, a[rest], b[rest], centre)
    return ok


def _meeting_slowly(polys: np.ndarray, a: np.ndarray, b: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """`_meeting` by GEOS predicates on prepared polygons (prepared only meanwhile: they are
    large)."""
    used = polys[np.union1d(a, b)]
    shapely.prepare(used)
    ok = shapely.contains_properly(polys[a], centre[b]) | shapely.contains_properly(polys[b], centre[a])
    rest = np.flatnonzero(~ok)
    rest = rest[shapely.intersects(polys[a[rest]], polys[b[rest]])]
    ok[rest] = _vertex_inside(polys, a[rest], b[rest], centre)
    rest = rest[~ok[rest]]
    ok[rest] = shapely.relate_pattern(polys[a[rest]], polys[b[rest]], "T********")
    # Interiors apart: only the pairs that merely touch need the (costly) overlay.
    touch = rest[~ok[rest]]
    if len(touch):
        ok[touch] = shapely.length(shapely.intersection(polys[a[touch]], polys[b[touch]])) > MIN_LENGTH
    shapely.destroy_prepared(used)
    return ok


def _vertex_inside(polys: np.ndarray, a: np.ndarray, b: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Whether a vertex of polygon a[k] lies strictly inside b[k] or one of b[k]'s inside a[k]:
    then the interiors meet (around a boundary point lie interior points of its own polygon).
    The vertex tried is, of 8 spread along the rings, the nearest to the other polygon's inner
    point: it settles most overlapping pairs, a prepared point test each, far cheaper than
    relate_pattern."""
    used = np.union1d(a, b)
    coords, owner = shapely.get_coordinates(polys[used], return_index=True)
    counts = np.bincount(owner, minlength=len(used))
    spread = coords[(np.cumsum(counts) - counts)[:, None] + np.arange(VERTEX_TRIES) * (counts[:, None] - 1) // VERTEX_TRIES]
    inner = shapely.get_coordinates(centre)

    def tried(own: np.ndarray, other: np.ndarray) -> np.ndarray:
        v = spread[np.searchsorted(used, own)]
        k = ((v - inner[other][:, None, :]) ** 2).sum(axis=2).argmin(axis=1)
        return shapely.points(v[np.arange(len(own)), k])

    return shapely.contains_properly(polys[b], tried(a, b)) | shapely.contains_properly(polys[a], tried(b, a))


def _inner_disks(polys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A point strictly inside each polygon and its distance to the boundary (an open disk of
    that radius lies in the interior)."""
    centre = shapely.centroid(polys)
    outside = np.flatnonzero(~shapely.contains_properly(polys, centre))
    if len(outside):
        centre[outside] = shapely.point_on_surface(polys[outside])
    return centre, shapely.distance(centre, shapely.boundary(polys))
