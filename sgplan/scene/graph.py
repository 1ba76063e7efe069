"""The place graph's views of a scene (`PlaceGraphViews`, a base of `SceneGraph`): neighbours by
id, the networkx graph, the integer place graph (`sgplan.scene.placegraph`, built once per
scene) and reachability by id over it (the searches themselves in `sgplan.scene.searches`)."""

from __future__ import annotations

import math
from collections.abc import Collection
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from sgplan.scene import searches
from sgplan.scene.placegraph import PlaceGraph

if TYPE_CHECKING:
    import networkx as nx

    from sgplan.scene.model import Place


class PlaceGraphViews:
    """What `SceneGraph` derives from its places and edges as a graph, each on first use."""

    places: tuple[Place, ...]
    edges: tuple[tuple[str, str], ...]
    place_position: dict[str, int]
    edge_ends: np.ndarray
    polygons: np.ndarray

    @cached_property
    def adjacency(self) -> dict[str, tuple[str, ...]]:
        """Each place's neighbours, in the order of `graph`'s adjacency: what breadth-first
        searches need, without importing networkx."""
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
    def place_graph(self) -> PlaceGraph:
        """The integer place graph, built once per scene (`sgplan.scene.placegraph`). A scene
        made of another by `with_objects` / `with_place_flags` (`_since`: that scene and the
        positions whose places differ) derives it from that one's, when that one was built:
        a door changed on kitti remakes a few adjacency lists, not 70,000."""
        since = self.__dict__.get("_since")
        base = since[0]() if since is not None else None
        if base is not None and "place_graph" in base.__dict__ and base.edges is self.edges:
            return base.place_graph.with_traversable([p.traversable for p in self.places], since[1])
        return PlaceGraph.of(self.place_position, self.edge_ends, [p.traversable for p in self.places], self.polygons)

    @property
    def traversable_mask(self) -> np.ndarray:
        """Per position in `places`, whether the place is traversable (read-only)."""
        return self.place_graph.traversable_mask

    def reachable(self, start: str, *, avoid: Collection[str] = frozenset(), until: Collection[str] | None = None) -> list[str]:
        """Places the robot can reach from `start` through traversable places not in `avoid`,
        in breadth-first order (the one place-graph reachability of sgplan). An untraversable
        start still leads to its traversable neighbours; an avoided start reaches nothing.
        `until`: stop as soon as every one of these places is reached."""
        if start in avoid:
            return []
        g = self.place_graph
        order = searches.breadth_first(g.walk, g.pos[start], g.banned(avoid), self._positions(until))
        names = self.places
        return [names[i].id for i in order or ()]

    def reach(self, start: str, *, avoid: Collection[str] | np.ndarray = frozenset(), until: Collection[str] | None = None,
              compiled: bool | None = None) -> np.ndarray:
        """`reachable` as a mask over `places` (True: reached); `avoid` may be such a mask too.
        `until` may stop the search early (the mask holds at least those of them it reaches).
        A large scene is searched by csgraph (`PlaceGraph.reach`; `compiled` forces either way)."""
        g = self.place_graph
        banned = avoid if isinstance(avoid, np.ndarray) else g.banned(avoid)
        return g.reach(g.pos[start], banned, self._positions(until), compiled)

    def _positions(self, ids: Collection[str] | None) -> list[int] | None:
        pos = self.place_position
        return None if ids is None else [pos[p] for p in ids if p in pos]

    def next_to(self, mask: np.ndarray) -> np.ndarray:
        """The traversable places one step from a place of `mask` (masks over `places`), in one
        array operation over the edges."""
        a, b = self.edge_ends.T
        trav, out = self.traversable_mask, np.zeros(len(self.places), dtype=bool)
        out[b[mask[a] & trav[b]]] = True
        out[a[mask[b] & trav[a]]] = True
        return out

    def components(self) -> int:
        """Connected components of the place graph (every place and edge, traversable or not):
        networkx's count, or csgraph's on a large scene, where building the networkx graph
        alone takes seconds."""
        if not self.places:
            return 0
        if searches.compiled(len(self.places)):
            return self.place_graph.components()
        import networkx as nx

        return nx.number_connected_components(self.graph)
