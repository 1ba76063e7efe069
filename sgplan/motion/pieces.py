"""Free pieces: the place graph refined by the obstacles of one motion query.

Obstacles (object disks, hazard disks, forbidden places) cut a place into connected free
pieces (`sgplan.motion.cuts`). Two pieces of places that meet (an edge of the scene or not) are linked where the free part of their shared border has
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
from collections.abc import Callable, Iterable, Iterator, Sequence
from functools import cached_property

import numpy as np
from shapely.geometry import Point

from sgplan.motion.crossable import MIN_LENGTH, crossable, crossable_of
from sgplan.motion.cuts import Cuts, CutPieces, touching
from sgplan.motion.places import PlaceIndex
from sgplan.scene.placegraph import edge_key
from sgplan.scene import searches
from sgplan.scene.searches import LowerBounds, Rows, exact_bounds, lower_bounds
from sgplan.scene.searches import astar as search
from sgplan.space import Robot

__all__ = ["MIN_LENGTH", "Cuts", "FreePieces", "Node"]

XY = tuple[float, float]
Node = tuple[int, int]  # (place index, piece number)


class FreePieces(CutPieces):
    """The piece graph of one scene and robot: each piece's links and the cheapest chain of
    pieces between two points, over the cut geometry and its caches (`CutPieces`)."""

    def __init__(self, index: PlaceIndex, robot: Robot, compiled: bool | None = None) -> None:
        super().__init__(index, robot)
        self._budget = searches.python_budget(len(index.ids), compiled)  # the place bounds by csgraph after it
        self._nbrs = crossable(index, self.scene.polygons, self.scene.place_tree)

    def with_traversable(self, index: PlaceIndex, flipped: Sequence[int]) -> FreePieces:
        """A copy for `index` (`PlaceIndex.with_traversable`): the crossable neighbours of the
        places `flipped`, of their scene neighbours and of the places their boxes meet made
        again (`crossable`'s lists of those places alone); the pieces and links stay (they do
        not depend on the flags)."""
        new = copy.copy(self)
        new.index, new.scene = index, index.scene
        new.__dict__.pop("_rows", None)
        if not flipped:
            return new
        tree = self.scene.place_tree
        touched = {int(j) for j in tree.query(self.scene.polygons[list(flipped)])[1]}
        touched |= {j for nbrs in self.scene.place_graph.neighbours(list(flipped)).values() for j in nbrs} | set(flipped)
        new._nbrs = list(self._nbrs)
        for i, row in crossable_of(index, self.scene.polygons, tree, sorted(touched)).items():
            new._nbrs[i] = row
        return new

    @cached_property
    def _rows(self) -> Rows:
        """`neighbours` of every place as compressed rows, for `exact_bounds` (built on first use)."""
        return Rows.of_weighted(self._nbrs)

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
            for k in touching(self.pieces(i, cuts), pt):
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


def _anything(_node: Node) -> bool:
    return True


def _runs(flags: list[bool]) -> list[tuple[int, int]]:
    """The maximal runs [a, b] of consecutive true flags."""
    step = np.diff(np.concatenate(([0], np.asarray(flags, dtype=np.int8), [0])))
    return list(zip(np.flatnonzero(step == 1).tolist(), (np.flatnonzero(step == -1) - 1).tolist()))
