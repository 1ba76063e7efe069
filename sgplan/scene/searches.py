"""Every search over the integer place graph (`sgplan.scene.placegraph`) and the piece graph:
the Python ones (breadth-first, Dijkstra, A*, the lower bounds of the piece search) and the
compiled ones, scipy.sparse.csgraph over compressed rows, for large scenes.

Importing scipy costs more than these searches take on a small scene in Python, so the compiled
ones are used from `COMPILED_FROM` places on, and the Python searches stay for smaller scenes
(tests compare the two on the same graphs; the figures are in docs/performance.md). The rows
are built once per graph by their owner (the place graph, the piece graph); a search's avoided
places are masked out of a copy of the rows' column arrays.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Collection, Hashable, Iterable, Mapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from itertools import chain
from typing import TYPE_CHECKING, TypeVar

import numpy as np

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

COMPILED_FROM = 50_000  # places: where the compiled searches repay scipy's import on one goal
# Places a Python search may settle first, on a large scene, before the compiled one takes over:
# a goal near its start (most cold solves of kitti 100) then never imports scipy.
PYTHON_FIRST = 20_000


def compiled(places: int, force: bool | None = None) -> bool:
    """Whether a graph of this many places is searched by csgraph (`force` decides if given)."""
    return places >= COMPILED_FROM if force is None else force


def python_budget(places: int, force: bool | None = None) -> int | None:
    """How many places a Python search may settle before csgraph's is run instead: None (no
    limit) where the Python searches are the only ones, 0 where csgraph's is forced."""
    if not compiled(places, force):
        return None
    return PYTHON_FIRST if force is None else 0


@dataclass(frozen=True, eq=False)
class Rows:
    """A directed graph as scipy's compressed rows: row u holds u's out-neighbours (`indices`,
    in the order the Python searches expand them) and the steps' lengths (`weights`)."""

    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray | None  # None: every step 1 (made per search, not kept)

    @property
    def size(self) -> int:
        return len(self.indptr) - 1

    @classmethod
    def of_steps(cls, owner: np.ndarray, other: np.ndarray, n: int) -> Rows:
        """Unweighted rows of n nodes from steps owner[k] -> other[k], each row in step order."""
        order = np.argsort(owner, kind="stable")
        return cls(_indptr(np.bincount(owner, minlength=n)), other[order].astype(np.int32), None)

    @classmethod
    def of_weighted(cls, lists: Sequence[Iterable[tuple[int, float]]]) -> Rows:
        """Rows from per-node (neighbour, length) lists; the lengths are the lists' own floats."""
        lengths = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))  # type: ignore[arg-type]
        flat = np.fromiter(chain.from_iterable(chain.from_iterable(lists)), dtype=np.float64, count=2 * int(lengths.sum()))
        pairs = flat.reshape(-1, 2)  # node ids below 2**53 survive the float array exactly
        return cls(_indptr(lengths), pairs[:, 0].astype(np.int32), pairs[:, 1].copy())

    def without(self, banned: np.ndarray) -> Rows:
        """The same rows with every step into a banned node (a boolean mask) left out."""
        if not banned.any():
            return self
        keep = ~banned[self.indices]
        kept = np.concatenate(([0], np.cumsum(keep)))
        return Rows(kept[self.indptr].astype(np.int32), self.indices[keep], None if self.weights is None else self.weights[keep])

    def matrix(self, extra: Mapping[int, float] | None = None) -> csr_matrix:
        """The rows as a square csr_matrix; `extra`: one more node, with a step to each key."""
        from scipy.sparse import csr_matrix

        indptr, indices, n = self.indptr, self.indices, self.size
        weights = np.ones(len(indices)) if self.weights is None else self.weights
        if extra is not None:
            indptr = np.append(indptr, indptr[-1] + len(extra))
            indices = np.concatenate((indices, np.fromiter(extra.keys(), dtype=np.int32, count=len(extra))))
            weights = np.concatenate((weights, np.fromiter(extra.values(), dtype=np.float64, count=len(extra))))
            n += 1
        return csr_matrix((weights, indices, indptr), shape=(n, n))


def _indptr(lengths: np.ndarray) -> np.ndarray:
    return np.concatenate(([0], np.cumsum(lengths))).astype(np.int32)


def reached(rows: Rows, start: int, banned: np.ndarray) -> np.ndarray:
    """Which nodes a breadth-first search from `start` reaches without entering a banned node
    (a boolean mask; the start counts as reached unless it is banned)."""
    out = np.zeros(rows.size, dtype=bool)
    if banned[start]:
        return out
    from scipy.sparse.csgraph import breadth_first_order

    out[breadth_first_order(rows.without(banned).matrix(), start, directed=True, return_predecessors=False)] = True
    return out


def components(rows: Rows) -> int:
    """How many connected components the rows' graph has, its steps taken as undirected."""
    from scipy.sparse.csgraph import connected_components

    return int(connected_components(rows.matrix(), directed=False, return_labels=False))


def distances(rows: Rows, seeds: Mapping[int, float], banned: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each node's shortest distance to the seeds (each with its initial cost) without entering a
    banned node (inf: cut off), and its next node on such a path (-1 at a seed that no other
    seed reaches cheaper, and where cut off). One Dijkstra from a virtual node stepping to each
    seed at its cost; the rows must hold both directions of an undirected graph."""
    from scipy.sparse.csgraph import dijkstra

    n = rows.size
    seeds = {s: c for s, c in seeds.items() if not banned[s]}
    if not seeds:
        return np.full(n, np.inf), np.full(n, -1, dtype=np.int32)
    dist, pred = dijkstra(rows.without(banned).matrix(seeds), directed=True, indices=n, return_predecessors=True)
    pred = pred[:n]
    pred[(pred == n) | (pred < 0)] = -1
    return dist[:n], pred


# --- the Python searches -------------------------------------------------------------------
XY = tuple[float, float]
N = TypeVar("N", bound=Hashable)
Settled = tuple[dict[int, float], list[tuple[float, int]]]  # settled distances, open frontier


def breadth_first(steps: Sequence[Sequence[int]], start: int, banned: np.ndarray, until: Collection[int] | None = None,
                  budget: int | None = None) -> list[int] | None:
    """The breadth-first order from node `start` (not banned) along `steps` (per node, its
    out-neighbours in the order they are expanded), never entering a banned node (a mask).
    `until`: stop once all of these nodes are reached; None when `budget` nodes were expanded
    with some of `until` still unreached."""
    seen = bytearray(banned.astype(np.uint8).tobytes())
    order = [start]
    seen[start] = 1
    todo = {p for p in until if not seen[p]} if until is not None else None
    k = 0
    while k < len(order) and (todo is None or todo):
        if k == budget:
            return None
        for nb in steps[order[k]]:
            if not seen[nb]:
                seen[nb] = 1
                order.append(nb)
                if todo is not None:
                    todo.discard(nb)
        k += 1
    return order


def hops(steps: Sequence[Sequence[int]], start: int, limit: int) -> dict[int, int]:
    """The nodes within `limit` steps of `start` along `steps`, each with its step count, in
    breadth-first order."""
    depth = {start: 0}
    order = [start]
    for p in order:  # grows while it is read: the queue
        if depth[p] < limit:
            for nb in steps[p]:
                if nb not in depth:
                    depth[nb] = depth[p] + 1
                    order.append(nb)
    return depth


def fewest_steps(steps: Sequence[Sequence[int]], start: int, target: int, banned: Collection[int] = ()) -> list[int] | None:
    """A path of fewest steps along `steps` from `start` to `target` that enters no banned node
    (the start may be one), the first breadth-first search finds; None if there is none."""
    parent: dict[int, int | None] = {start: None}
    order = [start]
    for p in order:
        if target in parent:
            break
        for nb in steps[p]:
            if nb not in parent and nb not in banned:
                parent[nb] = p
                order.append(nb)
    if target not in parent:
        return None
    return _unwind(parent, target)


def dijkstra(adj: Sequence[Iterable[tuple[int, float]]], seeds: Sequence[tuple[int, float]], goal: Collection[int] | None = None,
             settle: int | None = None) -> Settled:
    """Dijkstra along `adj` (per node, (neighbour, length) steps) from the seeds (node, initial
    cost), until every `goal` node is settled (None: all that can be) or `settle` nodes are.
    Settled distances are exact; the open (distance, node) pairs bound the rest from below."""
    heap = [(c, s) for s, c in seeds]
    heapq.heapify(heap)
    dist: dict[int, float] = {}
    todo = None if goal is None else set(goal)
    pop, push = heapq.heappop, heapq.heappush
    while heap and (todo is None or todo) and (settle is None or len(dist) < settle):
        d, u = pop(heap)
        if u in dist:
            continue
        dist[u] = d
        if todo is not None:
            todo.discard(u)
        for v, w in adj[u]:
            if v not in dist:
                push(heap, (d + w, v))
    frontier: dict[int, float] = {}
    for d, u in heap:
        if u not in dist and d < frontier.get(u, math.inf):
            frontier[u] = d
    return dist, [(d, u) for u, d in frontier.items()]


def astar(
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


def _unwind(parent: Mapping[N, N | None], last: N) -> list[N]:
    out = [last]
    while (up := parent[out[-1]]) is not None:
        out.append(up)
    out.reverse()
    return out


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
    """`lower_bounds` by csgraph, for large scenes: each node's exact distance to the seeds
    without entering a banned node (inf: cut off, and at the banned nodes, which the searches
    never enter), from one whole Dijkstra; exact is the tightest consistent bound, and every
    node is settled."""
    mask = np.zeros(rows.size, dtype=bool)
    mask[list(banned)] = True
    dist, pred = distances(rows, seeds, mask)
    # Read node by node (`item`: Python numbers), not converted to whole lists.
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
