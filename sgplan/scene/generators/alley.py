"""`alley`: two yards joined by one narrow alley — the solver's obstruction test map.

A barrel stands beside the alley wall: its footprint leaves the alley passable, but its hazard
disk (`ALLEY_HAZARD` when suspicious) spans the alley's width, so a suspicious barrel outside the
goal closes the only road between the yards until it is inspected.
"""

from __future__ import annotations

import numpy as np

from sgplan.scene.generators.lattice import Label, ObjectSpec, build_scene, tile
from sgplan.scene.model import Region, SceneGraph

UNIT = 1.0
ALLEY_WIDTH = 2  # cells (2 m)
BARREL_RADIUS = 0.35
BARREL_OFFSET = 0.45  # barrel centre from the alley wall
# Reaches past the far wall (0.45 + 1.75 > 2 m) yet stays below the 3 m inspect range.
ALLEY_HAZARD = 1.75


def generate(seed: int, size: int | None = None) -> SceneGraph:
    rng = np.random.default_rng(seed)
    side = 6 + 2 * int(rng.integers(2))  # yards are side x side cells
    length = 8 + 2 * int(rng.integers(2))  # alley length in cells
    ya = side // 2 - 1
    nx, ny = 2 * side + length, side
    labels = np.full((ny, nx), -1, dtype=np.int64)
    labels[:, :side] = 0
    labels[ya:ya + ALLEY_WIDTH, side:side + length] = 1
    labels[:, side + length:] = 2
    specs = [Label("sidewalk", "R0"), Label("road", "R1"), Label("sidewalk", "R2")]
    regions = [Region("R0", "west yard"), Region("R1", "alley"), Region("R2", "east yard")]
    tiling = tile(labels, specs)

    south = bool(rng.integers(2))
    # near the west mouth, so the yard offers many inspection poses within range
    bx = (side + rng.uniform(1.0, 2.0)) * UNIT
    by = ya * UNIT + (BARREL_OFFSET if south else ALLEY_WIDTH * UNIT - BARREL_OFFSET)
    west = (1.0, 1.0)
    east = (nx * UNIT - 1.0, ny * UNIT - 1.0)
    objects = [
        ObjectSpec("barrel", float(bx), float(by), BARREL_RADIUS),
        ObjectSpec("crate", 1.0, ny * UNIT - 1.0, 0.3),
        ObjectSpec("trash_bin", nx * UNIT - 1.0, 1.0, 0.3),
    ]
    west_place = f"P{int(tiling.owner[int(west[1]), int(west[0])])}"
    east_place = f"P{int(tiling.owner[int(east[1]), int(east[0])])}"
    return build_scene(
        "alley",
        tiling,
        specs,
        UNIT,
        regions,
        objects,
        metadata={
            "generator": f"alley seed={seed}",
            "blocker": "O0",
            "hazard_radius": str(ALLEY_HAZARD),
            "west_point": f"{west[0]:g},{west[1]:g}",
            "east_point": f"{east[0]:g},{east[1]:g}",
            "west_place": west_place,
            "east_place": east_place,
        },
    )
