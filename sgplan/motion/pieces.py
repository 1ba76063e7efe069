"""Free pieces: the place graph refined by the obstacles of one motion query.

Obstacles (object disks, hazard disks, forbidden places) cut a place into connected free
pieces. Two pieces of places that meet (an edge of the scene or not) are linked where the free part of their shared border has
positive length or area. Start and goal are connected in the free space of the allowed places
exactly when their pieces are connected here (a chain of overlapping connected pieces is
connected, and any free trajectory crosses from piece to piece through such borders), so a
search over pieces cannot miss a trajectory that the places admit, nor be fooled by a cut
inside a place.

Everything that depends only on the scene and the robot is cached across queries: the objects
near a place, the pieces for one set of cuts and the links for two such sets. A border narrower
than the robot is no obstacle here: the places are where the robot's centre may be (execution
semantics), and only obstacles grown by the robot's radius close a crossing.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.motion.places import (LowerBounds, PlaceIndex, edge_key, exact_bounds, lower_bounds, neighbour_lists, scene_neighbours,
                                  search)
from sgplan.space import FORBIDDEN_PAD, Obstacle, Robot, grow_all, scene_obstacles
from sgplan.scene import searches
from sgplan.scene.searches import Rows

XY = tuple[float, float]
Node = tuple[int, int]  # (place index, piece number)
TOUCH = 1e-7  # metres: a border point this close to a piece belongs to it (rounding of cuts)
VERTEX_TRIES = 8  # vertices per polygon tried inside the other (_vertex_inside)
MIN_LENGTH = 1e-9  # a free border piece shorter than this (and without area) is no crossing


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


class FreePieces:
    """The piece graph of one scene and robot, with caches shared by all queries."""

    def __init__(self, index: PlaceIndex, robot: Robot, compiled: bool | None = None) -> None:
        self.index = index
        self._budget = searches.python_budget(len(index.ids), compiled)  # the place bounds by csgraph after it
        self.scene = index.scene
        self.robot = robot
        polys, tree = self.scene.polygons, self.scene.place_tree
        self._nbrs = _crossable(index, polys, tree)
        self._overlapping: dict[int, tuple[int, ...]] = {}
        obstacles = scene_obstacles(self.scene, robot)
        self._obstacle: dict[str, Obstacle] = {o.id: o for o in obstacles}
        self._objects = _obstacles_per_place(obstacles, tree, len(polys))
        self._has_objects = [bool(obs) for obs in self._objects]
        self._pads: dict[int, BaseGeometry] = {}
        self._pieces: dict[tuple, tuple[Polygon, ...]] = {}
        self._links: dict[tuple, tuple[tuple[int, int, XY | None], ...]] = {}
        self._cut_geoms: dict[tuple, BaseGeometry | None] = {}

    # --- a later version of the scene (sgplan.motion.incremental) --------------------------
    def with_objects(self, index: PlaceIndex, obstacles: dict[str, Obstacle], per_place: Mapping[int, tuple[str, ...]]) -> FreePieces:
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

    def with_traversable(self, index: PlaceIndex, flipped: Sequence[int]) -> FreePieces:
        """A copy for `index` (`PlaceIndex.with_traversable`): the crossable neighbours of the
        places `flipped`, of their scene neighbours and of the places their boxes meet made
        again (`_crossable`'s lists of those places alone); the pieces and links stay (they do
        not depend on the flags)."""
        new = copy.copy(self)
        new.index, new.scene = index, index.scene
        new.__dict__.pop("_rows", None)
        if not flipped:
            return new
        tree = self.scene.place_tree
        touched = {int(j) for j in tree.query(self.scene.polygons[list(flipped)])[1]}
        touched |= {j for nbrs in scene_neighbours(self.scene, list(flipped)).values() for j in nbrs} | set(flipped)
        new._nbrs = list(self._nbrs)
        for i, row in _crossable_of(index, self.scene.polygons, tree, sorted(touched)).items():
            new._nbrs[i] = row
        return new

    def obstacle(self, oid: str) -> Obstacle | None:
        return self._obstacle.get(oid)

    def obstacles_at(self, i: int) -> tuple[str, ...]:
        """The ids of the static obstacles whose grown polygon meets place i, in obstacle order."""
        return self._objects[i]

    @property
    def obstacle_ids(self) -> Iterable[str]:
        return self._obstacle.keys()

    @cached_property
    def _rows(self) -> Rows:
        """`neighbours` of every place as compressed rows, for `exact_bounds` (built on first use)."""
        return Rows.of_weighted(self._nbrs)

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

    def neighbours(self, i: int) -> Sequence[tuple[int, float]]:
        """Traversable places whose polygons meet place i's along a line or an area, edge or no
        edge: free space is the union of the places, so the robot may pass wherever they meet."""
        return self._nbrs[i]

    def links(self, u: Node, cuts: Cuts, banned: set[int]) -> Iterator[tuple[Node, float, XY | None]]:
        """(piece, cost, crossing point) for every piece that piece u is linked to."""
        i, k = u
        cut_i = self._cut(i, cuts)
        for j, w in self._nbrs[i]:
            if j in banned:
                continue
            if not cut_i and not self._cut(j, cuts):
                yield (j, 0), w, None  # two uncut places: the whole border is free
                continue
            lo = i < j
            for a, b, via in self._edge_links(min(i, j), max(i, j), cuts):
                mine, theirs = (a, b) if lo else (b, a)
                if mine == k:
                    yield (j, theirs), w, via

    def ends(self, xy: XY, places: Iterable[int], cuts: Cuts) -> dict[Node, float]:
        """The pieces that hold the point, with the cost of reaching their place's centroid."""
        pt = Point(xy)
        out: dict[Node, float] = {}
        for i in places:
            for k in _touching(self.pieces(i, cuts), pt):
                out[(i, k)] = math.dist(xy, self.index.xy[i])
        return out

    def every_piece(self, places: Iterable[int], cuts: Cuts, xy: XY) -> dict[Node, float]:
        """All pieces of the places (a pose anywhere in them), costed from `xy`."""
        return {(i, k): math.dist(xy, self.index.xy[i]) for i in places for k in range(len(self.pieces(i, cuts)))}

    def chain(
        self, sources: dict[Node, float], targets: dict[Node, float], goal: XY, cuts: Cuts,
        banned: set[int], excluded: frozenset[Node] = frozenset(),
    ) -> list[Node] | None:
        """Cheapest piece chain from a source to a target avoiding `excluded` pieces."""

        def expand(u: Node) -> Iterator[tuple[Node, float]]:
            for v, w, _via in self.links(u, cuts, banned):
                if v not in excluded:
                    yield v, w

        src = {n: c for n, c in sources.items() if n not in excluded}
        seeds: dict[int, float] = {}
        for (i, _k), c in targets.items():
            seeds[i] = min(c, seeds.get(i, math.inf))
        bound = self._bounds(seeds, banned, {i for i, _k in src})
        if not excluded and (walk := self._settled_chain(src, targets, seeds, bound, cuts, banned)) is not None:
            return walk
        return search(src, targets, self._estimate(bound, goal), expand)

    def _bounds(self, seeds: dict[int, float], banned: set[int], sources: set[int]) -> LowerBounds:
        """Lower bounds on the uncut place graph's distance to the seeds: exact everywhere on a
        large scene (csgraph) unless a Python A* settles the sources within the budget, else
        exact between the seeds and the sources (that A*)."""
        if self._budget != 0:
            near = lower_bounds(seeds, self._nbrs, self.index.xy_array, banned, sources, self._budget)
            if near is not None:
                return near
        return exact_bounds(seeds, self._rows, banned)

    def _estimate(self, bound: LowerBounds, goal: XY) -> Callable[[Node], float]:
        """A* heuristic: a lower bound on the cost to a target over the uncut places, exact on
        the places between the sources and the targets; cuts only remove links, so it never
        overestimates. It keeps the search on the best corridor, where the straight distance let
        it sweep every place of the box between a city's start and goal, cutting each."""
        xy = self.index.xy
        gx, gy = goal
        # The straight distance to the goal is a lower bound too; the larger of two is tighter.
        return lambda u: max(bound(u[0]), math.hypot(xy[u[0]][0] - gx, xy[u[0]][1] - gy))

    def _settled_chain(self, sources: dict[Node, float], targets: dict[Node, float], seeds: dict[int, float],
                       bound: LowerBounds, cuts: Cuts, banned: set[int]) -> list[Node] | None:
        """The bounds' own shortest place path from the best source, when it can be followed
        piece by piece (from the pieces reached in one place, links reach some piece of the next,
        and one of the last place's is a target): no piece chain is cheaper (cuts only remove
        links), so the piece search (a Python A* over the 24,000 places of a long kitti route)
        is not needed. A barrel inside a cell splits it in two: both pieces are followed."""
        if not sources:
            return None
        start, _c = min(sources.items(), key=lambda nc: nc[1] + bound(nc[0][0]))
        walk = bound.path(start[0])
        if walk is None:
            return None
        cut = [self._cut(p, cuts) for p in walk]
        self._prefetch([edge_key(walk[k - 1], walk[k]) for k in range(1, len(walk)) if cut[k] or cut[k - 1]], cuts)
        chain: list[Node] = [start, *((p, 0) for p in walk[1:])]  # an uncut place has one piece
        last, wanted = len(walk) - 1, seeds[walk[-1]]
        at_end = lambda n: targets.get(n) == wanted  # noqa: E731  (a target as cheap as its place's seed)
        for a, b in _runs(cut):  # the pieces of each run of cut places, and of the places around it
            e = min(b + 1, last)
            if not self._through(chain, walk, (max(a - 1, 0), e), cuts, at_end if e == last else _anything):
                return None
        return chain if at_end(chain[-1]) else None

    def _through(self, chain: list[Node], walk: list[int], span: tuple[int, int], cuts: Cuts, keep: Callable[[Node], bool]) -> bool:
        """Follow the walk from piece chain[s] to place walk[e] piece by piece (the pieces reached
        in one place, linked to some of the next), take the first piece reached in the last that
        `keep` accepts, and put the pieces that lead to it into chain[s + 1 .. e]; False when the
        links break off."""
        s, e = span
        reached: list[dict[Node, Node | None]] = [{chain[s]: None}]  # per place: piece -> its parent
        for k in range(s + 1, e + 1):
            reached.append({v: u for u in reached[-1] for v in self._linked(u, walk[k], cuts)})
            if not reached[-1]:
                return False
        node = next((n for n in reached[-1] if keep(n)), None)
        if node is None:
            return False
        for k in range(e, s, -1):
            chain[k] = node
            node = reached[k - s][node]  # type: ignore[assignment]
        return True

    def _linked(self, u: Node, j: int, cuts: Cuts) -> list[Node]:
        """The pieces of place j (a neighbour of u's place) that piece u is linked to, in the
        order `links` yields them; only this border's links are computed."""
        i, k = u
        if not self._cut(i, cuts) and not self._cut(j, cuts):
            return [(j, 0)]
        links = self._edge_links(min(i, j), max(i, j), cuts)
        return [(j, b) for a, b, _via in links if a == k] if i < j else [(j, a) for a, b, _via in links if b == k]

    def uncut(self, i: int, j: int, cuts: Cuts) -> bool:
        """Whether nothing cuts places i and j: their whole border is free."""
        return not self._cut(i, cuts) and not self._cut(j, cuts)

    def via(self, u: Node, v: Node, cuts: Cuts) -> XY | None:
        """The crossing point from piece u to piece v (None: any point of the uncut border)."""
        i, j = u[0], v[0]
        if not self._cut(i, cuts) and not self._cut(j, cuts):
            return None
        for a, b, xy in self._edge_links(min(i, j), max(i, j), cuts):
            if (a, b) == ((u[1], v[1]) if i < j else (v[1], u[1])):
                return xy
        return None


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


def _anything(_node: Node) -> bool:
    return True


def _runs(flags: list[bool]) -> list[tuple[int, int]]:
    """The maximal runs [a, b] of consecutive true flags."""
    step = np.diff(np.concatenate(([0], np.asarray(flags, dtype=np.int8), [0])))
    return list(zip(np.flatnonzero(step == 1).tolist(), (np.flatnonzero(step == -1) - 1).tolist()))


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


def _crossable(index: PlaceIndex, polys: np.ndarray, tree: shapely.STRtree | None = None) -> list[list[tuple[int, float]]]:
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
    # The index's own lists where nothing is added: a tuple per place cost 11 MB on kitti 160.
    if not len(a):
        return index.adj
    ok = _meeting(polys, a, b)
    more = neighbour_lists(a[ok].tolist(), b[ok].tolist(), index.xy)  # after the scene edges'
    return [e + m if m else e for e, m in zip(index.adj, more)]


def _crossable_of(index: PlaceIndex, polys: np.ndarray, tree: shapely.STRtree, qs: list[int]) -> dict[int, list[tuple[int, float]]]:
    """`_crossable`'s lists of the places `qs` alone, in its order: a place's scene edges, then
    the places below it it meets (ascending), then those above it in the tree's order (which
    is the order the whole query gives each place's hits)."""
    k, other = tree.query(polys[qs])
    q = np.asarray(qs, dtype=np.int64)[k]
    lo, hi = np.minimum(q, other), np.maximum(q, other)
    trav = np.asarray(index.traversable, dtype=bool)
    bl, bh = shapely.bounds(polys[lo]), shapely.bounds(polys[hi])
    extent = np.minimum(bl[:, 2:], bh[:, 2:]) - np.maximum(bl[:, :2], bh[:, :2])
    pick = (lo < hi) & trav[lo] & trav[hi] & (extent.max(axis=1) > MIN_LENGTH)
    near = scene_neighbours(index.scene, qs)  # a pick of two traversable places along an edge is an index edge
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
    """`_meeting` by GEOS predicates on prepared polygons (prepared only meanwhile: 40 MiB on
    uhumans2)."""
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
    point: it settles 9 in 10 of uhumans2's overlapping pairs, a prepared point test each where
    relate_pattern took 30 microseconds a pair."""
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


def _touching(pieces: tuple[Polygon, ...], pt: Point) -> list[int]:
    return [k for k, g in enumerate(pieces) if shapely.dwithin(g, pt, TOUCH)]
