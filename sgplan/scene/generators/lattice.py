"""Shared machinery of the map generators: a labelled lattice tiled into rectangular places.

Every generator paints an integer label grid (one label per terrain+region pair, -1 = no place)
and tiles it greedily into rectangles of one label each. Tiling a grid cannot produce overlaps,
and edges come from unit-cell adjacency of the owner grid, so two places get an edge exactly
when they share a border segment of positive length — all in O(cells), never pairwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from sgplan.errors import SceneError
from sgplan.scene.model import Place, Region, SceneGraph, SceneObject


@dataclass(frozen=True)
class Label:
    """What a lattice label stands for, and the largest rectangle (in cells) tiling it."""

    terrain: str
    region: str | None
    max_w: int = 2
    max_h: int = 2
    traversable: bool = True


@dataclass(frozen=True)
class Tiling:
    """Rectangles (x0, y0, w, h in cells, label) and the owner grid (rect index per cell, -1 none)."""

    rects: tuple[tuple[int, int, int, int, int], ...]
    owner: np.ndarray


def tile(labels: np.ndarray, specs: Sequence[Label]) -> Tiling:
    """Greedy row-major tiling: each unassigned cell starts a rectangle grown right, then up."""
    ny, nx = labels.shape
    owner = np.full((ny, nx), -1, dtype=np.int64)
    lab = labels.tolist()  # list access is much faster than numpy scalar indexing in loops
    own = owner.tolist()
    rects: list[tuple[int, int, int, int, int]] = []
    for y in range(ny):
        row, orow = lab[y], own[y]
        for x in range(nx):
            k = row[x]
            if k < 0 or orow[x] >= 0:
                continue
            spec = specs[k]
            w = 1
            while w < spec.max_w and x + w < nx and row[x + w] == k and orow[x + w] < 0:
                w += 1
            h = 1
            while h < spec.max_h and y + h < ny:
                r2, o2 = lab[y + h], own[y + h]
                if all(r2[x + i] == k and o2[x + i] < 0 for i in range(w)):
                    h += 1
                else:
                    break
            rid = len(rects)
            for j in range(h):
                oj = own[y + j]
                for i in range(w):
                    oj[x + i] = rid
            rects.append((x, y, w, h, k))
    return Tiling(tuple(rects), np.array(own, dtype=np.int64).reshape(ny, nx))


def adjacent_pairs(owner: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of rect indices whose cells touch along a side (so their borders share a segment)."""
    pairs = []
    for a, b in ((owner[:, :-1], owner[:, 1:]), (owner[:-1, :], owner[1:, :])):
        m = (a >= 0) & (b >= 0) & (a != b)
        p = np.stack([np.minimum(a[m], b[m]), np.maximum(a[m], b[m])], axis=1)
        pairs.append(p)
    allp = np.unique(np.concatenate(pairs, axis=0), axis=0) if pairs else np.zeros((0, 2), dtype=np.int64)
    return [(int(i), int(j)) for i, j in allp]


@dataclass(frozen=True)
class ObjectSpec:
    label: str
    x: float
    y: float
    radius: float
    z: float = 0.0


def build_scene(
    name: str,
    tiling: Tiling,
    specs: Sequence[Label],
    unit: float,
    regions: Sequence[Region],
    objects: Sequence[ObjectSpec] = (),
    metadata: dict[str, str] | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
) -> SceneGraph:
    """Turn a tiling into a SceneGraph: places P0.. in tiling order, objects O0.. in given order."""
    ox, oy = origin
    r = np.array(tiling.rects, dtype=np.float64).reshape(-1, 5)
    boxes = shapely.box(
        ox + r[:, 0] * unit, oy + r[:, 1] * unit, ox + (r[:, 0] + r[:, 2]) * unit, oy + (r[:, 1] + r[:, 3]) * unit
    )
    places = []
    for i, (rect, poly) in enumerate(zip(tiling.rects, boxes)):
        spec = specs[rect[4]]
        places.append(Place(id=f"P{i}", polygon=poly, terrain=spec.terrain, traversable=spec.traversable, region=spec.region))
    trav = [p.traversable for p in places]
    edges = tuple((f"P{a}", f"P{b}") for a, b in adjacent_pairs(tiling.owner) if trav[a] and trav[b])
    ny, nx = tiling.owner.shape
    objs = []
    for k, o in enumerate(objects):
        cx, cy = int((o.x - ox) // unit), int((o.y - oy) // unit)
        owner = int(tiling.owner[cy, cx]) if 0 <= cx < nx and 0 <= cy < ny else -1
        if owner < 0 or not trav[owner]:
            # A generator bug, not user input; still reported through the hierarchy.
            raise SceneError(f"generator {name!r}: object {o.label} at ({o.x:g}, {o.y:g}) is outside every traversable place")
        objs.append(SceneObject(id=f"O{k}", label=o.label, position=(o.x, o.y, o.z), radius=o.radius, place=f"P{owner}"))
    return SceneGraph.assemble(name, places, edges, objs, regions, metadata or {})
