"""Pose streams: free poses inside a place, and inspection poses around a suspicious object.

Both are seeded by the caller's `random.Random` so a refinement run is reproducible, and both
test candidates against free space on the full scene (every place, every object).
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping

from sgplan.motion.freespace import point_free
from sgplan.problem import Robot
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]


def sample_poses_in_place(
    scene: SceneGraph,
    robot: Robot,
    place_id: str,
    *,
    hazards: Mapping[str, float],
    rng: random.Random,
    n: int,
    forbidden: frozenset[str] = frozenset(),
    attempts_per_pose: int = 40,
) -> list[XY]:
    """Up to n distinct free points in the place: its representative point first, then samples."""
    place = scene.place(place_id)
    if not place.traversable or place_id in forbidden or n <= 0:
        return []
    poly = place.polygon
    out: list[XY] = []

    def ok(xy: XY) -> bool:
        return poly.covers(_pt(xy)) and point_free(scene, robot, xy, hazards=hazards, forbidden=forbidden)

    for cand in (place.centroid, _xy(poly.representative_point())):
        if ok(cand) and cand not in out:
            out.append(cand)
            break
    x0, y0, x1, y1 = poly.bounds
    tries = attempts_per_pose * n
    while len(out) < n and tries > 0:
        tries -= 1
        cand = (rng.uniform(x0, x1), rng.uniform(y0, y1))
        if ok(cand):
            out.append(cand)
    return out[:n]


def inspection_poses(
    scene: SceneGraph,
    robot: Robot,
    object_id: str,
    hazard_radius: float,
    *,
    hazards: Mapping[str, float],
    from_xy: XY,
    rng: random.Random,
    n: int = 8,
    forbidden: frozenset[str] = frozenset(),
    samples_per_sector: int = 6,
) -> list[XY]:
    """Free poses within inspect_range of the object and outside its hazard disk.

    Candidates lie on rings between hazard_radius + margin and inspect_range - margin, one per
    angular sector (so they cover different sides of the object); each sector keeps its free
    candidate nearest to `from_xy`, and the result is ordered by straight distance from it.
    """
    obj = scene.object(object_id)
    ox, oy = obj.xy
    lo_r, hi_r = float(hazard_radius), float(robot.inspect_range)
    margin = min(0.25, 0.1 * (hi_r - lo_r))
    r_in, r_out = lo_r + margin, hi_r - margin
    if n <= 0 or r_out <= r_in:
        return []
    sectors = max(8, n)
    offset = rng.uniform(0.0, 2 * math.pi)
    best: list[XY] = []
    for s in range(sectors):
        found: XY | None = None
        found_d = math.inf
        for _ in range(samples_per_sector):
            a = offset + (s + rng.random()) * 2 * math.pi / sectors
            r = rng.uniform(r_in, r_out)
            cand = (ox + r * math.cos(a), oy + r * math.sin(a))
            if not point_free(scene, robot, cand, hazards=hazards, forbidden=forbidden):
                continue
            d = math.dist(cand, from_xy)
            if d < found_d:
                found, found_d = cand, d
        if found is not None:
            best.append(found)
    best.sort(key=lambda p: math.dist(p, from_xy))
    return best[:n]


def _pt(xy: XY):
    from shapely.geometry import Point

    return Point(xy)


def _xy(p) -> XY:
    return (float(p.x), float(p.y))
