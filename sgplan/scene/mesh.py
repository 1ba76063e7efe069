"""Meshes as fixed obstacles: read with trimesh, cut to the robot's height band, project to 2D.

The obstacle footprint of a mesh is the xy-projection of its triangles clipped to the slab
`floor + FLOOR_CLEARANCE <= z <= floor + height`. A vertical face projects to a segment of zero
area, so segments are grown by `EDGE_PAD`; the union of the pieces is returned as polygons.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from sgplan.errors import SceneError

FLOOR_CLEARANCE = 0.05  # m above the floor: the floor itself and its bumps are no obstacle
EDGE_PAD = 1e-3  # m: half the width given to the projection of a vertical face
AREA_EPS = 1e-8  # m^2: a projected triangle below this is treated as a segment
MESH_SUFFIXES = (".ply", ".obj", ".glb", ".gltf", ".stl")
# What trimesh's readers raise on a damaged or foreign file (it has no exception type of its own).
_READ_ERRORS = (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError, EOFError, struct.error)


def load_mesh(path: str | Path) -> Any:
    """A `trimesh.Trimesh` with at least one triangle; SceneError (one line) otherwise."""
    import trimesh

    path = Path(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise SceneError(f"{path}: not a mesh file (expected {', '.join(MESH_SUFFIXES)})")
    if not path.is_file():
        raise SceneError(f"{path}: no such mesh file")
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except _READ_ERRORS as e:
        raise SceneError(f"{path}: cannot read mesh ({type(e).__name__}: {e})".splitlines()[0]) from None
    faces = getattr(mesh, "faces", None)
    if faces is None or len(faces) == 0:
        raise SceneError(f"{path}: mesh has no triangles")
    return mesh


def slab_triangles(mesh: Any, floor: float, height: float) -> np.ndarray:
    """Triangles (n, 3, 3) of the mesh clipped to the slab above `floor` (robot height band)."""
    from trimesh.intersections import slice_mesh_plane

    lo, hi = floor + FLOOR_CLEARANCE, floor + height
    if hi <= lo:
        return np.zeros((0, 3, 3))
    part = slice_mesh_plane(mesh, [0.0, 0.0, 1.0], [0.0, 0.0, lo])
    if len(part.faces):
        part = slice_mesh_plane(part, [0.0, 0.0, -1.0], [0.0, 0.0, hi])
    return np.asarray(part.triangles, dtype=float).reshape(-1, 3, 3)


def project(triangles: np.ndarray) -> list[Polygon]:
    """The union of the triangles' xy-projections, as disjoint polygons."""
    if len(triangles) == 0:
        return []
    xy = triangles[:, :, :2]
    e1, e2 = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    flat = area >= AREA_EPS
    pieces = []
    if flat.any():
        rings = np.concatenate([xy[flat], xy[flat][:, :1]], axis=1)
        pieces.append(shapely.union_all(shapely.polygons(rings)))
    if (~flat).any():
        pieces.append(shapely.buffer(shapely.multilinestrings(_segments(xy[~flat])), EDGE_PAD, quad_segs=2))
    merged = shapely.union_all(pieces)
    return [g for g in shapely.get_parts(merged) if isinstance(g, Polygon) and not g.is_empty]


def _segments(xy: np.ndarray) -> np.ndarray:
    """The longest side of each degenerate projected triangle, deduplicated: (m, 2, 2)."""
    sides = np.stack([xy[:, [0, 1]], xy[:, [1, 2]], xy[:, [2, 0]]], axis=1)  # (n, 3, 2, 2)
    length = np.linalg.norm(sides[:, :, 1] - sides[:, :, 0], axis=2)
    seg = sides[np.arange(len(xy)), np.argmax(length, axis=1)]
    # A wall's two triangles share their segment: order the ends, round, drop repeats.
    a, b = seg[:, 0], seg[:, 1]
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    seg[swap] = seg[swap][:, ::-1]
    return np.unique(np.round(seg, 6), axis=0)


def mesh_footprint(path: str | Path, floor: float, height: float) -> list[Polygon]:
    """Read the mesh at `path` and return its obstacle polygons for a robot of `height`."""
    return project(slab_triangles(load_mesh(path), floor, height))
