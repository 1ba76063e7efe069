"""Read Hydra / Spark-DSG scene graphs (JSON or binary `.sparkdsg`) into a SceneGraph.

Everything is read through `spark_dsg.DynamicSceneGraph.load`; this module only turns its
nodes into the 2D model: place polygons, the place graph, objects and rooms.

Place footprints, by what the file holds:
- MESH_PLACES (layer 3, partition 1) with a `boundary`: the boundary projected to (x, y),
  repaired with `make_valid`, largest polygon kept.
- MESH_PLACES with an empty boundary: the Voronoi cell of the place position, clipped to a disk
  around the place, plus half of a corridor along each of its place-place edges.
- PLACES (layer 3, 3D places): the disk of the free-space radius `distance` around the
  position, plus half of a corridor along each place-place edge.
A corridor is split at its midpoint and each half is folded into the polygon of its end place
(the halves overlap around the midpoint), so the free space (the union of traversable place
polygons, see the README) contains every corridor and two places sharing an edge overlap.

z is dropped: a multi-floor graph becomes overlapping 2D polygons (kept simple on purpose).
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import math
import os
import sys
import tempfile
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.errors
from shapely.geometry import LineString, MultiPoint, Point, Polygon
from shapely.ops import nearest_points
from shapely.geometry.base import BaseGeometry
from shapely.strtree import STRtree

from sgplan.errors import SceneError
from sgplan.scene.native import MAX_COORD
from sgplan.scene.model import Place, Region, SceneGraph, SceneObject

# Terrain names that a ground robot cannot drive on; every other terrain is traversable by
# default (perception labels places generously: "surface" or "structure" under a place is
# usually still floor-level ground, so only the unambiguous obstacles are excluded).
DEFAULT_OBSTACLE_TERRAIN = frozenset(
    {"sky", "water", "wall", "ceiling", "window", "building", "fence", "tree", "rock", "pole", "vehicle", "boat"}
)
MIN_PLACE_RADIUS = 0.3  # m; 3D places closer than this to an obstacle still get a usable disk
MIN_CORRIDOR_HALF_WIDTH = 0.2  # m
DEFAULT_OBJECT_RADIUS = 0.25  # m; objects without a valid bounding box
# 2D places without a boundary: clip radius = factor * mean edge length, within [lo, hi].
MESH_RADIUS_FACTOR = 0.75
MESH_RADIUS_RANGE = (0.5, 3.0)
MESH_RADIUS_DEFAULT = 1.0
MESH_CORRIDOR_FACTOR = 0.4  # corridor half-width = factor * smaller clip radius of the two ends
QUAD_SEGS = 8

_OBJECTS, _PLACES, _ROOMS = 2, 3, 4
_log = logging.getLogger(__name__)
_MESH_PARTITION = 1


@dataclass(frozen=True)
class _PlaceNode:
    key: int  # spark_dsg node id (NodeSymbol value)
    id: str
    xy: tuple[float, float]
    distance: float | None  # 3D places only
    boundary: tuple[tuple[float, float], ...]  # 2D places only; may be empty
    floor: float  # z of the floor under the place (see _place_floor)
    label: int
    parents: tuple[int, ...]


def load_hydra(path: str | Path, traversable: Collection[str] | None = None) -> SceneGraph:
    """Load a Hydra / Spark-DSG file (JSON or `.sparkdsg`) as a SceneGraph.

    `traversable` is the set of terrain names the robot may drive on. A place's terrain is the
    name of its semantic label in the graph's labelspace (for 2D places without a labelspace of
    their own, the objects' labelspace, which their mesh labels come from), else "floor".
    Default (None): every terrain is traversable except clear obstacles
    (`DEFAULT_OBSTACLE_TERRAIN`: sky, water, wall, ceiling, window, building, fence, tree, rock,
    pole, vehicle, boat).

    Ids are the node symbols without parentheses: `P(754)` -> "P754", `O(3)` -> "O3",
    `R(1)` -> "R1" (3D places keep their lower-case `p`). Raises SceneError if spark_dsg cannot
    read the file or the graph has no places.
    """
    path = Path(path)
    graph = read_dsg(path)
    return scene_from_dsg(graph, name=path.stem.removesuffix(".json"), traversable=traversable)


def read_dsg(path: str | Path) -> Any:
    """`DynamicSceneGraph.load` with its C++ warnings kept off stdout (logged at INFO) and its
    errors as SceneError."""
    import spark_dsg

    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: no such file")
    try:
        with _capture_stdout():
            return spark_dsg.DynamicSceneGraph.load(str(path))
    except (RuntimeError, ValueError, IndexError, KeyError, TypeError) as e:  # pybind11's mapping of C++ errors
        msg = " ".join(str(e).split()) or e.__class__.__name__
        raise SceneError(f"cannot read scene graph: {msg}") from None


@contextlib.contextmanager
def _capture_stdout() -> Iterator[None]:
    """Point fd 1 at a temporary file for the duration and log what landed there: spark_dsg
    writes its warnings with std::cout, which bypasses sys.stdout, and a command printing JSON
    or PDDL on stdout must stay parseable (`-v` shows the messages)."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no stdout at all: nothing to protect
        yield
        return
    with tempfile.TemporaryFile() as sink:
        try:
            os.dup2(sink.fileno(), 1)
            yield
        finally:
            _flush_c_stdio()  # C stdio buffers what C++ wrote; flush it while fd 1 is the sink
            os.dup2(saved, 1)
            os.close(saved)
            sink.seek(0)
            for line in sink.read().decode("utf-8", "replace").splitlines():
                if line.strip():
                    _log.info("spark_dsg: %s", line.strip())


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


# --- graph -> scene ---------------------------------------------------------------------------


def scene_from_dsg(graph: Any, name: str = "hydra", traversable: Collection[str] | None = None) -> SceneGraph:
    """Convert a loaded `spark_dsg.DynamicSceneGraph` (see `load_hydra` for the rules)."""
    import spark_dsg

    ids = _IdMaker(spark_dsg.NodeSymbol)
    layer, partition = _place_layer(graph)
    is_mesh = partition == _MESH_PARTITION
    nodes = _place_nodes(graph.get_layer(layer, partition), ids, is_mesh)
    if not nodes:
        raise SceneError("scene graph has no places (layer PLACES or MESH_PLACES is empty)")
    index = {n.key: i for i, n in enumerate(nodes)}
    edges = _place_edges(graph.get_layer(layer, partition), index)

    regions, room_of = _rooms(graph, ids)
    polygons, kinds = _place_polygons(nodes, edges, is_mesh)

    place_ls = _labelspace(graph, layer, partition)
    if not place_ls and is_mesh:
        place_ls = _labelspace(graph, _OBJECTS, 0)
    obstacle = DEFAULT_OBSTACLE_TERRAIN
    allowed = None if traversable is None else frozenset(traversable)
    places = []
    for n, poly in zip(nodes, polygons):
        terrain = place_ls.get(n.label, "floor")
        ok = terrain not in obstacle if allowed is None else terrain in allowed
        region = next((room_of[p] for p in n.parents if p in room_of), None)
        places.append(Place(id=n.id, polygon=poly, terrain=terrain, traversable=ok, region=region))

    objects = _objects(graph, ids, index, places, nodes)
    edge_ids = tuple((nodes[a].id, nodes[b].id) for a, b in edges)
    meta = {
        "source": "hydra",
        "place_layer": "MESH_PLACES" if is_mesh else "PLACES",
        "place_geometry": ", ".join(f"{k}: {v}" for k, v in sorted(kinds.items())),
        "projection": "z dropped; places on different floors may overlap in 2D",
        "ids": "spark_dsg node symbol without parentheses, e.g. P(754) -> P754",
    }
    if ids.renamed:
        meta["renamed_ids"] = ", ".join(f"{a}->{b}" for a, b in ids.renamed)
    return SceneGraph(
        name=name,
        places=tuple(places),
        edges=edge_ids,
        objects=tuple(objects),
        regions=tuple(regions),
        metadata=tuple(sorted(meta.items())),
    )


class _IdMaker:
    """Short unique ids from node symbols: `P(754)` -> "P754"; a clash gets a layer suffix."""

    def __init__(self, symbol: Any) -> None:
        self._symbol = symbol
        self._used: set[str] = set()
        self.renamed: list[tuple[str, str]] = []

    def __call__(self, key: int, layer: str) -> str:
        s = self._symbol(key)
        cat = "".join(c for c in str(s.category) if c.isalnum()) or "N"
        base = f"{cat}{s.category_id}"
        out, k = base, 1
        while out in self._used:
            out = f"{base}_{layer}" if k == 1 else f"{base}_{layer}_{k}"
            k += 1
        if out != base:
            self.renamed.append((base, out))
        self._used.add(out)
        return out


def _has_layer(graph: Any, layer: int, partition: int) -> bool:
    return bool(graph.has_layer(layer, partition))  # False for absent layers; no error to catch


def _place_layer(graph: Any) -> tuple[int, int]:
    # 2D mesh places lie on the ground, so they are the better footprint when a file has both.
    if _has_layer(graph, _PLACES, _MESH_PARTITION) and graph.get_layer(_PLACES, _MESH_PARTITION).num_nodes() > 0:
        return _PLACES, _MESH_PARTITION
    if _has_layer(graph, _PLACES, 0):
        return _PLACES, 0
    raise SceneError("scene graph has no places layer (PLACES or MESH_PLACES)")


def _labelspace(graph: Any, layer: int, partition: int) -> dict[int, str]:
    # An absent labelspace is an empty one; one that cannot be read would silently turn every
    # place into traversable floor, so it is an error that says so.
    try:
        ls = graph.get_labelspace(layer, partition)
        names = ls.labels_to_names
        return {int(k): str(v) for k, v in (names() if callable(names) else names).items()}
    except (RuntimeError, TypeError, ValueError, AttributeError) as e:
        raise SceneError(f"cannot read the labelspace of layer {layer} partition {partition}: {e}") from None


def _finite(v: Any) -> bool:
    """Finite and within MAX_COORD metres: beyond that, geometry overflows (GEOS, matplotlib)."""
    return v is not None and all(abs(float(c)) <= MAX_COORD for c in v)


def _place_nodes(layer: Any, ids: _IdMaker, is_mesh: bool) -> list[_PlaceNode]:
    out = []
    for n in sorted(layer.nodes, key=lambda n: n.id.value):
        a = n.attributes
        pos = np.asarray(a.position, dtype=float)
        if pos.shape[0] < 2 or not _finite(pos[:2]):
            raise SceneError(f"place {n.id.str()} has a non-finite or out-of-range position")
        boundary: tuple[tuple[float, float], ...] = ()
        distance = None
        if is_mesh:
            pts3 = [tuple(map(float, p[:3])) for p in getattr(a, "boundary", [])]
            pts3 = [p for p in pts3 if _finite(p)]
            boundary = tuple(p[:2] for p in pts3)
        else:
            d = float(getattr(a, "distance", 0.0))
            if math.isfinite(d) and abs(d) > MAX_COORD:
                raise SceneError(f"place {n.id.str()}: distance {d:g} is out of range (<= {MAX_COORD:g} m)")
            distance = d if math.isfinite(d) else 0.0
            pts3 = []
        floor = _place_floor(pos, distance, pts3)
        out.append(
            _PlaceNode(
                key=n.id.value,
                id=ids(n.id.value, "place"),
                xy=(_snap(pos[0]), _snap(pos[1])),
                distance=distance,
                boundary=boundary,
                floor=floor,
                label=int(a.semantic_label),
                parents=tuple(int(p) for p in n.parents()),
            )
        )
    return out


def _snap(v: Any) -> float:
    # Micrometres, as the native format writes: sub-micrometre offsets (e.g. 3e-80) between
    # place positions make GEOS's overlay fail ("side location conflict").
    x = round(float(v), 6)
    return 0.0 if x == 0 else x


def _place_floor(pos: np.ndarray, distance: float | None, boundary: list[tuple[float, ...]]) -> float:
    """The floor under a place. A 2D (mesh) place lies on the ground mesh: the median z of its
    boundary, else its position's z. A 3D place is the centre of a free sphere of radius
    `distance`, which the floor bounds from below: position z minus distance."""
    z = float(pos[2]) if pos.shape[0] >= 3 and math.isfinite(float(pos[2])) else 0.0
    if distance is not None:
        return z - distance
    if boundary:
        return float(np.median([p[2] for p in boundary]))
    return z


def _place_edges(layer: Any, index: dict[int, int]) -> list[tuple[int, int]]:
    seen: set[tuple[int, int]] = set()
    out = []
    for e in layer.edges:
        a, b = index.get(e.source), index.get(e.target)
        if a is None or b is None or a == b:
            continue
        key = (min(a, b), max(a, b))
        if key not in seen:
            seen.add(key)
            out.append((a, b))
    return out


def _rooms(graph: Any, ids: _IdMaker) -> tuple[list[Region], dict[int, str]]:
    if not _has_layer(graph, _ROOMS, 0):
        return [], {}
    ls = _labelspace(graph, _ROOMS, 0)
    regions, room_of = [], {}
    for n in sorted(graph.get_layer(_ROOMS, 0).nodes, key=lambda n: n.id.value):
        rid = ids(n.id.value, "room")
        regions.append(Region(id=rid, label=_label_name(ls, int(n.attributes.semantic_label), n.attributes)))
        room_of[n.id.value] = rid
    return regions, room_of


def _label_name(ls: dict[int, str], label: int, attrs: Any) -> str:
    if label in ls:
        return ls[label]
    if label == int(getattr(attrs, "NO_SEMANTIC_LABEL", -1)):
        return "unknown"
    return f"class_{label}"


# --- geometry -----------------------------------------------------------------------------------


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


def _boundary_polygon(n: _PlaceNode) -> Polygon | None:
    if len(n.boundary) < 3:
        return None
    return _as_polygon(Polygon(n.boundary))


def _half_corridor(a: tuple[float, float], b: tuple[float, float], half_width: float) -> BaseGeometry | None:
    """The half of the corridor a-b on a's side: round caps make the halves overlap at the middle."""
    if math.hypot(a[0] - b[0], a[1] - b[1]) < 1e-9:
        return None
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    return LineString([a, mid]).buffer(half_width, quad_segs=QUAD_SEGS)


def _place_polygons(
    nodes: list[_PlaceNode], edges: list[tuple[int, int]], is_mesh: bool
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
        for i in missing:
            base[i] = Point(nodes[i].xy).buffer(radius[i], quad_segs=QUAD_SEGS)
        kinds["disk"] = n

    # Derived regions own half of each of their edges' corridors (built in one vectorised call).
    derived = set(missing)
    pieces: list[list[BaseGeometry]] = [[g] if g is not None else [] for g in base]
    owners, segs, widths = [], [], []
    for a, b in edges:
        w = max(min(half_width[a], half_width[b]), MIN_CORRIDOR_HALF_WIDTH)
        for i, j in ((a, b), (b, a)):
            if i in derived and math.dist(nodes[i].xy, nodes[j].xy) > 1e-9:
                mid = ((xy[i] + xy[j]) / 2).tolist()
                owners.append(i)
                segs.append([nodes[i].xy, mid])
                widths.append(w)
    if segs:
        halves = shapely.buffer(shapely.linestrings(np.array(segs, dtype=float)), np.array(widths), quad_segs=QUAD_SEGS)
        for i, h in zip(owners, halves):
            pieces[i].append(h)
    polys: list[Polygon] = []
    for i, parts in enumerate(pieces):
        g = parts[0] if len(parts) == 1 else shapely.union_all(parts)
        p = _as_polygon(g)
        if p is None:  # degenerate: fall back to the minimum disk around the position
            p = Point(nodes[i].xy).buffer(MIN_PLACE_RADIUS, quad_segs=QUAD_SEGS)
        polys.append(p)
    # Two derived ends already overlap around the midpoint; only boundary polygons can leave gaps.
    _connect_edges(polys, [(a, b) for a, b in edges if a not in derived or b not in derived], half_width)
    return polys, kinds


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


# --- objects ------------------------------------------------------------------------------------


def _objects(graph: Any, ids: _IdMaker, index: dict[int, int], places: list[Place], nodes: list[_PlaceNode]) -> list[SceneObject]:
    if not _has_layer(graph, _OBJECTS, 0):
        return []
    ls = _labelspace(graph, _OBJECTS, 0)
    tree = STRtree([p.polygon for p in places])
    floors = _Floors(nodes, tree)
    out = []
    for n in sorted(graph.get_layer(_OBJECTS, 0).nodes, key=lambda n: n.id.value):
        a = n.attributes
        oid = ids(n.id.value, "object")
        pos = np.asarray(a.position, dtype=float)
        if pos.shape[0] < 3 or not _finite(pos[:3]):
            raise SceneError(f"object {n.id.str()} has a non-finite position")
        x, y = float(pos[0]), float(pos[1])
        place = next((places[index[p]].id for p in n.parents() if p in index), None)
        if place is None:
            place = _place_containing(tree, places, x, y)
        corners = _box_corners(a)
        footprint, z_range = None, None
        hull = _footprint(corners) if corners is not None else ()
        if corners is not None and len(hull) >= 3:
            footprint = hull
            floor = floors.under(x, y)
            z_range = (float(corners[:, 2].min()) - floor, float(corners[:, 2].max()) - floor)
        out.append(
            SceneObject(
                id=oid,
                label=_label_name(ls, int(a.semantic_label), a),
                position=(x, y, float(pos[2])),
                radius=_object_radius(corners),
                place=place,
                footprint=footprint,
                z_range=z_range,
            )
        )
    return out


class _Floors:
    """The floor under a point: for 3D places the lowest floor of the places whose ground disk
    covers it (else of the 3 nearest places); for 2D places that of the place containing it
    (else of the nearest place)."""

    def __init__(self, nodes: list[_PlaceNode], tree: STRtree) -> None:
        self.tree = tree
        self.xy = np.array([n.xy for n in nodes], dtype=float)
        self.floor = np.array([n.floor for n in nodes], dtype=float)
        self.is_3d = bool(nodes) and nodes[0].distance is not None
        self.reach = np.array([max(n.distance or 0.0, MIN_PLACE_RADIUS) for n in nodes], dtype=float)

    def under(self, x: float, y: float) -> float:
        d = np.hypot(self.xy[:, 0] - x, self.xy[:, 1] - y)
        if self.is_3d:
            cover = d <= self.reach
            return float(self.floor[cover].min() if cover.any() else self.floor[np.argsort(d)[:3]].min())
        hits = sorted(int(i) for i in self.tree.query(Point(x, y), predicate="intersects"))
        return float(self.floor[hits].min() if hits else self.floor[int(np.argmin(d))])


def _box_corners(attrs: Any) -> np.ndarray | None:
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


def _footprint(corners: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The xy-projection of the box: a rectangle for an upright box, a hexagon for a tilted one."""
    hull = MultiPoint([tuple(c[:2]) for c in corners]).convex_hull
    ring = list(hull.exterior.coords)[:-1] if isinstance(hull, Polygon) else []
    return tuple((float(x), float(y)) for x, y in ring)


def _object_radius(corners: np.ndarray | None) -> float:
    """Half the box's xy diagonal: a disk that covers the box from every heading."""
    if corners is None:  # object nodes without a usable box get the default disk
        _log.debug("object without a usable bounding box: radius %g m", DEFAULT_OBJECT_RADIUS)
        return DEFAULT_OBJECT_RADIUS
    c = corners[:, :2]
    r = 0.5 * float(np.max(np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))))
    return r if math.isfinite(r) and r > 0 else DEFAULT_OBJECT_RADIUS


def _place_containing(tree: STRtree, places: list[Place], x: float, y: float) -> str | None:
    pt = Point(x, y)
    hits = [places[int(i)] for i in tree.query(pt, predicate="intersects")]
    if not hits:
        return None
    hits.sort(key=lambda p: (not p.traversable, not p.polygon.contains(pt), p.id))
    return hits[0].id
