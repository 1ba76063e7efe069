"""The floor under Hydra places and objects, found per place kind (see docs/formats.md, Hydra)."""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Point
from shapely.strtree import STRtree

from sgplan.scene.footprints import MIN_PLACE_RADIUS, PlaceNode


def place_floor(pos: np.ndarray, distance: float | None, boundary: list[tuple[float, ...]]) -> float:
    """The floor under a place. A 2D (mesh) place lies on the ground mesh: the median z of its
    boundary, else its position's z. A 3D place is the centre of a free sphere of radius
    `distance`, which the floor bounds from below: position z minus distance."""
    z = float(pos[2]) if pos.shape[0] >= 3 and math.isfinite(float(pos[2])) else 0.0
    if distance is not None:
        return z - distance
    if boundary:
        return float(np.median([p[2] for p in boundary]))
    return z


class Floors:
    """The floor under a point: for 3D places the lowest floor of the places whose ground disk
    covers it (else of the 3 nearest places); for 2D places that of the place containing it
    (else of the nearest place)."""

    def __init__(self, nodes: list[PlaceNode], tree: STRtree) -> None:
        self.tree = tree
        self.xy = np.array([n.xy for n in nodes], dtype=float)
        self.floor = np.array([n.floor for n in nodes], dtype=float)
        self.is_3d = bool(nodes) and nodes[0].distance is not None
        self.reach = np.array([max(n.distance or 0.0, MIN_PLACE_RADIUS) for n in nodes], dtype=float)

    def under(self, x: float, y: float) -> float:
        d = np.hypot(self.xy[:, 0] - x, self.xy[:, 1] - y)
        if self.is_3d:
            cover = d <= self.reach
            return float(self.floor[cover].min() if cover.any() else self.floor[np.argsort(d)[:3]].min())
        hits = sorted(int(i) for i in self.tree.query(Point(x, y), predicate="intersects"))
        return float(self.floor[hits].min() if hits else self.floor[int(np.argmin(d))])
