"""Mid level: A* over the place graph, and the shared borders between adjacent places.

The networkx graph of the scene is convenient but slow for repeated queries on a city map
(~18k places), so a PlaceIndex holds plain integer adjacency lists and centroid tuples, built
once and kept by whoever plans many queries (the MotionPlanner).
"""

from __future__ import annotations

import copy
import heapq
import math
from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from collections.abc import Set as AbstractSet
from typing import TypeVar

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.errors import SceneError
from sgplan.scene import searches
from sgplan.scene.graph import lists_by
from sgplan.scene.model import SceneGraph
from sgplan.scene.searches import Rows

XY = tuple[float, float]
Edge = tuple[int, int]  # (lower index, higher index)


def edge_key(a: int, b: int) -> Edge:
    return (a, b) if a < b else (b, a)


def neighbour_lists(a: list[int], b: list[int], xy: list[XY], ints: Sequence[int] | None = None) -> list[list[tuple[int, float]]]:
    """Per place, (other end, centroid distance) of each pair (a[k], b[k]) it is in, in pair
    order, a's entry first; `math.dist`, what the searches' straight-line bounds compute.
    `ints`: the int object to put in the pairs for each place (one per place, not one per pair:
    10 MB less on kitti 160's 360,000 pairs)."""
    d = list(map(math.dist, map(xy.__getitem__, a), map(xy.__getitem__, b)))
    owner = np.array([a, b], dtype=np.int64).T.reshape(-1)  # a, b, per pair
    if ints is not None:
        a, b = list(map(ints.__getitem__, a)), list(map(ints.__getitem__, b))
    return lists_by(owner, [x for pair in zip(zip(b, d), zip(a, d)) for x in pair], len(xy))


class PlaceIndex:
    """Integer view of the traversable place graph plus a cache of shared borders."""

    def __init__(self, scene: SceneGraph) -> None:
        self.scene = scene
        self.ids: list[str] = list(scene.place_position)  # the ids in place order (they are unique)
        self.pos: dict[str, int] = scene.place_position
        # Place.centroid one polygon at a time costs 46 ms on the city; the same GEOS call on all.
        cs = shapely.get_coordinates(shapely.centroid(scene.polygons))
        self.xy: list[XY] = list(map(tuple, cs.tolist()))
        self.xy_array: np.ndarray = cs.reshape(-1, 2)  # the same centroids, for array operations
        self.traversable: list[bool] = [p.traversable for p in scene.places]
        ends = scene.edge_ends
        trav = np.asarray(self.traversable, dtype=bool)
        # The traversable edges as index pairs, lower index first (one row per scene edge).
        self.edges: np.ndarray = np.sort(ends[trav[ends].all(axis=1)], axis=1)
        self.adj: list[list[tuple[int, float]]] = neighbour_lists(self.edges[:, 0].tolist(), self.edges[:, 1].tolist(), self.xy,
                                                                  list(self.pos.values()))  # the scene's ints
        self._borders: dict[Edge, BaseGeometry] = {}

    def with_traversable(self, scene: SceneGraph, flipped: Sequence[int]) -> PlaceIndex:
        """This index for `scene`, whose places are this one's but for the traversable flag of
        the places `flipped` (`SceneGraph.with_place_flags`): the traversable edges and the
        adjacency lists of those places and their neighbours made again, in a fresh build's order."""
        new = copy.copy(self)
        new.scene = scene
        if not flipped:
            return new
        new.traversable = [p.traversable for p in scene.places]
        trav = np.asarray(new.traversable, dtype=bool)
        ends = scene.edge_ends
        new.edges = np.sort(ends[trav[ends].all(axis=1)], axis=1)
        new.adj = list(self.adj)
        near = scene_neighbours(scene, list(flipped))
        near = scene_neighbours(scene, sorted({k for f in flipped for k in (f, *near[f])}))
        xy = self.xy
        for i, nbrs in near.items():
            new.adj[i] = [(j, math.dist(xy[min(i, j)], xy[max(i, j)])) for j in nbrs if trav[j]] if trav[i] else []
        return new

    def index(self, place_id: str) -> int:
        try:
            return self.pos[place_id]
        except KeyError:
            raise SceneError(f"unknown place id {place_id!r}") from None

    def border(self, i: int, j: int) -> BaseGeometry:
        """Where places i and j meet: a line for tiling places, an area for overlapping ones."""
        k = edge_key(i, j)
        g = self._borders.get(k)
        if g is None:
            pi, pj = self.scene.places[i].polygon, self.scene.places[j].polygon
            g = shapely.intersection(pi, pj)
            self._borders[k] = g
        return g

    def borders(self, pairs: Sequence[tuple[int, int]]) -> list[BaseGeometry]:
        """`border` of each pair, the missing ones in one vectorised GEOS call (a long route
        crosses tens of thousands of borders: one call each cost more than the overlays)."""
        keys = [edge_key(i, j) for i, j in pairs]
        missing = [k for k in dict.fromkeys(keys) if k not in self._borders]
        if missing:
            places = self.scene.places
            a = np.array([places[i].polygon for i, _j in missing], dtype=object)
            b = np.array([places[j].polygon for _i, j in missing], dtype=object)
            self._borders.update(zip(missing, shapely.intersection(a, b).tolist()))
        return [self._borders[k] for k in keys]

    def astar(
        self,
        sources: Mapping[int, float],
        targets: Mapping[int, float],
        goal_xy: XY,
        *,
        forbidden: Iterable[int] = (),
        blocked: frozenset[Edge] = frozenset(),
    ) -> list[int] | None:
        """Cheapest place sequence from any source (initial cost) to any target (final cost).

        The heuristic is the straight distance from a place's centroid to `goal_xy`; it is
        admissible as long as each target's final cost is at least that distance.
        """
        banned = set(forbidden)
        gx, gy = goal_xy
        xy, adj, trav = self.xy, self.adj, self.traversable

        def expand(u: int) -> Iterator[tuple[int, float]]:
            for v, w in adj[u]:
                if v not in banned and not (blocked and edge_key(u, v) in blocked):
                    yield v, w

        src = {s: c for s, c in sources.items() if s not in banned and trav[s]}
        return search(src, targets, lambda u: math.hypot(xy[u][0] - gx, xy[u][1] - gy), expand)


def scene_neighbours(scene: SceneGraph, places: list[int]) -> dict[int, list[int]]:
    """Each place's neighbours along the scene's edges, in edge order (`SceneGraph.adjacency`'s
    order, without building it for all 70,000 places), by position."""
    ends = scene.edge_ends
    rows = np.flatnonzero(np.isin(ends, places, kind="table").any(axis=1)) if places else np.zeros(0, dtype=np.int64)
    out: dict[int, list[int]] = {p: [] for p in places}
    for a, b in ends[rows].tolist():
        if a in out:
            out[a].append(b)
        if b in out:
            out[b].append(a)
    return out


N = TypeVar("N", bound=Hashable)


def search(
    sources: Mapping[N, float],
    targets: Mapping[N, float],
    h: Callable[[N], float],
    expand: Callable[[N], Iterable[tuple[N, float]]],
) -> list[N] | None:
    """A* from any source (initial cost) to any target (final cost) over a lazily expanded graph.

    A target is only returned once no open node could still lead to a cheaper finish, so the
    result is optimal when `h` never overestimates the cost to finish.
    """
    best: dict[N, float] = {}
    parent: dict[N, N | None] = {}
    heap: list[tuple[float, float, int, N | None, N | None]] = []
    tie = 0  # nodes need not be comparable: an insertion counter breaks the last ties
    for s, c in sources.items():
        if c < best.get(s, math.inf):
            best[s], parent[s] = c, None
            heapq.heappush(heap, (c + h(s), -c, tie, s, None))
            tie += 1
    done: set[N] = set()
    finish = math.inf
    while heap:
        _f, neg_g, _t, u, last = heapq.heappop(heap)
        g = -neg_g
        if u is None:  # the virtual goal: every cheaper alternative has been expanded
            return _unwind(parent, last)
        if u in done or g > best.get(u, math.inf):
            continue
        done.add(u)
        if u in targets and g + targets[u] < finish:
            finish = g + targets[u]
            heapq.heappush(heap, (finish, -finish, tie, None, u))
            tie += 1
        for v, w in expand(u):
            nv = g + w
            if v not in done and nv < best.get(v, math.inf):
                best[v], parent[v] = nv, u
                heapq.heappush(heap, (nv + h(v), -nv, tie, v, None))
                tie += 1
    return None


class LowerBounds:
    """`lower_bounds`' answer: called with a node, its bound; `path` from a settled node."""

    def __init__(self, bound: Callable[[int], float], parent: Callable[[int], int | None], settled: Callable[[int], bool]) -> None:
        self._bound, self._parent, self._settled = bound, parent, settled

    def __call__(self, v: int) -> float:
        return self._bound(v)

    def path(self, v: int) -> list[int] | None:
        """A shortest path from settled node v to a seed (None if v was not settled)."""
        if not self._settled(v):
            return None
        out = [v]
        while (up := self._parent(out[-1])) is not None:
            out.append(up)
        return out


def lower_bounds(
    seeds: Mapping[int, float],
    nbrs: Sequence[Iterable[tuple[int, float]]],
    xy: Sequence[XY] | np.ndarray,
    banned: AbstractSet[int],
    sources: Iterable[int],
    budget: int | None = None,
) -> LowerBounds | None:
    """Lower bounds on each node's distance to the seeds (initial costs) in an undirected graph
    whose edges are at least as long as the straight line between their nodes' `xy`.

    A* from the seeds toward the sources, stopped once every source is settled: exact on the
    nodes it settled (those between the seeds and the sources); for any other node v,
    `F - e(v)`, where F is the smallest open estimate and e(v) the straight distance to the
    nearest source. Consistent, so an A* towards the seeds that uses it stays optimal.
    None when `budget` nodes were settled before the sources were."""
    todo = set(sources) - set(banned)
    e = _nearest(xy, [tuple(xy[s]) for s in todo])
    dist: dict[int, float] = {}
    heap = [(c + e[s], c, s) for s, c in seeds.items() if s not in banned]
    heapq.heapify(heap)
    pop, push = heapq.heappop, heapq.heappush
    # pushed distances (overlapping places have ~50 neighbours each), seeds at their own cost
    best: dict[int, float] = {s: c for _f, c, s in heap}
    parent: dict[int, int] = {}  # a seed has none unless another seed reaches it cheaper
    while heap and todo:
        _f, d, u = pop(heap)
        if u in dist:
            continue
        if len(dist) == budget:
            return None
        dist[u] = d
        todo.discard(u)
        for v, w in nbrs[u]:
            if v not in dist and v not in banned and d + w < best.get(v, math.inf):
                best[v] = d + w
                parent[v] = u
                push(heap, (d + w + e[v], d + w, v))
    if todo or not heap:  # the sources are cut off from the seeds: so is every unsettled node
        return LowerBounds(lambda v: dist.get(v, math.inf), parent.get, dist.__contains__)
    open_f = heap[0][0]
    return LowerBounds(lambda v: dist[v] if v in dist else open_f - e[v], parent.get, dist.__contains__)


def exact_bounds(seeds: Mapping[int, float], rows: Rows, banned: AbstractSet[int]) -> LowerBounds:
    """`lower_bounds` by csgraph (`sgplan.scene.searches`), for large scenes: each node's exact
    distance to the seeds without entering a banned node (inf: cut off, and at the banned nodes,
    which the searches never enter), from one whole Dijkstra (16 ms on kitti 160 where the
    Python A* took 0.2-0.4 s); exact is the tightest consistent bound, and every node is settled."""
    mask = np.zeros(rows.size, dtype=bool)
    mask[list(banned)] = True
    dist, pred = searches.distances(rows, seeds, mask)
    # Read node by node (`item`: Python numbers); whole lists would be 11 MB more on kitti 160.
    return LowerBounds(dist.item, lambda v: None if (u := pred.item(v)) < 0 else u, lambda v: dist.item(v) < math.inf)


def _nearest(xy: Sequence[XY] | np.ndarray, points: list[XY]) -> list[float]:
    """Straight distance from each node's `xy` to the nearest of `points` (0 without points),
    for all nodes in one array operation: a long kitti route's bounds push 136,000 nodes, and
    a Python call per push cost more than the search's own work."""
    arr = np.asarray(xy, dtype=float).reshape(-1, 2)
    if not points:
        return [0.0] * len(arr)
    d = np.full(len(arr), np.inf)
    for px, py in points:
        d = np.minimum(d, np.hypot(arr[:, 0] - px, arr[:, 1] - py))
    return d.tolist()


def _unwind(parent: Mapping[N, N | None], last: N) -> list[N]:
    out = [last]
    while (up := parent[out[-1]]) is not None:
        out.append(up)
    out.reverse()
    return out


def place_path(
    scene: SceneGraph,
    start_place: str,
    goal_place: str,
    *,
    forbidden: frozenset[str] = frozenset(),
    blocked_edges: frozenset[tuple[str, str]] | frozenset[frozenset[str]] = frozenset(),
    index: PlaceIndex | None = None,
) -> list[str] | None:
    """A* over traversable, non-forbidden places; None when no place path exists.

    `blocked_edges` holds place-id pairs (either order) that must not be crossed. Pass a
    PlaceIndex kept from earlier calls to avoid rebuilding it for every query.
    """
    idx = index if index is not None else PlaceIndex(scene)
    s, t = idx.index(start_place), idx.index(goal_place)
    banned = [idx.pos[p] for p in forbidden if p in idx.pos]
    blocked = frozenset(edge_key(idx.index(a), idx.index(b)) for a, b in (tuple(e) for e in blocked_edges))
    found = idx.astar({s: 0.0}, {t: 0.0}, idx.xy[t], forbidden=banned, blocked=blocked)
    return None if found is None else [idx.ids[i] for i in found]
