"""The place graph's views of a scene (`PlaceGraphViews`, a base of `SceneGraph`): neighbours,
the networkx graph, the integer steps and compressed rows, and the reachability searches over
them (the Python ones here, the compiled ones in `sgplan.scene.searches`)."""

from __future__ import annotations

import math
from collections.abc import Collection
from functools import cached_property
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from sgplan.scene import searches
from sgplan.scene.searches import Rows

if TYPE_CHECKING:
    import networkx as nx

    from sgplan.scene.model import Place

T = TypeVar("T")


class PlaceGraphViews:
    """What `SceneGraph` derives from its places and edges as a graph, each on first use."""

    places: tuple[Place, ...]
    edges: tuple[tuple[str, str], ...]
    place_position: dict[str, int]
    edge_ends: np.ndarray

    @cached_property
    def adjacency(self) -> dict[str, tuple[str, ...]]:
        """Each place's neighbours, in the order of `graph`'s adjacency: what breadth-first
        searches need, without importing networkx (a tenth of a second of `sgplan solve`)."""
        adj: dict[str, dict[str, None]] = {p.id: {} for p in self.places}
        for a, b in self.edges:
            adj[a][b] = None
            adj[b][a] = None
        return {p: tuple(nbs) for p, nbs in adj.items()}

    @cached_property
    def graph(self) -> nx.Graph:
        """Frozen networkx graph of places; edge weight = distance between centroids. Built
        (and networkx imported) on first use, by the commands that run graph algorithms."""
        import networkx as nx

        g = nx.Graph()
        for p in self.places:
            g.add_node(p.id, pos=p.centroid, traversable=p.traversable)
        for a, b in self.edges:
            (xa, ya), (xb, yb) = g.nodes[a]["pos"], g.nodes[b]["pos"]
            g.add_edge(a, b, weight=math.hypot(xa - xb, ya - yb))
        return nx.freeze(g)

    def neighbors(self, place_id: str) -> list[str]:
        return list(self.adjacency[place_id])

    @cached_property
    def _walkable(self) -> tuple[dict[str, int], list[list[int]]]:
        """Each place's position in `places`, and per position its traversable neighbours'
        positions: the steps `reachable` may take, as integers because a breadth-first search
        over a city of ~18,000 places is several times faster on lists than on id strings."""
        owner, other = self._steps()
        return self.place_position, lists_by(owner, other.tolist(), len(self.places))

    @cached_property
    def traversable_mask(self) -> np.ndarray:
        """Per position in `places`, whether the place is traversable (read-only)."""
        return read_only(np.array([p.traversable for p in self.places], dtype=bool))

    def _steps(self) -> tuple[np.ndarray, np.ndarray]:
        """The steps of `reachable` as (from, to) position arrays: i -> j and j -> i per edge,
        into traversable places only (not kept: 6 MB on kitti 160)."""
        ends = self.edge_ends
        owner, other = ends.reshape(-1), ends[:, ::-1].reshape(-1)  # i -> j, then j -> i, per edge
        keep = self.traversable_mask[other]
        return owner[keep], other[keep]

    @cached_property
    def _walk_rows(self) -> Rows:
        """`_walkable`'s lists as compressed rows (the same order), for the compiled searches."""
        return Rows.of_steps(*self._steps(), len(self.places))

    def reachable(self, start: str, *, avoid: Collection[str] = frozenset(), until: Collection[str] | None = None) -> list[str]:
        """Places the robot can reach from `start` through traversable places not in `avoid`,
        in breadth-first order (the one place-graph reachability of sgplan). An untraversable
        start still leads to its traversable neighbours; an avoided start reaches nothing.
        `until`: stop as soon as every one of these places is reached."""
        if start in avoid:
            return []
        names = self.places
        return [names[i].id for i in self._search(self.place_position[start], self._banned(avoid), until)]

    def reach(self, start: str, *, avoid: Collection[str] | np.ndarray = frozenset(), until: Collection[str] | None = None,
              compiled: bool | None = None) -> np.ndarray:
        """`reachable` as a mask over `places` (True: reached); `avoid` may be such a mask too.
        `until` may stop the search early (the mask holds at least those of them it reaches).
        A large scene is searched by csgraph whole (`sgplan.scene.searches`; `compiled` forces
        either way), a few milliseconds where the Python search took a quarter of a second."""
        banned = avoid if isinstance(avoid, np.ndarray) else self._banned(avoid)
        start_pos = self.place_position[start]
        out = np.zeros(len(self.places), dtype=bool)
        if banned[start_pos]:
            return out
        budget = searches.python_budget(len(self.places), compiled)
        # Python's search: a small scene's only one; a large one's first try, for near targets
        python = budget is None or (budget > 0 and until is not None)
        order = self._search(start_pos, banned, until, budget) if python else None
        if order is None:  # a large scene's whole search, or targets farther than the budget
            return searches.reached(self._walk_rows, start_pos, banned.astype(bool, copy=False))
        out[order] = True
        return out

    def next_to(self, mask: np.ndarray) -> np.ndarray:
        """The traversable places one step from a place of `mask` (masks over `places`), in one
        array operation over the edges."""
        a, b = self.edge_ends.T
        trav, out = self.traversable_mask, np.zeros(len(self.places), dtype=bool)
        out[b[mask[a] & trav[b]]] = True
        out[a[mask[b] & trav[a]]] = True
        return out

    def _banned(self, avoid: Collection[str]) -> np.ndarray:
        pos = self.place_position
        banned = np.zeros(len(self.places), dtype=bool)
        banned[[pos[p] for p in avoid if p in pos]] = True
        return banned

    def _search(self, start: int, banned: np.ndarray, until: Collection[str] | None, budget: int | None = None) -> list[int] | None:
        """The breadth-first order from position `start` (not banned) over `_walkable`; None
        when `budget` places were expanded with some of `until` still unreached."""
        pos, walk = self._walkable
        seen = bytearray(banned.astype(np.uint8).tobytes())
        order = [start]
        seen[start] = 1
        todo = {pos[p] for p in until if p in pos and not seen[pos[p]]} if until is not None else None
        k = 0
        while k < len(order) and (todo is None or todo):
            if k == budget:
                return None
            for nb in walk[order[k]]:
                if not seen[nb]:
                    seen[nb] = 1
                    order.append(nb)
                    if todo is not None:
                        todo.discard(nb)
            k += 1
        return order

    def components(self) -> int:
        """Connected components of the place graph (every place and edge, traversable or not):
        networkx's count, or csgraph's on a large scene, where building the networkx graph
        alone takes seconds."""
        if not self.places:
            return 0
        if searches.compiled(len(self.places)):
            ends = self.edge_ends
            return searches.components(Rows.of_steps(ends[:, 0], ends[:, 1], len(self.places)))
        import networkx as nx

        return nx.number_connected_components(self.graph)


def lists_by(owner: np.ndarray, items: list[T], n: int) -> list[list[T]]:
    """For each of n owners, the items it owns (owner[k] owns items[k]), in their order: the
    adjacency lists of 180,000 places built edge by edge in Python cost half a second."""
    order = np.argsort(owner, kind="stable")
    ends = np.cumsum(np.bincount(owner, minlength=n)).tolist()
    flat = list(map(items.__getitem__, order.tolist()))
    return [flat[s:e] for s, e in zip([0, *ends[:-1]], ends)]


def read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False  # shared by every index of the scene
    return a
