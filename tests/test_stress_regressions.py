"""Regressions for defects found by `scripts/stress_trials.py` (one test per defect, each fast)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import shapely

from sgplan.motion.pieces import MIN_LENGTH, _crossable
from sgplan.motion.places import PlaceIndex
from sgplan.scene.load import load_scene

REAL = Path(__file__).parent / "data" / "real"


def _overlay_crossable(index: PlaceIndex, polys: np.ndarray) -> list[set[int]]:
    """The definition: scene edges, plus traversable places whose common part is an area or a line."""
    n = len(polys)
    out = [{j for j, _w in index.adj[i]} for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if not (index.traversable[i] and index.traversable[j]):
                continue
            inter = polys[i].intersection(polys[j])
            if inter.area > 0 or inter.length > MIN_LENGTH:
                out[i].add(j)
                out[j].add(i)
    return out


def test_crossable_places_match_the_overlay_definition() -> None:
    scene = load_scene(REAL / "uhumans_apartment_places3d.json")
    index = PlaceIndex(scene)
    polys = np.array([p.polygon for p in scene.places], dtype=object)
    got = [{j for j, _w in nb} for nb in _crossable(index, polys)]
    assert got == _overlay_crossable(index, polys)


def test_crossable_places_of_overlapping_disks_skip_the_overlay() -> None:
    """Stress defect: every uhumans2 solve spent ~4 s CPU (20 s wall on a shared machine) in
    `_crossable`, which overlaid all 83,000 pairs of overlapping 3D-place disks only to learn
    that they share area. Overlapping interiors are now told by a relate test; the cost must
    stay well under that of the overlay it replaced (measured on the same pairs, same machine;
    mp3d's 3D places are such disks too, and load in a fraction of a second)."""
    scene = load_scene(REAL / "mp3d_x8F5xyUWy9e_places3d.json")
    index = PlaceIndex(scene)
    polys = np.array([p.polygon for p in scene.places], dtype=object)
    a, b = shapely.STRtree(polys).query(polys, predicate="intersects")
    a, b = a[a < b], b[a < b]
    t0 = time.process_time()
    shapely.intersection(polys[a], polys[b])
    overlay = time.process_time() - t0
    t0 = time.process_time()
    _crossable(index, polys)
    took = time.process_time() - t0
    assert took < 0.6 * overlay, (took, overlay)

