"""`kitti`: a road network like one mapped from a drive (the paper's KITTI graph) — long
one-lane roads between junctions, many dead ends and few loops, so that most road places are
cut places: closing one road leaves no way round to the places behind it.

The roads are a random spanning tree of a J x J lattice of junctions (J = `size`, default 10)
plus a few extra roads that close loops. Thirteen barrels stand in the middle of thirteen
roads, 0.45 m from one kerb of the 2 m lane: a barrel's hazard disk of `hazard_radius` (1.75 m)
closes its road until the barrel is inspected. Ten barrels close bridges of the road network (no
way round), three close roads on a loop. A few poles stand by the kerbs; they narrow a lane but never close it.
The metadata lists the barrels (`suspicious`), their hazard radius and a start point.
"""

from __future__ import annotations

import numpy as np

from sgplan.scene.generators.lattice import Label, ObjectSpec, build_scene, tile
from sgplan.scene.model import Region, SceneGraph

UNIT = 2.0  # metres per lattice cell: a road is one cell wide
SPACING = 12  # cells between junctions
N_BARRELS = 13
HAZARD = 1.75
BARREL_RADIUS = 0.35
POLE_RADIUS = 0.15

Edge = tuple[tuple[int, int], tuple[int, int]]


def _tree_and_loops(rng: np.random.Generator, j: int) -> tuple[list[Edge], list[Edge]]:
    """A random spanning tree of the j x j junction lattice (randomised DFS: long roads, dead
    ends), and a few lattice edges outside it that close loops."""
    seen = {(0, 0)}
    stack = [(0, 0)]
    tree: list[Edge] = []
    while stack:
        a = stack[-1]
        nbs = [(a[0] + dx, a[1] + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        nbs = [b for b in nbs if 0 <= b[0] < j and 0 <= b[1] < j and b not in seen]
        if not nbs:
            stack.pop()
            continue
        b = nbs[int(rng.integers(len(nbs)))]
        seen.add(b)
        tree.append((a, b))
        stack.append(b)
    in_tree = {frozenset(e) for e in tree}
    rest = [((x, y), (x + dx, y + dy)) for x in range(j) for y in range(j) for dx, dy in ((1, 0), (0, 1))
            if x + dx < j and y + dy < j and frozenset(((x, y), (x + dx, y + dy))) not in in_tree]
    n_loops = min(len(rest), max(1, j // 3))
    loops = [rest[int(i)] for i in rng.choice(len(rest), size=n_loops, replace=False)] if rest else []
    return tree, loops


def _cells(e: Edge) -> list[tuple[int, int]]:
    """Lattice cells strictly between the two junctions of a road, in order."""
    (x0, y0), (x1, y1) = sorted(e)
    if y0 == y1:
        return [(x0 * SPACING + k, y0 * SPACING) for k in range(1, SPACING)]
    return [(x0 * SPACING, y0 * SPACING + k) for k in range(1, SPACING)]


def generate(seed: int, size: int | None = None) -> SceneGraph:
    j = 10 if size is None else max(2, size)
    rng = np.random.default_rng(seed)
    tree, loops = _tree_and_loops(rng, j)
    roads = tree + loops
    n = (j - 1) * SPACING + 1
    labels = np.full((n, n), -1, dtype=np.int64)
    regions = [Region("R0", "junctions")] + [Region(f"R{k + 1}", f"road {k}") for k in range(len(roads))]
    specs = [Label("junction", "R0", max_w=1, max_h=1)] + [Label("road", f"R{k + 1}", max_w=2, max_h=2) for k in range(len(roads))]
    for x in range(j):
        for y in range(j):
            labels[y * SPACING, x * SPACING] = 0
    for k, e in enumerate(roads):
        for cx, cy in _cells(e):
            labels[cy, cx] = k + 1
    tiling = tile(labels, specs)
    barrels = _barrel_roads(rng, roads)
    objects = [_barrel(rng, roads[k]) for k in barrels] + _poles(rng, roads, set(barrels))
    meta = {
        "generator": f"kitti size={j} seed={seed}",
        "suspicious": " ".join(f"O{i}" for i in range(len(barrels))),
        "hazard_radius": str(HAZARD),
        "loop_roads": " ".join(f"R{len(tree) + k + 1}" for k in range(len(loops))),
        "start_point": f"{(j // 2) * SPACING * UNIT + UNIT / 2},{(j // 2) * SPACING * UNIT + UNIT / 2}",
    }
    return build_scene("kitti", tiling, specs, UNIT, regions, objects, metadata=meta)


def _barrel_roads(rng: np.random.Generator, roads: list[Edge]) -> list[int]:
    """Indices of the roads that get a barrel: three quarters on bridges of the road network
    (closing one cuts the map in two), the rest on roads with a way round."""
    import networkx as nx

    g = nx.Graph()
    g.add_edges_from(roads)
    bridges = {frozenset(e) for e in nx.bridges(g)}
    cut = [k for k, e in enumerate(roads) if frozenset(e) in bridges]
    loop = [k for k, e in enumerate(roads) if frozenset(e) not in bridges]
    n = min(N_BARRELS, len(roads))
    on_loops = min(len(loop), n - min(len(cut), n - n // 4))
    picks = rng.choice(len(cut), size=n - on_loops, replace=False).tolist()
    out = [cut[i] for i in picks]
    out += [loop[i] for i in rng.choice(len(loop), size=on_loops, replace=False).tolist()] if on_loops else []
    return out


def _barrel(rng: np.random.Generator, road: Edge) -> ObjectSpec:
    cells = _cells(road)
    cx, cy = cells[int(rng.integers(3, len(cells) - 3))]
    off = 0.45 if rng.integers(2) else UNIT - 0.45
    along = 0.5 + rng.random()
    horizontal = road[0][1] == road[1][1]
    x, y = (cx * UNIT + along, cy * UNIT + off) if horizontal else (cx * UNIT + off, cy * UNIT + along)
    return ObjectSpec("barrel", float(x), float(y), BARREL_RADIUS)


def _poles(rng: np.random.Generator, roads: list[Edge], skip: set[int]) -> list[ObjectSpec]:
    """One pole by the kerb of every third road without a barrel."""
    out = []
    for k, road in enumerate(roads):
        if k in skip or k % 3:
            continue
        cells = _cells(road)
        cx, cy = cells[int(rng.integers(1, len(cells) - 1))]
        off = 0.2 if rng.integers(2) else UNIT - 0.2
        horizontal = road[0][1] == road[1][1]
        along = 0.5 + rng.random()
        x, y = (cx * UNIT + along, cy * UNIT + off) if horizontal else (cx * UNIT + off, cy * UNIT + along)
        out.append(ObjectSpec("pole", float(x), float(y), POLE_RADIUS))
    return out
