"""The integer place graph of one scene, built once and held by the scene (`SceneGraph.place_graph`).

Places are numbered by their position in `scene.places`. Two step sets come of the edges and the
places' traversable flags, each built on first use and kept:
- `adj`: the traversable graph, both ends traversable, each step weighted by the straight line
  between the centroids (`math.dist`, what the searches' straight-line bounds compute): what the
  drive estimates, the place A* and the piece graph search;
- `walk`: the steps of reachability, along any edge into a traversable place (an untraversable
  start still leads to its traversable neighbours), as lists and as compressed rows (`walk_rows`).
Integers because a search over a city of ~18,000 places is several times faster on lists than on
id strings. The searches over these steps are in `sgplan.scene.searches`.

A door closed or opened (a place's traversable flag flipped) remakes the adjacency of that place
and its neighbours only: `with_traversable`, the one place where a flag change reaches the graph.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TypeVar

import numpy as np
import shapely

from sgplan.scene import searches
from sgplan.scene.searches import Rows

XY = tuple[float, float]
Edge = tuple[int, int]  # (lower position, higher position)
T = TypeVar("T")


def edge_key(a: int, b: int) -> Edge:
    return (a, b) if a < b else (b, a)


@dataclass(frozen=True, eq=False)
class PlaceGraph:
    """The place graph by position: `pos` (id -> position), the edges' ends, the traversable
    flags (read-only arrays, the scene's own) and the polygons the centroids come from; each
    derived view is a cached property, shared with the graph a flag change derives."""

    pos: Mapping[str, int]
    ends: np.ndarray  # one row per scene edge: its two ends' positions
    traversable_mask: np.ndarray
    polygons: np.ndarray

    @classmethod
    def of(cls, pos: Mapping[str, int], ends: np.ndarray, traversable: Sequence[bool], polygons: np.ndarray) -> PlaceGraph:
        return cls(pos, ends, read_only(np.array(traversable, dtype=bool)), polygons)

    @property
    def size(self) -> int:
        return len(self.traversable_mask)

    @cached_property
    def ids(self) -> list[str]:
        return list(self.pos)  # the ids in place order (they are unique)

    @cached_property
    def xy_array(self) -> np.ndarray:
        """The centroids, one row per place (the GEOS call of Place.centroid, on all of them)."""
        return shapely.get_coordinates(shapely.centroid(self.polygons)).reshape(-1, 2)

    @cached_property
    def xy(self) -> list[XY]:
        return list(map(tuple, self.xy_array.tolist()))

    @cached_property
    def traversable(self) -> list[bool]:
        return self.traversable_mask.tolist()

    @cached_property
    def edges(self) -> np.ndarray:
        """The traversable edges as position pairs, lower position first, in edge order."""
        ends = self.ends
        return np.sort(ends[self.traversable_mask[ends].all(axis=1)], axis=1)

    @cached_property
    def adj(self) -> list[list[tuple[int, float]]]:
        """Per place, (traversable neighbour, centroid distance) in edge order; [] for an
        untraversable place. The pairs hold the scene's own ints (`pos`'s values: one int
        object per place, not one per pair)."""
        e = self.edges
        return neighbour_lists(e[:, 0].tolist(), e[:, 1].tolist(), self.xy, list(self.pos.values()))

    @cached_property
    def walk(self) -> list[list[int]]:
        """Per place, its traversable neighbours' positions: the steps of reachability."""
        owner, other = self._steps()
        return lists_by(owner, other.tolist(), self.size)

    @cached_property
    def walk_rows(self) -> Rows:
        """`walk` as compressed rows (the same order), for the compiled searches."""
        return Rows.of_steps(*self._steps(), self.size)

    def _steps(self) -> tuple[np.ndarray, np.ndarray]:
        """The steps of `walk` as (from, to) position arrays: i -> j and j -> i per edge, into
        traversable places only (not kept)."""
        ends = self.ends
        owner, other = ends.reshape(-1), ends[:, ::-1].reshape(-1)  # i -> j, then j -> i, per edge
        keep = self.traversable_mask[other]
        return owner[keep], other[keep]

    def neighbours(self, places: Sequence[int]) -> dict[int, list[int]]:
        """Each of `places`' neighbours along the scene's edges, traversable or not, in edge
        order (without building lists for all 70,000 places)."""
        ends = self.ends
        rows = np.flatnonzero(np.isin(ends, places, kind="table").any(axis=1)) if len(places) else np.zeros(0, dtype=np.int64)
        out: dict[int, list[int]] = {p: [] for p in places}
        for a, b in ends[rows].tolist():
            if a in out:
                out[a].append(b)
            if b in out:
                out[b].append(a)
        return out

    def with_traversable(self, traversable: Sequence[bool], changed: Sequence[int]) -> PlaceGraph:
        """This graph with other traversable flags, which differ from these at most at the
        positions `changed`: the centroids are shared, and the adjacency (if built) is this one's
        with the lists of the changed places and their neighbours made again, in a fresh build's
        order. Reachability's steps are built again on first use."""
        new = PlaceGraph.of(self.pos, self.ends, traversable, self.polygons)
        kept = ("ids", "xy_array", "xy") if changed else ("ids", "xy_array", "xy", "traversable", "edges", "adj", "walk", "walk_rows")
        new.__dict__.update({k: self.__dict__[k] for k in kept if k in self.__dict__})
        if changed and "adj" in self.__dict__:
            new.__dict__["adj"] = new._adj_after(self.adj, changed)
        return new

    def _adj_after(self, old: list[list[tuple[int, float]]], changed: Sequence[int]) -> list[list[tuple[int, float]]]:
        near = self.neighbours(list(changed))
        near = self.neighbours(sorted({k for f in changed for k in (f, *near[f])}))
        adj, xy, trav = list(old), self.xy, self.traversable
        for i, nbrs in near.items():
            adj[i] = [(j, math.dist(xy[min(i, j)], xy[max(i, j)])) for j in nbrs if trav[j]] if trav[i] else []
        return adj

    # --- the searches over it (sgplan.scene.searches) ---------------------------------------
    def banned(self, avoid: Collection[str]) -> np.ndarray:
        """A mask over the places: True at the ids of `avoid` (unknown ids are ignored)."""
        pos = self.pos
        out = np.zeros(self.size, dtype=bool)
        out[[pos[p] for p in avoid if p in pos]] = True
        return out

    def reach(self, start: int, banned: np.ndarray, until: Collection[int] | None = None, compiled: bool | None = None) -> np.ndarray:
        """Which places a search from position `start` reaches along `walk` without entering a
        banned place (a mask; a banned start reaches nothing). `until` may stop the search early
        (the mask holds at least those of them it reaches). A large scene is searched by csgraph
        whole (`compiled` forces either way); a Python search first, for near targets."""
        out = np.zeros(self.size, dtype=bool)
        if banned[start]:
            return out
        budget = searches.python_budget(self.size, compiled)
        python = budget is None or (budget > 0 and until is not None)
        order = searches.breadth_first(self.walk, start, banned, until, budget) if python else None
        if order is None:  # a large scene's whole search, or targets farther than the budget
            return searches.reached(self.walk_rows, start, banned.astype(bool, copy=False))
        out[order] = True
        return out

    def components(self) -> int:
        """Connected components over every place and edge, traversable or not, by csgraph."""
        ends = self.ends
        return searches.components(Rows.of_steps(ends[:, 0], ends[:, 1], self.size))

    def astar(self, sources: Mapping[int, float], targets: Mapping[int, float], goal_xy: XY, *,
              forbidden: Collection[int] = (), blocked: frozenset[Edge] = frozenset()) -> list[int] | None:
        """Cheapest place sequence along `adj` from any traversable source (initial cost) to any
        target (final cost), never entering a forbidden place or crossing a blocked edge. The
        heuristic is the straight distance to `goal_xy`: admissible while each target's final
        cost is at least that distance."""
        banned = set(forbidden)
        gx, gy = goal_xy
        xy, adj, trav = self.xy, self.adj, self.traversable

        def expand(u: int) -> list[tuple[int, float]]:
            return [(v, w) for v, w in adj[u] if v not in banned and not (blocked and edge_key(u, v) in blocked)]

        src = {s: c for s, c in sources.items() if s not in banned and trav[s]}
        return searches.astar(src, targets, lambda u: math.hypot(xy[u][0] - gx, xy[u][1] - gy), expand)

    def distances(self, seeds: Mapping[int, float], goal: Collection[int] | None = None,
                  settle: int | None = None) -> searches.Settled:
        """Dijkstra along `adj` from the seeds (initial costs): `searches.dijkstra`."""
        return searches.dijkstra(self.adj, list(seeds.items()), goal, settle)


def neighbour_lists(a: list[int], b: list[int], xy: list[XY], ints: Sequence[int] | None = None) -> list[list[tuple[int, float]]]:
    """Per place, (other end, centroid distance) of each pair (a[k], b[k]) it is in, in pair
    order, a's entry first; `math.dist`, what the searches' straight-line bounds compute.
    `ints`: the int object to put in the pairs for each place (one per place, not one per pair)."""
    d = list(map(math.dist, map(xy.__getitem__, a), map(xy.__getitem__, b)))
    owner = np.array([a, b], dtype=np.int64).T.reshape(-1)  # a, b, per pair
    if ints is not None:
        a, b = list(map(ints.__getitem__, a)), list(map(ints.__getitem__, b))
    return lists_by(owner, [x for pair in zip(zip(b, d), zip(a, d)) for x in pair], len(xy))


def lists_by(owner: np.ndarray, items: list[T], n: int) -> list[list[T]]:
    """For each of n owners, the items it owns (owner[k] owns items[k]), in their order, by one
    stable sort rather than an append per item."""
    order = np.argsort(owner, kind="stable")
    ends = np.cumsum(np.bincount(owner, minlength=n)).tolist()
    flat = list(map(items.__getitem__, order.tolist()))
    return [flat[s:e] for s, e in zip([0, *ends[:-1]], ends)]


def read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False  # shared by every index of the scene
    return a
