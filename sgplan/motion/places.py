"""Mid level: the place graph as the motion level reads it, and the shared borders between
adjacent places.

The integer graph itself (adjacency lists, centroids, compressed rows) is the scene's, built once
per scene (`sgplan.scene.placegraph`); its searches are in `sgplan.scene.searches`.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from sgplan.errors import SceneError
from sgplan.scene.model import SceneGraph
from sgplan.scene.placegraph import Edge, PlaceGraph, edge_key

XY = tuple[float, float]

class PlaceIndex:
    """The scene's integer place graph (`SceneGraph.place_graph`, built once per scene) for the
    motion level, plus a cache of shared borders."""

    def __init__(self, scene: SceneGraph) -> None:
        self.scene = scene
        self._borders: dict[Edge, BaseGeometry] = {}
        self._take(scene.place_graph)

    def _take(self, g: PlaceGraph) -> None:
        """Plain attributes, not properties: the searches read them in their inner loops."""
        self.graph = g
        self.ids: list[str] = g.ids
        self.pos: Mapping[str, int] = g.pos
        self.xy: list[XY] = g.xy
        self.xy_array: np.ndarray = g.xy_array
        self.traversable: list[bool] = g.traversable
        self.edges: np.ndarray = g.edges  # the traversable edges, lower index first
        self.adj: list[list[tuple[int, float]]] = g.adj

    def with_traversable(self, scene: SceneGraph) -> PlaceIndex:
        """This index for `scene`, whose places are this one's but for some traversable flags
        (`SceneGraph.with_place_flags`, whose place graph remakes the adjacency of those places
        and their neighbours: `PlaceGraph.with_traversable`); the borders cache is shared."""
        new = copy.copy(self)
        new.scene = scene
        new._take(scene.place_graph)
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

    def astar(self, sources: Mapping[int, float], targets: Mapping[int, float], goal_xy: XY, *,
              forbidden: Iterable[int] = (), blocked: frozenset[Edge] = frozenset()) -> list[int] | None:
        """Cheapest place sequence from any source (initial cost) to any target (final cost):
        `PlaceGraph.astar`."""
        return self.graph.astar(sources, targets, goal_xy, forbidden=forbidden, blocked=blocked)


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
