"""Small hand-made scenes shared by the tests (imported as a sibling module by pytest)."""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping

from sgplan.scene.model import SceneGraph
from sgplan.scene.native import scene_from_dict


def rect(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    """The axis-aligned rectangle [x0, x1] × [y0, y1] as a polygon ring, counter-clockwise."""
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def grid_scene(
    w: int,
    h: int,
    cell: float = 10.0,
    objects: Mapping[str, tuple[float, float, float]] = {},
    skip: Collection[tuple[int, int]] = (),
    pid: Callable[[int, int], str] = lambda i, j: f"P{i}_{j}",
) -> SceneGraph:
    """A w×h grid of square cells, 4-connected; `objects` maps id -> (x, y, radius)."""
    places, edges = [], []
    for i in range(w):
        for j in range(h):
            if (i, j) in skip:
                continue
            x, y = i * cell, j * cell
            places.append({"id": pid(i, j), "polygon": rect(x, y, x + cell, y + cell)})
    cells = {(i, j) for i in range(w) for j in range(h)} - set(skip)
    for i, j in sorted(cells):
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in cells:
                edges.append([pid(i, j), pid(i + di, j + dj)])
    objs = [{"id": oid, "position": [x, y, 0.0], "radius": r} for oid, (x, y, r) in dict(objects).items()]
    return scene_from_dict({"format": "sgplan-scene/1", "name": f"grid{w}x{h}", "places": places, "edges": edges, "objects": objs})
