"""The scene-graph model: places (2D polygons), the place graph, objects and regions.

Immutable once built; every derived structure (index, graph, spatial tree) is computed on
first use and cached, so loading stays cheap and nothing runs at import time.
"""

from __future__ import annotations

import math
import operator
import weakref
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from itertools import chain, repeat
from operator import attrgetter

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.strtree import STRtree

from sgplan.errors import SceneError
from sgplan.scene.graph import PlaceGraphViews
from sgplan.scene.placegraph import read_only

XY = tuple[float, float]
OUTLINE_QUAD_SEGS = 16  # an object disk's outline: a 64-gon


@dataclass(frozen=True)
class Place:
    """A region of the ground the robot can be in; `traversable` follows its terrain."""

    id: str
    polygon: Polygon
    terrain: str = "floor"
    traversable: bool = True
    region: str | None = None

    @property
    def centroid(self) -> XY:
        c = self.polygon.centroid
        return (c.x, c.y)


@dataclass(frozen=True)
class SceneObject:
    """An object standing at `position`: a disk of `radius`, or its `footprint` polygon.

    `footprint` is in the world frame with the object at `position`; geometry elsewhere is the
    same polygon translated (`footprint_at`). `z_range` is the vertical extent above the floor
    under the object; `None` means "from the floor up", an obstacle for every robot.
    """

    id: str
    label: str
    position: tuple[float, float, float]
    radius: float
    place: str | None = None
    footprint: tuple[XY, ...] | None = None
    z_range: tuple[float, float] | None = None

    @property
    def xy(self) -> XY:
        return (self.position[0], self.position[1])

    def footprint_at(self, xy: XY | None = None) -> Polygon | None:
        """The footprint polygon with the object moved to `xy` (default: where it stands)."""
        if self.footprint is None:
            return None
        dx, dy = (0.0, 0.0) if xy is None else (xy[0] - self.position[0], xy[1] - self.position[1])
        return Polygon([(x + dx, y + dy) for x, y in self.footprint])

    def shape_at(self, xy: XY | None = None) -> BaseGeometry:
        """What the robot keeps `clearance` from: the footprint, else the position's point."""
        poly = self.footprint_at(xy)
        return Point(self.xy if xy is None else xy) if poly is None else poly

    def clearance(self, robot_radius: float) -> float:
        """How far the robot centre stays from `shape_at`: a disk adds its radius."""
        return robot_radius if self.footprint is not None else self.radius + robot_radius

    def outline_at(self, xy: XY | None = None) -> Polygon:
        """The area the object covers at `xy`: its footprint, else a polygon around its disk."""
        poly = self.footprint_at(xy)
        if poly is not None:
            return poly
        return Point(self.xy if xy is None else xy).buffer(_outer_radius(self.radius), OUTLINE_QUAD_SEGS)

    def blocks_below(self, height: float) -> bool:
        """Whether the object reaches into the height band [0, height) above its floor."""
        return self.z_range is None or self.z_range[0] < height


@dataclass(frozen=True)
class Region:
    """A room, street or building: a grouping of places."""

    id: str
    label: str = ""


@dataclass(frozen=True, eq=False)
class SceneGraph(PlaceGraphViews):
    """Places, the place graph's edges, objects and regions; validated on construction."""

    name: str
    places: tuple[Place, ...]
    edges: tuple[tuple[str, str], ...]
    objects: tuple[SceneObject, ...] = ()
    regions: tuple[Region, ...] = ()
    metadata: tuple[tuple[str, str], ...] = field(default=())
    # Fixed 2D obstacles cut from a mesh for one robot height band (see sgplan.scene.mesh);
    # they come with a problem, not with the scene file.
    mesh_obstacles: tuple[Polygon, ...] = ()

    def __post_init__(self) -> None:
        _validate(self, *self.__dict__.pop("_base", (None, None)))  # `_base`: set by `_revised`

    def with_objects(self, objects: Iterable[SceneObject]) -> SceneGraph:
        """This scene with other objects. Its places, edges and regions are shared with what was
        derived of them (indexes, trees, the searches' rows), and only objects it does not hold
        already are checked: an update of a few objects on kitti's 70,000 places without
        checking and indexing them again. The caches go into the new instance before
        its construction runs the checks, which then read them."""
        since = self.__dict__.get("_since", (weakref.ref(self), ()))  # the places are this scene's
        return self._revised(self.places, tuple(objects), _LAYOUT_CACHES, since)

    def with_place_flags(self, changed: Mapping[int, Place]) -> SceneGraph:
        """This scene with the places at positions `changed` replaced by ones whose
        `traversable`, `terrain` or `region` differ (a door closed), with the same ids and the
        same polygon objects: the polygons' array and tree and the edges' rows are shared, and
        only the changed places are checked."""
        old = self.places
        if any(not 0 <= k < len(old) or p.id != old[k].id or p.polygon is not old[k].polygon for k, p in changed.items()):
            raise SceneError("with_place_flags keeps every place's id, order and polygon")
        places = list(old)
        for k, p in changed.items():
            places[k] = p
        return self._revised(tuple(places), self.objects, _LAYOUT_CACHES - _FLAG_CACHES, (weakref.ref(self), tuple(sorted(changed))))

    def replaced_places(self, since: SceneGraph) -> list[int] | None:
        """The positions of the places this scene holds in place of `since`'s, when it was made
        from `since` by `with_objects` / `with_place_flags` (None: not known; compare them)."""
        got = self.__dict__.get("_since")
        return list(got[1]) if got is not None and got[0]() is since else None

    def _revised(self, places: tuple[Place, ...], objects: tuple[SceneObject, ...], shared: frozenset[str],
                 since: tuple[weakref.ref[SceneGraph], tuple[int, ...]]) -> SceneGraph:
        new = object.__new__(SceneGraph)
        new.__dict__.update({k: v for k, v in self.__dict__.items() if k in shared})
        new.__dict__["_base"] = (self, since[1] if since[0]() is self else ())
        new.__dict__["_since"] = since
        SceneGraph.__init__(new, self.name, places, self.edges, objects, self.regions, self.metadata, self.mesh_obstacles)
        return new

    # --- lookups -------------------------------------------------------------------------
    @classmethod
    def assemble(cls, name: str, places: Iterable[Place], edges: tuple[tuple[str, str], ...], objects: Iterable[SceneObject],
                 regions: Iterable[Region], metadata: Mapping[str, str]) -> SceneGraph:
        """A scene from what a loader or a generator built: sequences, and the metadata as a
        mapping (stored sorted, so the same scene always writes the same file)."""
        return cls(name=name, places=tuple(places), edges=edges, objects=tuple(objects), regions=tuple(regions),
                   metadata=tuple(sorted(metadata.items())))

    @cached_property
    def place_index(self) -> dict[str, Place]:
        return dict(zip(self.place_position, self.places))

    @cached_property
    def place_position(self) -> dict[str, int]:
        """Each place id's position in `places` (made by the validation, kept for the indexes)."""
        return dict(zip(map(attrgetter("id"), self.places), range(len(self.places))))  # C loops: 180,000 places

    @cached_property
    def edge_ends(self) -> np.ndarray:
        """The edges as rows of their ends' positions in `places` (read-only)."""
        return read_only(_edge_ends(self.edges, self.place_position))

    @cached_property
    def polygons(self) -> np.ndarray:
        """The places' polygons as one object array (read-only), for vectorised shapely calls."""
        return read_only(np.array([p.polygon for p in self.places], dtype=object))

    @cached_property
    def object_index(self) -> dict[str, SceneObject]:
        return {o.id: o for o in self.objects}

    @cached_property
    def region_index(self) -> dict[str, Region]:
        return {r.id: r for r in self.regions}

    def place(self, place_id: str) -> Place:
        try:
            return self.place_index[place_id]
        except KeyError:
            raise SceneError(f"unknown place id {place_id!r}") from None

    def object(self, object_id: str) -> SceneObject:
        try:
            return self.object_index[object_id]
        except KeyError:
            raise SceneError(f"unknown object id {object_id!r}") from None

    # --- geometry ------------------------------------------------------------------------
    @cached_property
    def place_tree(self) -> STRtree:
        """The STRtree of `polygons` (query results are positions in `places`)."""
        return STRtree(self.polygons)

    @cached_property
    def _object_tree(self) -> STRtree:
        return STRtree(_outlines(self.objects))

    @cached_property
    def max_disk_radius(self) -> float:
        """The largest radius of an object without a footprint (0 without one): how much farther
        than a footprint's a disk's grown polygon can reach beyond `outline_at`."""
        return max((o.radius for o in self.objects if o.footprint is None), default=0.0)

    @cached_property
    def mesh_tree(self) -> STRtree:
        return STRtree(list(self.mesh_obstacles))

    @cached_property
    def mesh_obstacle_count(self) -> int:
        """Connected mesh obstacles (the stored pieces are tiles of them)."""
        if not self.mesh_obstacles:
            return 0
        return len(shapely.get_parts(shapely.union_all(list(self.mesh_obstacles))))

    def places_intersecting(self, geom: BaseGeometry) -> list[Place]:
        """Places whose polygon intersects `geom` (boundary contact included)."""
        idx = self.place_tree.query(geom, predicate="intersects")
        return [self.places[i] for i in sorted(idx)]

    def places_near(self, geom: BaseGeometry, distance: float) -> list[Place]:
        idx = self.place_tree.query(geom, predicate="dwithin", distance=distance)
        return [self.places[i] for i in sorted(idx)]

    def places_at(self, x: float, y: float) -> list[Place]:
        """Places whose closed polygon covers the point."""
        idx = self.place_tree.query(Point(x, y), predicate="intersects")
        return [self.places[i] for i in sorted(idx)]

    def place_at(self, x: float, y: float) -> Place | None:
        """The place containing the point, preferring a traversable one and the interior."""
        pt = Point(x, y)
        cands = self.places_at(x, y)
        if not cands:
            return None
        cands.sort(key=lambda p: (not p.traversable, not p.polygon.contains(pt)))
        return cands[0]

    def objects_intersecting(self, geom: BaseGeometry, margin: float = 0.0) -> list[SceneObject]:
        """Objects whose footprint grown by `margin` intersects `geom`."""
        if not self.objects:
            return []
        idx = self._object_tree.query(geom, predicate="dwithin", distance=margin)
        return [self.objects[i] for i in sorted(idx)]

    @cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        if not self.places:
            return (0.0, 0.0, 0.0, 0.0)
        b = shapely.total_bounds(self.polygons)
        return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))

    @cached_property
    def traversable_union(self) -> BaseGeometry:
        return shapely.union_all([p.polygon for p in self.places if p.traversable])

    def traversable_area(self) -> float:
        return float(self.traversable_union.area)

    def counts(self) -> dict[str, float | int]:
        return {
            "places": len(self.places),
            "edges": len(self.edges),
            "objects": len(self.objects),
            "regions": len(self.regions),
            "components": self.components(),
            "area": round(self.traversable_area(), 3),
        }

    def with_mesh_obstacles(self, polygons: Iterable[Polygon]) -> SceneGraph:
        """The same scene with these fixed obstacles (replacing any it had)."""
        return replace(self, mesh_obstacles=tuple(polygons))


def replaced(old: Sequence[object], new: Sequence[object]) -> list[int]:
    """The positions where two sequences of the same length hold different objects (identity,
    compared in C: 70,000 places in a millisecond)."""
    same = np.fromiter(map(operator.is_, old, new), dtype=bool, count=len(old))
    return np.flatnonzero(~same).tolist()



def _outer_radius(radius: float) -> float:
    return radius / math.cos(math.pi / (4 * OUTLINE_QUAD_SEGS)) + 1e-9  # the polygon circumscribes the disk


def _outlines(objects: tuple[SceneObject, ...]) -> list[BaseGeometry]:
    """`outline_at()` of every object, the disks in one vectorised buffer (the same GEOS calls
    as one at a time, without a Python call per object)."""
    out: list[BaseGeometry | None] = [o.footprint_at() for o in objects]
    disks = [k for k, g in enumerate(out) if g is None]
    if disks:
        centres = shapely.points([objects[k].xy for k in disks])
        radii = np.array([_outer_radius(objects[k].radius) for k in disks])
        for k, g in zip(disks, shapely.buffer(centres, radii, quad_segs=OUTLINE_QUAD_SEGS).tolist()):
            out[k] = g
    return out  # type: ignore[return-value]


def _duplicates(ids: Iterable[str]) -> list[str]:
    seen: set[str] = set()
    dup: list[str] = []
    for i in ids:
        if i in seen:
            dup.append(i)
        seen.add(i)
    return dup


# What `with_objects` shares: derived from the places, edges, regions and mesh only.
_LAYOUT_CACHES = frozenset({"place_index", "place_position", "edge_ends", "polygons", "region_index", "adjacency", "place_graph",
                            "place_tree", "bounds", "traversable_union", "graph", "mesh_tree", "mesh_obstacle_count"})
# What depends on the places' traversable flags (`with_place_flags` builds them again).
# (`place_graph` is derived from this scene's: see `PlaceGraphViews.place_graph`.)
_FLAG_CACHES = frozenset({"place_index", "place_graph", "traversable_union", "graph"})


def _validate(scene: SceneGraph, base: SceneGraph | None = None, changed: Sequence[int] | None = None) -> None:
    """The scene model's checks; with `base` (whose edges, regions and place polygons `scene`
    shares), only those of the places at positions `changed` and of the objects `base` does
    not hold."""
    place_ids = scene.place_position
    others = [o.id for o in scene.objects] + [r.id for r in scene.regions]
    if len(place_ids) < len(scene.places) or len(set(others)) < len(others) or not place_ids.keys().isdisjoint(others):
        raise SceneError(f"duplicate id {_duplicates([p.id for p in scene.places] + others)[0]!r}")
    if base is None:
        _validate_places(scene, {r.id for r in scene.regions})
        _validate_edges(scene)
    elif changed:
        regions = {r.id for r in scene.regions}
        for k in changed:
            _check_place(scene.places[k], regions)
    checked = set() if base is None else set(map(id, base.objects))  # base is alive: its objects' ids are theirs
    for o in scene.objects:
        if id(o) not in checked:
            _validate_object(o, place_ids)


def _validate_object(o: SceneObject, place_ids: Mapping[str, int]) -> None:
    if not (o.radius >= 0 and math.isfinite(o.radius)):
        raise SceneError(f"object {o.id!r} has an invalid radius {o.radius!r}")
    if not all(math.isfinite(c) for c in o.position):
        raise SceneError(f"object {o.id!r} has a non-finite position")
    if o.place is not None and o.place not in place_ids:
        raise SceneError(f"object {o.id!r} names missing place {o.place!r}")
    _validate_extent(o)


def _validate_places(scene: SceneGraph, region_ids: set[str]) -> None:
    """The checks of `_check_place` on every place: GEOS's validity test on all polygons in one
    call (not one by one), then the named error of the first bad one."""
    places, polys = scene.places, scene.polygons
    ok = np.array([isinstance(g, Polygon) for g in polys.tolist()], dtype=bool)
    idx = np.flatnonzero(ok)
    ok[idx] = shapely.is_valid(polys[idx]) & ~shapely.is_empty(polys[idx])
    ok &= np.array([p.region is None or p.region in region_ids for p in places], dtype=bool)
    for k in np.flatnonzero(~ok).tolist():
        _check_place(places[k], region_ids)


def _check_place(p: Place, region_ids: set[str]) -> None:
    if not isinstance(p.polygon, Polygon) or p.polygon.is_empty:
        raise SceneError(f"place {p.id!r} has an empty or non-polygon footprint")
    if not p.polygon.is_valid:
        reason = shapely.is_valid_reason(p.polygon)
        raise SceneError(f"place {p.id!r} has an invalid polygon ({reason})")
    if p.region is not None and p.region not in region_ids:
        raise SceneError(f"place {p.id!r} names missing region {p.region!r}")


def _validate_edges(scene: SceneGraph) -> None:
    """The checks of `_check_edges` on all edges at once by their ends' positions (not edge by
    edge), then its named error when one of them fails."""
    edges, place_ids = scene.edges, scene.place_position
    if set(map(type, edges)) - {tuple} or set(map(len, edges)) - {2}:  # C maps: 180,000 edges
        _check_edges(edges, place_ids)
        return
    ends = scene.edge_ends
    keys = np.sort(ends.min(axis=1) * (len(place_ids) + 1) + ends.max(axis=1))
    if (ends < 0).any() or (ends[:, 0] == ends[:, 1]).any() or (keys[1:] == keys[:-1]).any():
        _check_edges(edges, place_ids)


def _edge_ends(edges: tuple[tuple[str, str], ...], place_ids: Mapping[str, int]) -> np.ndarray:
    """Each edge's two ends as positions in `places` (-1: no such place), one row per edge."""
    flat = map(place_ids.get, chain.from_iterable(edges), repeat(-1))
    return np.fromiter(flat, dtype=np.int64, count=2 * len(edges)).reshape(-1, 2)


def _check_edges(edges: tuple[tuple[str, str], ...], place_ids: Mapping[str, int]) -> None:
    seen_edges: set[tuple[str, str]] = set()
    for a, b in edges:
        for end in (a, b):
            if end not in place_ids:
                raise SceneError(f"edge {a!r}-{b!r} names missing place {end!r}")
        if a == b:
            raise SceneError(f"edge {a!r}-{b!r} is a self loop")
        key = (a, b) if a < b else (b, a)
        if key in seen_edges:
            raise SceneError(f"duplicate edge {a!r}-{b!r}")
        seen_edges.add(key)


def _validate_extent(o: SceneObject) -> None:
    if o.footprint is not None:
        if len(o.footprint) < 3 or not all(math.isfinite(c) for xy in o.footprint for c in xy):
            raise SceneError(f"object {o.id!r} footprint needs at least 3 finite vertices")
        poly = Polygon(o.footprint)
        if not poly.is_valid or poly.area <= 0:
            raise SceneError(f"object {o.id!r} has an invalid footprint ({shapely.is_valid_reason(poly)})")
    if o.z_range is not None:
        lo, hi = o.z_range
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise SceneError(f"object {o.id!r} z_range must be two finite numbers [zmin, zmax], zmin <= zmax")
