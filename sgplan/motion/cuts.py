"""The places cut by the obstacles of one motion query (`FreePieces`' geometry): each place's
free pieces, and the crossings between the pieces of two places that meet.

Obstacles (object disks, hazard disks, forbidden places) cut a place into connected free
pieces; two pieces of places that meet are linked where the free part of their shared border
has positive length or area. Everything that depends only on the scene and the robot is cached
across queries: the objects near a place, the pieces for one set of cuts and the links for two
such sets.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Self

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.motion.crossable import MIN_LENGTH
from sgplan.motion.places import PlaceIndex
from sgplan.space import FORBIDDEN_PAD, Obstacle, Robot, grow_all, scene_obstacles

XY = tuple[float, float]
TOUCH = 1e-7  # metres: a border point this close to a piece belongs to it (rounding of cuts)


@dataclass(frozen=True)
class Cuts:
    """What cuts the places in one query, built by `FreePieces.cuts`: which places each hazard
    and forbidden place meets, and whether object obstacles count (no: the bare place graph)."""

    hazards: tuple[Obstacle, ...] = ()
    forbidden: frozenset[str] = frozenset()
    carried: frozenset[str] = frozenset()
    objects: bool = True
    hazard_hits: Mapping[int, tuple[Obstacle, ...]] = field(default_factory=dict)
    forbidden_hits: Mapping[int, tuple[int, ...]] = field(default_factory=dict)

    def without_hazards(self) -> Cuts:
        """Objects put down (obstacles in `hazards` that are not hazards) stay."""
        return self._keeping(lambda h: not h.hazard)

    def without_objects(self) -> Cuts:
        """The bare place graph: no object obstacles, put down or not (the hazards stay)."""
        return replace(self._keeping(lambda h: h.hazard), objects=False)

    def _keeping(self, keep: Callable[[Obstacle], bool]) -> Cuts:
        hits = {i: kept for i, hs in self.hazard_hits.items() if (kept := tuple(h for h in hs if keep(h)))}
        return replace(self, hazards=tuple(h for h in self.hazards if keep(h)), hazard_hits=hits)


def _union(polys: list[BaseGeometry]) -> BaseGeometry | None:
    # Most places meet one obstacle: skip the union machinery for it.
    if len(polys) < 2:
        return polys[0] if polys else None
    return shapely.union_all(polys)


def _polygons(geom: BaseGeometry) -> tuple[Polygon, ...]:
    parts = getattr(geom, "geoms", [geom])
    return tuple(g for g in parts if g.geom_type == "Polygon" and g.area > 0)


def _crossings(geom: BaseGeometry) -> list[XY]:
    """One point on each free piece of a border that a robot centre can cross through."""
    out: list[XY] = []
    for g in getattr(geom, "geoms", [geom]):
        if g.geom_type in ("LineString", "LinearRing") and g.length > MIN_LENGTH:
            p = g.interpolate(0.5, normalized=True)
        elif g.geom_type == "Polygon" and g.area > 0:
            p = g.point_on_surface()
        elif g.geom_type.startswith("Multi") or g.geom_type == "GeometryCollection":
            out.extend(_crossings(g))
            continue
        else:
            continue
        out.append((p.x, p.y))
    return out


class CutPieces:
    """The free pieces of one scene's places and the links between them, under each query's
    cuts, with the caches shared by all queries."""

    def __init__(self, index: PlaceIndex, robot: Robot) -> None:
        self.index = index
        self.scene = index.scene
        self.robot = robot
        self._overlapping: dict[int, tuple[int, ...]] = {}
        obstacles = scene_obstacles(self.scene, robot)
        self._obstacle: dict[str, Obstacle] = {o.id: o for o in obstacles}
        self._objects = _obstacles_per_place(obstacles, self.scene.place_tree, len(self.scene.polygons))
        self._has_objects = [bool(obs) for obs in self._objects]
        self._pads: dict[int, BaseGeometry] = {}
        self._pieces: dict[tuple, tuple[Polygon, ...]] = {}
        self._links: dict[tuple, tuple[tuple[int, int, XY | None], ...]] = {}
        self._cut_geoms: dict[tuple, BaseGeometry | None] = {}

    # --- a later version of the scene (sgplan.motion.incremental) --------------------------
    def with_objects(self, index: PlaceIndex, obstacles: dict[str, Obstacle], per_place: Mapping[int, tuple[str, ...]]) -> Self:
        """A copy for `index`'s scene (the same places, other objects): its static obstacles
        `obstacles`, the ids meeting each place of `per_place` replaced, and what was cached of
        those places dropped; the rest (crossable neighbours, pads, the pieces and links of the
        other places) is shared."""
        new = copy.copy(self)
        new.index, new.scene = index, index.scene
        new._obstacle = obstacles
        new._objects, new._has_objects = list(self._objects), list(self._has_objects)
        for i, ids in per_place.items():
            new._objects[i], new._has_objects[i] = ids, bool(ids)
        new._pieces = {k: v for k, v in self._pieces.items() if k[0] not in per_place}
        new._cut_geoms = {k: v for k, v in self._cut_geoms.items() if k[0] not in per_place}
        new._links = {k: v for k, v in self._links.items() if k[0][0] not in per_place and k[1][0] not in per_place}
        new._overlapping, new._pads = dict(self._overlapping), dict(self._pads)
        return new

    def obstacle(self, oid: str) -> Obstacle | None:
        return self._obstacle.get(oid)

    def obstacles_at(self, i: int) -> tuple[str, ...]:
        """The ids of the static obstacles whose grown polygon meets place i, in obstacle order."""
        return self._objects[i]

    @property
    def obstacle_ids(self) -> Iterable[str]:
        return self._obstacle.keys()

    # --- what cuts a place ---------------------------------------------------------------
    def cuts(self, hazards: tuple[Obstacle, ...], forbidden: frozenset[str], carried: frozenset[str]) -> Cuts:
        pos = self.index.pos
        hz: dict[int, tuple[Obstacle, ...]] = {}
        for h in hazards:
            for p in self.scene.places_intersecting(h.polygon):
                hz[pos[p.id]] = hz.get(pos[p.id], ()) + (h,)
        fb: dict[int, tuple[int, ...]] = {}
        for j in sorted(pos[f] for f in forbidden if f in pos):
            for i in self._overlaps(j):
                fb[i] = fb.get(i, ()) + (j,)
        return Cuts(hazards, forbidden, carried, True, hz, fb)

    def static(self, obstacles: Iterable[Obstacle]) -> list[Obstacle]:
        """Each obstacle, as the scene's own copy when it is one of its static obstacles: that
        copy's grown polygon is built once per scene, not once per corridor."""
        return [s if (s := self._obstacle.get(o.id)) == o else o for o in obstacles]

    def _cut(self, i: int, cuts: Cuts) -> bool:
        return (cuts.objects and self._has_objects[i]) or i in cuts.hazard_hits or i in cuts.forbidden_hits

    def _key(self, i: int, cuts: Cuts) -> tuple:
        """What cuts place i: (place, static obstacle ids, hazards and objects put down, forbidden places)."""
        obs = self._objects[i] if cuts.objects else ()
        if cuts.carried:
            obs = tuple(o for o in obs if o not in cuts.carried)
        hz = cuts.hazard_hits.get(i, ())  # obstacles compare by shape and position
        return (i, obs, hz, cuts.forbidden_hits.get(i, ()))

    def _cut_geometry(self, key: tuple) -> BaseGeometry | None:
        got = self._cut_geoms.get(key, False)
        if got is False:
            _i, obs, hz, forb = key
            polys = [self._obstacle[o].polygon for o in obs] + [h.polygon for h in hz]
            polys += [self._pad(j) for j in forb]
            got = self._cut_geoms[key] = _union(polys)
        return got

    def _overlaps(self, j: int) -> tuple[int, ...]:
        """The other places that forbidden place j's padded polygon meets."""
        got = self._overlapping.get(j)
        if got is None:
            pos = self.index.pos
            got = self._overlapping[j] = tuple(pos[p.id] for p in self.scene.places_intersecting(self._pad(j)) if pos[p.id] != j)
        return got

    def _pad(self, j: int) -> BaseGeometry:
        got = self._pads.get(j)
        if got is None:
            got = self._pads[j] = self.scene.places[j].polygon.buffer(FORBIDDEN_PAD)
        return got

    # --- pieces and links ----------------------------------------------------------------
    def pieces(self, i: int, cuts: Cuts) -> tuple[Polygon, ...]:
        poly = self.scene.places[i].polygon
        if not self._cut(i, cuts):
            return (poly,)
        key = self._key(i, cuts)
        got = self._pieces.get(key)
        if got is None:
            cut = self._cut_geometry(key)
            got = self._keep_pieces(key, (poly,) if cut is None else _polygons(poly.difference(cut)))
        return got

    def _keep_pieces(self, key: tuple, got: tuple[Polygon, ...]) -> tuple[Polygon, ...]:
        for g in got:
            shapely.prepare(g)
        self._pieces[key] = got
        return got

    def _prefetch_pieces(self, places: Iterable[int], cuts: Cuts) -> None:
        """`pieces` of these places, the missing cut ones in one vectorised difference."""
        keys = {self._key(i, cuts): i for i in places if self._cut(i, cuts)}
        todo = [(key, i) for key, i in keys.items() if key not in self._pieces and self._cut_geometry(key) is not None]
        if not todo:
            return
        cut = np.empty(len(todo), dtype=object)
        cut[:] = [self._cut_geometry(key) for key, _i in todo]
        for (key, _i), g in zip(todo, shapely.difference(self.scene.polygons[[i for _k, i in todo]], cut).tolist()):
            self._keep_pieces(key, _polygons(g))

    def _edge_links(self, i: int, j: int, cuts: Cuts) -> tuple[tuple[int, int, XY | None], ...]:
        """(piece of i, piece of j, crossing point) for every free crossing of the border (i < j)."""
        ki, kj = self._key(i, cuts), self._key(j, cuts)
        got = self._links.get((ki, kj))
        if got is None:
            got = self._links[(ki, kj)] = self._compute_links(i, j, ki, kj, cuts)
        return got

    def _compute_links(self, i: int, j: int, ki: tuple, kj: tuple, cuts: Cuts) -> tuple[tuple[int, int, XY | None], ...]:
        cut = [g for g in (self._cut_geometry(ki), self._cut_geometry(kj)) if g is not None]
        free = self.index.border(i, j)
        if cut:
            free = free.difference(_union(cut))
        return _all_crossing_links([free], [(self.pieces(i, cuts), self.pieces(j, cuts))])[0]

    def _prefetch(self, pairs: Iterable[tuple[int, int]], cuts: Cuts) -> None:
        """`_edge_links` of these place pairs (i < j), the missing ones computed together: the
        same GEOS operations as `_compute_links`, in vectorised calls (a long kitti route crosses
        a thousand cut borders, where one call per border cost more than GEOS's own work)."""
        todo: dict[tuple, tuple[int, int]] = {}
        for i, j in pairs:
            todo.setdefault((self._key(i, cuts), self._key(j, cuts)), (i, j))
        todo = {key: ij for key, ij in todo.items() if key not in self._links}
        if not todo:
            return
        self._prefetch_pieces({p for ij in todo.values() for p in ij}, cuts)
        free = self._free_borders(list(todo), list(todo.values()))
        pieces = [(self.pieces(i, cuts), self.pieces(j, cuts)) for i, j in todo.values()]
        self._links.update(zip(todo, _all_crossing_links(free, pieces)))

    def _free_borders(self, keys: list[tuple], pairs: list[tuple[int, int]]) -> list[BaseGeometry]:
        """Each pair's border less both places' cuts (`_compute_links`' `free`), vectorised."""
        free = np.empty(len(pairs), dtype=object)
        free[:] = self.index.borders(pairs)
        cuts = [[g for g in (self._cut_geometry(ki), self._cut_geometry(kj)) if g is not None] for ki, kj in keys]
        one, two = ([k for k, c in enumerate(cuts) if len(c) == n] for n in (1, 2))
        cut = np.empty(len(pairs), dtype=object)
        cut[one] = [cuts[k][0] for k in one]
        if two:  # `_union` of two: their union_all, one row each
            rows = np.empty((len(two), 2), dtype=object)
            rows[:] = [cuts[k] for k in two]
            cut[two] = shapely.union_all(rows, axis=1)
        some = one + two
        free[some] = shapely.difference(free[some], cut[some])
        return free.tolist()


def _all_crossing_links(frees: list[BaseGeometry], pieces: list[tuple[tuple[Polygon, ...], tuple[Polygon, ...]]]
                        ) -> list[tuple[tuple[int, int, XY | None], ...]]:
    """(piece of i, piece of j, crossing point) for every crossing of each free border of places
    i and j, given their pieces: the points made and the pieces they touch (within TOUCH)
    tested in one vectorised call each, for all borders at once."""
    xys = [_crossings(f) for f in frees]
    flat = [xy for own in xys for xy in own]
    if not flat:
        return [() for _f in frees]
    tried = [(pi, pj) for (pi, pj), own in zip(pieces, xys) for _xy in own]  # per crossing point
    geoms = np.empty(sum(len(pi) + len(pj) for pi, pj in tried), dtype=object)
    geoms[:] = [g for pi, pj in tried for g in (*pi, *pj)]
    points = np.repeat(shapely.points(np.array(flat, dtype=float)), [len(pi) + len(pj) for pi, pj in tried])
    hit = iter(shapely.dwithin(geoms, points, TOUCH).tolist())  # the tests in the loop's order
    out = []
    for (pi, pj), own in zip(pieces, xys):
        links: list[tuple[int, int, XY | None]] = []
        for xy in own:
            a = [k for k in range(len(pi)) if next(hit)]
            b = [k for k in range(len(pj)) if next(hit)]
            links.extend((ka, kb, xy) for ka in a for kb in b)
        out.append(tuple(dict.fromkeys(links)))
    return out


def _obstacles_per_place(obstacles: list[Obstacle], tree: shapely.STRtree, n: int) -> list[tuple[str, ...]]:
    """The ids of the static obstacles whose grown polygon meets each of the n places (one
    query for all of them), in obstacle order."""
    out: list[tuple[str, ...]] = [() for _ in range(n)]
    if not obstacles:
        return out
    k, i = tree.query(grow_all(obstacles), predicate="intersects")
    for ob, place in sorted(zip(k.tolist(), i.tolist())):
        out[place] += (obstacles[ob].id,)
    return out


def touching(pieces: tuple[Polygon, ...], pt: Point) -> list[int]:
    return [k for k, g in enumerate(pieces) if shapely.dwithin(g, pt, TOUCH)]
