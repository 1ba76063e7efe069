"""`grid`: an N x N board of 2 m square floor cells, 4-connected, with a few small objects."""

from __future__ import annotations

import numpy as np

from sgplan.scene.generators.lattice import Label, ObjectSpec, build_scene, tile
from sgplan.scene.model import Region, SceneGraph

UNIT = 2.0
LABELS = ("box", "chair", "plant")


def generate(seed: int, size: int | None = None) -> SceneGraph:
    n = 10 if size is None else size
    rng = np.random.default_rng(seed)
    half = max(1, (n + 1) // 2)
    qx, qy = np.meshgrid(np.arange(n) // half, np.arange(n) // half)
    quads = 1 if n == 1 else 4
    labels = (qy * 2 + qx) if n > 1 else np.zeros((1, 1), dtype=np.int64)
    regions = [Region(f"R{k}", f"quadrant {k}") for k in range(quads)]
    specs = [Label("floor", f"R{k}", max_w=1, max_h=1) for k in range(quads)]
    tiling = tile(labels.astype(np.int64), specs)
    # a few objects near cell centres, never in cell (0, 0) where problems start the robot
    count = min(n * n - 1, max(1, n * n // 25)) if n > 1 else 0
    cells = (rng.choice(n * n - 1, size=count, replace=False) + 1).tolist() if count else []
    objects = []
    for c in cells:
        cy, cx = divmod(int(c), n)
        jx, jy = rng.uniform(-0.3, 0.3, size=2)
        objects.append(
            ObjectSpec(str(LABELS[int(rng.integers(len(LABELS)))]), (cx + 0.5) * UNIT + jx, (cy + 0.5) * UNIT + jy, float(rng.uniform(0.2, 0.35)))
        )
    return build_scene("grid", tiling, specs, UNIT, regions, objects, metadata={"generator": f"grid size={n} seed={seed}"})
