"""Which places a path visits: those whose interior (shrunk by the tolerance) it enters, in
order of first entry; and the places visited at time 0."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Point

from sgplan.scene.model import SceneGraph
from sgplan.verify.geometry import Geometry, Segments, bulk, deep_polygon
from sgplan.verify.index import SceneIndex

XY = tuple[float, float]


def start_visits(scene: SceneGraph, xy: XY, *, tolerance: float = 1e-6) -> list[str]:
    """Ids of the places visited at time 0: those whose interior (shrunk by the tolerance) holds
    the start, or, on a shared boundary with no such place, every place covering it. The solver
    simplifies the goal with exactly these facts."""
    pt = Point(xy)
    cand = scene.places_at(*xy)
    inside = [p.id for p in cand if shapely.relate_pattern(deep_polygon(p.polygon, tolerance), pt, "T********")]
    return inside or [p.id for p in cand]


def visited_places(scene: SceneGraph, path: Sequence[XY], *, tolerance: float = 1e-6) -> list[str]:
    """Ids of the places whose interior the path enters, in order of first visit."""
    if not path:
        return []
    geo = Geometry(scene, tolerance, SceneIndex(scene, None))
    return [scene.places[i].id for i in visit_order(geo, bulk(geo, path), set())]


def visit_order(geo: Geometry, sg: Segments, already: set[int]) -> list[int]:
    """The places the segments enter, in order of first entry: segment by segment, each
    segment's places by distance of entry, then index (as `entries` measures it). Each place
    counts from its first entering segment; GEOS decides only the pairs the clipping leaves
    open that could come before that, and distances the clipping cannot tell apart."""
    if not len(sg.geoms):
        return []
    k = np.nonzero(~np.isin(sg.pi, np.fromiter(already, dtype=np.int64, count=len(already))))[0]
    si, pi = sg.si[k], sg.pi[k]
    if not sg.convex[k].any():  # nothing to clip: GEOS measures every pair
        return by_entry(*geo.entries(sg.geoms, si, pi))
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


def by_entry(seg: np.ndarray, place: np.ndarray, d: np.ndarray) -> list[int]:
    """Places in order of first entry, from every entering pair's exact distance."""
    order: list[int] = []
    seen: set[int] = set()
    for k in np.lexsort((place, d, seg)).tolist():
        p = int(place[k])
        if p not in seen:
            seen.add(p)
            order.append(p)
    return order


def _ordered(geo: Geometry, sg: Segments, seg: np.ndarray, place: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[int]:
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
