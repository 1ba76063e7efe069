"""Footprint geometry of Hydra scene graphs, with no spark_dsg in it: place polygons from 2D
(mesh) and 3D places with the corridors along their edges folded in, and the xy-footprints of
object bounding boxes."""

from __future__ import annotations

import logging
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points
from shapely.strtree import STRtree

MIN_PLACE_RADIUS = 0.3  # m; 3D places closer than this to an obstacle still get a usable disk
MIN_CORRIDOR_HALF_WIDTH = 0.2  # m
DEFAULT_OBJECT_RADIUS = 0.25  # m; objects without a valid bounding box
# 2D places without a boundary: clip radius = factor * mean edge length, within [lo, hi].
MESH_RADIUS_FACTOR = 0.75
MESH_RADIUS_RANGE = (0.5, 3.0)
MESH_RADIUS_DEFAULT = 1.0
MESH_CORRIDOR_FACTOR = 0.4  # corridor half-width = factor * smaller clip radius of the two ends
QUAD_SEGS = 8
UNION_THREADS_FROM = 500  # places: below this, starting the threads costs more than they save
_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlaceNode:
    key: int  # spark_dsg node id (NodeSymbol value)
    id: str
    xy: tuple[float, float]
    distance: float | None  # 3D places only
    boundary: tuple[tuple[float, float], ...]  # 2D places only; may be empty
    floor: float  # z of the floor under the place (see place_floor)
    label: int
    parents: tuple[int, ...]


def _as_polygon(geom: BaseGeometry) -> Polygon | None:
    """A valid Polygon from any geometry: make_valid, then the largest polygonal part."""
    if geom.is_empty:
        return None
    if not geom.is_valid:
        geom = shapely.make_valid(geom)
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and not g.is_empty]
    if not parts:  # make_valid can leave collections nested one level deeper
        parts = [
            g for sub in shapely.get_parts(geom) for g in shapely.get_parts(sub) if isinstance(g, Polygon) and not g.is_empty
        ]
    if not parts:
        return None
    best = max(parts, key=lambda g: g.area)
    return best if best.area > 1e-9 else None


def _boundary_polygon(n: PlaceNode) -> Polygon | None:
    if len(n.boundary) < 3:
        return None
    return _as_polygon(Polygon(n.boundary))


def _half_corridor(a: tuple[float, float], b: tuple[float, float], half_width: float) -> BaseGeometry | None:
    """The half of the corridor a-b on a's side: round caps make the halves overlap at the middle."""
    if math.hypot(a[0] - b[0], a[1] - b[1]) < 1e-9:
        return None
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    return LineString([a, mid]).buffer(half_width, quad_segs=QUAD_SEGS)


def place_polygons(
    nodes: list[PlaceNode], edges: list[tuple[int, int]], is_mesh: bool
) -> tuple[list[Polygon], dict[str, int]]:
    n = len(nodes)
    xy = np.array([p.xy for p in nodes], dtype=float)
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges:
        nbrs[a].append(b)
        nbrs[b].append(a)

    base: list[Polygon | None] = [None] * n
    kinds: dict[str, int] = {}
    if is_mesh:
        base = [_boundary_polygon(p) for p in nodes]
        kinds["boundary"] = sum(p is not None for p in base)
        radius = _mesh_radii(xy, nbrs)
        half_width = [MESH_CORRIDOR_FACTOR * r for r in radius]
        missing = [i for i in range(n) if base[i] is None]
        if missing:
            cells = _voronoi_cells(xy, missing)
            for i in missing:
                disk = Point(nodes[i].xy).buffer(radius[i], quad_segs=QUAD_SEGS)
                base[i] = _as_polygon(cells[i].intersection(disk)) if cells[i] is not None else disk
            kinds["voronoi"] = len(missing)
    else:
        radius = [max(p.distance or 0.0, MIN_PLACE_RADIUS) for p in nodes]
        half_width = [r / 2 for r in radius]  # corridor width ~ the smaller free-space radius
        missing = list(range(n))
        # One vectorised buffer: the same disks as Point(xy).buffer(r) one at a time.
        base = list(shapely.buffer(shapely.points(xy), np.array(radius), quad_segs=QUAD_SEGS)) if n else []
        kinds["disk"] = n

    derived = np.zeros(n, dtype=bool)
    derived[missing] = True
    pieces: list[list[BaseGeometry]] = [[g] if g is not None else [] for g in base]
    disks = None if is_mesh else np.array(radius, dtype=float)
    for i, h in _corridor_halves(nodes, xy, edges, derived, half_width, disks):
        pieces[i].append(h)
    polys = _merged(nodes, pieces)
    # Two derived ends already overlap around the midpoint; only boundary polygons can leave gaps.
    _connect_edges(polys, [(a, b) for a, b in edges if not (derived[a] and derived[b])], half_width)
    return polys, kinds


def _corridor_halves(nodes: list[PlaceNode], xy: np.ndarray, edges: list[tuple[int, int]], derived: np.ndarray,
                     half_width: list[float], disks: np.ndarray | None = None) -> list[tuple[int, BaseGeometry]]:
    """(owner, half corridor) for each end of each edge that is a derived region, edge by edge,
    the edge's first end first: each half runs from its owner to the edge's middle. Built in one
    vectorised buffer (arrays of the same values the edge-by-edge loop computed). `disks`: each
    place's disk radius when its region is that disk; a half inside its owner's disk adds nothing
    to the union and is left out (uhumans2: 8,700 of 20,400, 40% of its conversion's unions)."""
    if not edges:
        return []
    ends = np.array(edges, dtype=np.int64)
    owner, other = ends.reshape(-1), ends[:, ::-1].reshape(-1)  # (a, b), then (b, a), per edge
    hw = np.array(half_width, dtype=float)
    width = np.repeat(np.maximum(np.minimum(hw[ends[:, 0]], hw[ends[:, 1]]), MIN_CORRIDOR_HALF_WIDTH), 2)
    apart = np.fromiter(map(math.dist, (nodes[i].xy for i in owner.tolist()), (nodes[j].xy for j in other.tolist())),
                        dtype=float, count=len(owner)) > 1e-9
    useful = derived[owner] & apart
    if disks is not None:
        useful &= ~_inside_disk(xy, owner, other, width, disks)
    keep = np.flatnonzero(useful)
    own, oth = owner[keep], other[keep]
    segs = np.stack([xy[own], (xy[own] + xy[oth]) / 2], axis=1)
    halves = shapely.buffer(shapely.linestrings(segs), width[keep], quad_segs=QUAD_SEGS)
    return list(zip(own.tolist(), halves.tolist()))


def _inside_disk(xy: np.ndarray, owner: np.ndarray, other: np.ndarray, width: np.ndarray, disks: np.ndarray) -> np.ndarray:
    """Whether each half corridor (owner to the middle, `width` wide) lies inside its owner's
    polygonal disk: its farthest point from the owner is half the edge plus the width away,
    and the disk's polygon holds the circle of its inner radius (a margin of 1e-9 m)."""
    reach = np.hypot(*(xy[other] - xy[owner]).T) / 2 + width
    return reach <= disks[owner] * math.cos(math.pi / (4 * QUAD_SEGS)) - 1e-9


def _unions(pieces: list[list[BaseGeometry]]) -> list[BaseGeometry]:
    """Each place's pieces unioned, on two threads when there are many: GEOS releases the GIL
    in a union, and uhumans2's 3,319 unions are half of its conversion (the same polygons as
    one thread gives, in the same order)."""
    def one(parts: list[BaseGeometry]) -> BaseGeometry:
        return parts[0] if len(parts) == 1 else shapely.union_all(parts)

    if len(pieces) < UNION_THREADS_FROM:
        return [one(p) for p in pieces]
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(one, pieces, chunksize=64))


def _merged(nodes: list[PlaceNode], pieces: list[list[BaseGeometry]]) -> list[Polygon]:
    """Each place's pieces as one polygon (`_as_polygon` of their union; a union that is a plain
    valid polygon is that polygon, checked for all at once), else the minimum disk."""
    merged = _unions(pieces)
    arr = np.array(merged, dtype=object)
    plain = (shapely.get_type_id(arr) == 3) & shapely.is_valid(arr) & (shapely.area(arr) > 1e-9)
    polys: list[Polygon] = []
    for i, (g, ok) in enumerate(zip(merged, plain.tolist())):
        p = g if ok else _as_polygon(g)
        if p is None:  # degenerate: fall back to the minimum disk around the position
            p = Point(nodes[i].xy).buffer(MIN_PLACE_RADIUS, quad_segs=QUAD_SEGS)
        polys.append(p)
    return polys


def _mesh_radii(xy: np.ndarray, nbrs: list[list[int]]) -> list[float]:
    lo, hi = MESH_RADIUS_RANGE
    out = []
    for i, ns in enumerate(nbrs):
        if not ns:
            out.append(MESH_RADIUS_DEFAULT)
            continue
        mean = float(np.mean(np.hypot(*(xy[ns] - xy[i]).T)))
        out.append(min(max(MESH_RADIUS_FACTOR * mean, lo), hi))
    return out


def _voronoi_cells(xy: np.ndarray, which: list[int]) -> dict[int, Polygon | None]:
    """The Voronoi cell of each place in `which` (coincident places share a cell)."""
    if len(xy) < 2:
        return {i: None for i in which}
    pts = MultiPoint([tuple(p) for p in xy])
    extent = pts.envelope.buffer(MESH_RADIUS_RANGE[1] * 4 + 1.0)
    try:
        # snapping nearly coincident places together keeps GEOS from failing on them
        cells = list(shapely.get_parts(shapely.voronoi_polygons(pts, tolerance=1e-6, extend_to=extent)))
    except shapely.errors.GEOSException:
        cells = []
    if not cells:
        return {i: None for i in which}
    tree = STRtree(cells)
    out: dict[int, Polygon | None] = {}
    for i in which:
        hits = tree.query(Point(xy[i]), predicate="intersects")
        out[i] = cells[int(hits[0])] if len(hits) else None
    return out


def _connect_edges(polys: list[Polygon], edges: list[tuple[int, int]], half_width: list[float]) -> None:
    """Make every edge's two polygons overlap: boundary polygons from perception may leave a
    gap; the gap is bridged by a corridor between their nearest points, halved between them."""
    if not edges:
        return
    a_idx = np.array([a for a, _ in edges])
    b_idx = np.array([b for _, b in edges])
    arr = np.array(polys, dtype=object)
    overlap = shapely.area(shapely.intersection(arr[a_idx], arr[b_idx]))
    for k in np.flatnonzero(overlap <= 1e-9):
        a, b = edges[int(k)]
        pa, pb = nearest_points(polys[a], polys[b])
        w = max(min(half_width[a], half_width[b]), MIN_CORRIDOR_HALF_WIDTH)
        for i, (s, t) in ((a, (pa, pb)), (b, (pb, pa))):
            h = _half_corridor((s.x, s.y), (t.x, t.y), w)
            if h is None:  # touching at a point: a small disk there
                h = s.buffer(w, quad_segs=QUAD_SEGS)
            merged = _as_polygon(shapely.union_all([polys[i], h]))
            if merged is not None:
                polys[i] = merged


def box_corners(attrs: Any) -> np.ndarray | None:
    """The 8 corners (world frame) of the object's bounding box, oriented or axis-aligned."""
    bb = getattr(attrs, "bounding_box", None)
    if bb is None or not bb.is_valid():
        return None
    dims = np.asarray(bb.dimensions, dtype=float).reshape(-1)
    centre = np.asarray(bb.world_P_center, dtype=float).reshape(-1)
    rot = np.asarray(bb.world_R_center, dtype=float).reshape(3, 3)
    if dims.shape[0] != 3 or centre.shape[0] != 3 or not (np.isfinite(dims).all() and np.isfinite(centre).all() and np.isfinite(rot).all()):
        return None
    if (dims <= 0).any():
        return None
    signs = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])
    return centre + (signs * dims) @ rot.T


def footprint_of(corners: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The xy-projection of the box: a rectangle for an upright box, a hexagon for a tilted one."""
    hull = MultiPoint([tuple(c[:2]) for c in corners]).convex_hull
    ring = list(hull.exterior.coords)[:-1] if isinstance(hull, Polygon) else []
    return tuple((float(x), float(y)) for x, y in ring)


def object_radius(corners: np.ndarray | None) -> float:
    """Half the box's xy diagonal: a disk that covers the box from every heading."""
    if corners is None:  # object nodes without a usable box get the default disk
        _log.debug("object without a usable bounding box: radius %g m", DEFAULT_OBJECT_RADIUS)
        return DEFAULT_OBJECT_RADIUS
    c = corners[:, :2]
    r = 0.5 * float(np.max(np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))))
    return r if math.isfinite(r) and r > 0 else DEFAULT_OBJECT_RADIUS
