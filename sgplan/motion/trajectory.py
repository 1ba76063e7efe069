"""Low level: a polyline through the place sequence, shortcut and collision-checked with shapely.

The corridor is the union of the path's places and their traversable, non-forbidden neighbours,
minus the interiors of forbidden places and minus the obstacle disks. Waypoints sit on the free
part of each shared border; string pulling then jumps from each vertex to the farthest vertex
in a window that a straight segment reaches inside the corridor.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.space import FORBIDDEN_PAD, coverage_union, union_of_places
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]

WINDOW = 24  # how many vertices ahead string pulling looks from each vertex


class PlaceUnions:
    """`union_of_places` for the corridors of one scene (kept in its `SceneContext`), which stops
    trying coverage unions after the first refusal: a scene whose places overlap (uhumans2's
    disks) refuses every one, and a refusal cost as much as the overlay union's time there
    (a uhumans2 motion call has a single window). The one bit it learns is a fact of the
    scene, so planners of different goals share it."""

    def __init__(self) -> None:
        self.tiles = True

    def __call__(self, polys: np.ndarray) -> BaseGeometry:
        geom = coverage_union(polys) if self.tiles else None
        if geom is None:
            self.tiles = False
            geom = shapely.union_all(polys)
        return geom


def corridor_geometry(scene: SceneGraph, places: Iterable[int], forbidden: frozenset[str],
                      union: Callable[[np.ndarray], BaseGeometry] = union_of_places) -> BaseGeometry:
    """Union of the places minus the (slightly grown) interiors of every forbidden place."""
    geom = union(np.array([scene.places[i].polygon for i in places], dtype=object))
    if forbidden:
        bad = [p.polygon for p in scene.places_intersecting(geom) if p.id in forbidden]
        if bad:
            geom = geom.difference(shapely.union_all(shapely.buffer(np.array(bad, dtype=object), FORBIDDEN_PAD)))
    return geom


def border_point(border: BaseGeometry, free: BaseGeometry | None) -> XY | None:
    """A point on the free part of a shared border (`free` None: all of it is free): the middle
    of its longest free piece."""
    if border.is_empty:
        return None
    # Most borders lie wholly in the free corridor: a (prepared) covers test spares the overlay.
    part = border if free is None or free.covers(border) else border.intersection(free)
    if part.is_empty:
        return None
    pieces = list(getattr(part, "geoms", [part]))
    lines = [g for g in pieces if g.geom_type in ("LineString", "LinearRing") and g.length > 0]
    if lines:
        best = max(lines, key=lambda g: g.length)
        p = best.interpolate(0.5, normalized=True)
        return (p.x, p.y)
    areas = [g for g in pieces if g.geom_type == "Polygon" and g.area > 0]
    if areas:
        p = max(areas, key=lambda g: g.area).point_on_surface()
        return (p.x, p.y)
    pts = [g for g in pieces if g.geom_type == "Point"]
    if pts:
        return (pts[0].x, pts[0].y)
    return None


def border_points(borders: Sequence[BaseGeometry], frees: Sequence[BaseGeometry | None]) -> list[XY | None]:
    """`border_point` of each (border, free) pair; the middles of whole straight borders (the
    common case: two uncut tiling places) in one vectorised call."""
    out: list[XY | None] = [None] * len(borders)
    arr = np.array(borders, dtype=object)
    plain = np.array([f is None for f in frees], dtype=bool) if len(borders) else np.zeros(0, dtype=bool)
    plain &= (shapely.get_type_id(arr) == 1) & (shapely.length(arr) > 0)  # 1: LineString
    idx = np.flatnonzero(plain)
    mids = shapely.get_coordinates(shapely.line_interpolate_point(arr[idx], 0.5, normalized=True))
    for k, (x, y) in zip(idx.tolist(), mids.tolist()):
        out[k] = (x, y)
    for k in np.flatnonzero(~plain).tolist():
        out[k] = border_point(borders[k], frees[k])
    return out


def segments_covered(free: BaseGeometry, pts: Sequence[XY]) -> np.ndarray:
    """For each consecutive pair, whether the straight segment lies in `free` (closed)."""
    if len(pts) < 2:
        return np.zeros(0, dtype=bool)
    arr = np.asarray(pts, dtype=float)
    segs = shapely.linestrings(np.stack([arr[:-1], arr[1:]], axis=1))
    return _covers(free, segs)


SLACK = 1e-9  # metres of a segment allowed outside `free`: rounding of computed vertices


def _covers(free: BaseGeometry, lines: np.ndarray, tolerant: bool = True) -> np.ndarray:
    # A zero-length segment is a point: covers() on a degenerate LineString is unreliable.
    out = np.asarray(shapely.covers(free, lines), dtype=bool)
    zero = np.asarray(shapely.length(lines)) == 0
    if zero.any():
        firsts = shapely.get_point(lines[zero], 0)
        out[zero] = np.asarray(shapely.intersects(free, firsts), dtype=bool)
    if tolerant and not out.all():
        # Vertices computed on borders can sit 1e-15 outside; covers() is exact and says no.
        # free's obstacles are inflated and forbidden places padded far beyond this slack.
        bad = np.nonzero(~out)[0]
        outside = shapely.length(shapely.difference(lines[bad], free))
        out[bad] = np.asarray(outside) <= SLACK
    return out


def shortcut(free: BaseGeometry, pts: Sequence[XY], window: int = WINDOW) -> tuple[list[XY], list[int]]:
    """String pulling; returns the new vertices and the indices of segments still not free.

    From vertex i jump to the farthest j ≤ i + window whose straight segment is free; when none
    is, keep the segment to i + 1 and report it (it needs a repair).
    """
    pts = [tuple(map(float, p)) for p in pts]
    # Drop consecutive duplicates: they add nothing and confuse segment checks.
    clean: list[XY] = [pts[0]]
    for p in pts[1:]:
        if p != clean[-1]:
            clean.append(p)
    if len(clean) == 1:
        clean.append(clean[0])
    pts = clean
    n = len(pts)
    arr = np.asarray(pts, dtype=float)
    out = [pts[0]]
    bad: list[int] = []
    i = 0
    while i < n - 1:
        hi = min(n - 1, i + window)
        js = np.arange(i + 1, hi + 1)
        starts = np.repeat(arr[i][None, :], len(js), axis=0)
        lines = shapely.linestrings(np.stack([starts, arr[js]], axis=1))
        ok = _covers(free, lines, tolerant=False)
        good = js[ok]
        if len(good):
            j = int(good.max())
        else:
            j = i + 1
            if not _covers(free, lines[:1])[0]:
                bad.append(len(out) - 1)
        out.append(pts[j])
        i = j
    return out, bad


def taut(free: BaseGeometry, pts: Sequence[XY]) -> list[XY]:
    """String pulling repeated until no vertex goes: a pass looks WINDOW vertices ahead, so one
    pass over a long straight run keeps a kink every WINDOW crossings; the next pass sees past it."""
    pts = list(pts)
    while len(pts) > 2:
        nxt, bad = shortcut(free, pts)
        if bad or len(nxt) >= len(pts):
            break
        pts = nxt
    return pts


def taut_join(pts: list[XY], at: int, before: BaseGeometry, after: BaseGeometry) -> int:
    """Where two pieces of a path meet (vertex `at`, the last of the part in `before` and the first
    of the part in `after`), drop vertices while the straight segment between their neighbours
    lies in the two free spaces together; edits `pts`, returns how many vertices went."""
    dropped = 0
    while True:
        if 0 < at < len(pts) - 1 and _in_either(LineString([pts[at - 1], pts[at + 1]]), before, after):
            del pts[at]
        elif 1 < at < len(pts) and _in_either(LineString([pts[at - 2], pts[at]]), before, after):
            del pts[at - 1]
            at -= 1
        else:
            return dropped
        dropped += 1


def _in_either(seg: LineString, a: BaseGeometry, b: BaseGeometry) -> bool:
    return bool(shapely.length(shapely.difference(shapely.difference(seg, a), b)) <= SLACK)


def crop_for_repair(free: BaseGeometry, a: XY, b: XY, margin: float) -> BaseGeometry:
    """The piece of `free` near segment a-b where a and b are connected, or all of `free`."""
    from sgplan.motion.blocking import component_at

    seg = LineString([a, b]) if a != b else Point(a)
    for m in (margin, 3 * margin):
        box = Polygon.from_bounds(*seg.buffer(m).bounds) if not seg.is_empty else None
        if box is None:
            break
        piece = free.intersection(box)
        comp = component_at(piece, a)
        if comp is not None and shapely.intersects_xy(comp, b[0], b[1]):
            return comp
    comp = component_at(free, a)
    return comp if comp is not None else free
