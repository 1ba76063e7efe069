"""Meshes with known geometry for generated maps: walls where the lattice has no place.

A generated map leaves its walls (office) or buildings (city) out of the place polygons; here
they become boxes of a triangle mesh, with a floor plate under everything and, per generator,
pieces above the robot's height band (door lintels). The slab rule of `sgplan.scene.mesh` then
cuts exactly the walls back out, which makes these meshes good tests and benchmarks.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from sgplan.scene.model import SceneGraph

FLOOR_THICKNESS = 0.02  # m; the plate's top is the floor, z = 0


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: x0 <= x <= x1, y0 <= y <= y1, z0 <= z <= z1."""

    x0: float
    y0: float
    x1: float
    y1: float
    z0: float
    z1: float


def empty_cells(scene: SceneGraph, unit: float) -> np.ndarray:
    """Boolean grid (rows = y) of the lattice cells whose centre lies in no place."""
    x0, y0, x1, y1 = scene.bounds
    nx, ny = round((x1 - x0) / unit), round((y1 - y0) / unit)
    cx, cy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * unit, y0 + (np.arange(ny) + 0.5) * unit)
    union = shapely.union_all([p.polygon for p in scene.places])
    return ~shapely.contains_xy(union, cx, cy)


def cell_boxes(cells: np.ndarray, unit: float, origin: tuple[float, float], z0: float, z1: float) -> list[Box]:
    """Rectangles covering the True cells: runs along each row, merged with identical runs above."""
    open_runs: dict[tuple[int, int], int] = {}  # (first col, end col) -> first row
    boxes: list[Box] = []

    def close(run: tuple[int, int], r0: int, r1: int) -> None:
        ox, oy = origin
        boxes.append(Box(ox + run[0] * unit, oy + r0 * unit, ox + run[1] * unit, oy + r1 * unit, z0, z1))

    for r, row in enumerate(cells):
        runs = set(_runs(row))
        for run in [k for k in open_runs if k not in runs]:
            close(run, open_runs.pop(run), r)
        for run in runs:
            open_runs.setdefault(run, r)
    for run, r0 in open_runs.items():
        close(run, r0, len(cells))
    return sorted(boxes, key=lambda b: (b.y0, b.x0))


def _runs(row: np.ndarray) -> Iterable[tuple[int, int]]:
    padded = np.r_[False, row, False].astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return zip(edges[::2].tolist(), edges[1::2].tolist())


def floor_plate(scene: SceneGraph) -> Box:
    x0, y0, x1, y1 = scene.bounds
    return Box(x0, y0, x1, y1, -FLOOR_THICKNESS, 0.0)


def to_mesh(boxes: Sequence[Box], max_edge: float | None = None):  # type: ignore[no-untyped-def]
    """One trimesh of all boxes; `max_edge` subdivides faces as a reconstruction mesh would be."""
    import trimesh

    parts = []
    for b in boxes:
        extents = (b.x1 - b.x0, b.y1 - b.y0, b.z1 - b.z0)
        centre = ((b.x0 + b.x1) / 2, (b.y0 + b.y1) / 2, (b.z0 + b.z1) / 2)
        parts.append(trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre)))
    mesh = trimesh.util.concatenate(parts)
    if max_edge is not None:
        v, f = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=max_edge, max_iter=20)
        mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
    return mesh


def mesh_bytes(mesh, path_suffix: str) -> bytes:  # type: ignore[no-untyped-def]
    """The mesh encoded as the file type its suffix names (ply, obj, glb, stl)."""
    data = mesh.export(file_type=path_suffix.lower().lstrip("."))
    return data.encode("utf-8") if isinstance(data, str) else bytes(data)
