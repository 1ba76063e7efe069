"""The place-graph searches of large scenes, compiled: scipy.sparse.csgraph over compressed rows.

A breadth-first search over kitti 160's 179,512 places costs 0.25-0.4 s in Python and an A* back
from a goal 0.2-0.4 s; csgraph's do the whole graph in 2 and 16 ms. Importing scipy costs 0.3-0.56
s, more than these searches take on a small scene in Python, so they are used from
`COMPILED_FROM` places on, and the Python searches stay for smaller scenes (tests compare the two
on the same graphs). The rows are built once per graph by their owner (the scene, the piece
graph); a search's avoided places are masked out of a copy of the rows' column arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import chain
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

COMPILED_FROM = 50_000  # places: where the compiled searches repay scipy's import on one goal
# Places a Python search may settle first, on a large scene, before the compiled one takes over:
# a goal near its start (most cold solves of kitti 100) then never imports scipy (0.3 s).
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
    weights: np.ndarray | None  # None: every step 1 (made per search: 3 MB kept less on kitti 160)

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
