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
polygons, see docs/formats.md) contains every corridor and two places sharing an edge overlap.

z is dropped: a multi-floor graph becomes overlapping 2D polygons (kept simple on purpose).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Collection
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Point
from shapely.strtree import STRtree

from sgplan.errors import SceneError
from sgplan.scene.capture import capture_stdout
from sgplan.scene.floors import Floors, place_floor
from sgplan.scene.footprints import PlaceNode, box_corners, footprint_of, object_radius, place_polygons
from sgplan.scene.native import MAX_COORD
from sgplan.scene.model import Place, Region, SceneGraph, SceneObject

# Terrain names that a ground robot cannot drive on; every other terrain is traversable by
# default (perception labels places generously: "surface" or "structure" under a place is
# usually still floor-level ground, so only the unambiguous obstacles are excluded).
DEFAULT_OBSTACLE_TERRAIN = frozenset(
    {"sky", "water", "wall", "ceiling", "window", "building", "fence", "tree", "rock", "pole", "vehicle", "boat"}
)

_OBJECTS, _PLACES, _ROOMS = 2, 3, 4
_log = logging.getLogger(__name__)
_MESH_PARTITION = 1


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
    if path.suffix not in (".json", ".sparkdsg"):  # spark_dsg's own message quotes the name twice
        raise SceneError(f"{path}: a Hydra JSON scene graph must be named *.json (spark_dsg reads it by its extension); rename it")
    try:
        with capture_stdout("spark_dsg"):
            return spark_dsg.DynamicSceneGraph.load(str(path))
    except (RuntimeError, ValueError, IndexError, KeyError, TypeError) as e:  # pybind11's mapping of C++ errors
        msg = " ".join(str(e).split()) or e.__class__.__name__
        raise SceneError(f"cannot read scene graph: {msg}") from None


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
    polygons, kinds = place_polygons(nodes, edges, is_mesh)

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
    return SceneGraph.assemble(name, places, edge_ids, objects, regions, meta)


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


def _place_nodes(layer: Any, ids: _IdMaker, is_mesh: bool) -> list[PlaceNode]:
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
        floor = place_floor(pos, distance, pts3)
        out.append(
            PlaceNode(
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


# --- objects ------------------------------------------------------------------------------------


def _objects(graph: Any, ids: _IdMaker, index: dict[int, int], places: list[Place], nodes: list[PlaceNode]) -> list[SceneObject]:
    if not _has_layer(graph, _OBJECTS, 0):
        return []
    ls = _labelspace(graph, _OBJECTS, 0)
    tree = STRtree([p.polygon for p in places])
    floors = Floors(nodes, tree)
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
        corners = box_corners(a)
        footprint, z_range = None, None
        hull = footprint_of(corners) if corners is not None else ()
        if corners is not None and len(hull) >= 3:
            footprint = hull
            floor = floors.under(x, y)
            z_range = (float(corners[:, 2].min()) - floor, float(corners[:, 2].max()) - floor)
        out.append(
            SceneObject(
                id=oid,
                label=_label_name(ls, int(a.semantic_label), a),
                position=(x, y, float(pos[2])),
                radius=object_radius(corners),
                place=place,
                footprint=footprint,
                z_range=z_range,
            )
        )
    return out


def _place_containing(tree: STRtree, places: list[Place], x: float, y: float) -> str | None:
    pt = Point(x, y)
    hits = [places[int(i)] for i in tree.query(pt, predicate="intersects")]
    if not hits:
        return None
    hits.sort(key=lambda p: (not p.traversable, not p.polygon.contains(pt), p.id))
    return hits[0].id
