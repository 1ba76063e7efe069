"""Meshes as fixed obstacles: read with trimesh, cut to the robot's height band, project to 2D.

The obstacle footprint of a mesh is the xy-projection of its triangles clipped to the slab
`floor + FLOOR_CLEARANCE <= z <= floor + height`. A vertical face projects to a segment of zero
area, so segments are grown by `EDGE_PAD`; the union of the pieces is returned as polygons.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from sgplan.errors import SceneError

FLOOR_CLEARANCE = 0.05  # m above the floor: the floor itself and its bumps are no obstacle
EDGE_PAD = 1e-3  # m: half the width given to the projection of a vertical face
TILE = 10.0  # m: obstacle pieces are at most this wide (see `tiles`)
AREA_EPS = 1e-8  # m^2: a projected triangle below this is treated as a segment
# Segments whose direction and offset agree to these tolerances lie on one line (the offsets
# move a merged end by less than EDGE_PAD over a kilometre).
LINE_ANGLE_TOL = 1e-9  # rad
LINE_OFFSET_TOL = 1e-7  # m
MESH_SUFFIXES = (".ply", ".obj", ".glb", ".stl")
# What trimesh's readers raise on a damaged or foreign file (it has no exception type of its own).
_READ_ERRORS = (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError, EOFError, struct.error)


@dataclass(frozen=True)
class MeshData:
    """Triangles as plain arrays: vertices (n, 3) in metres, faces (m, 3) vertex indices."""

    vertices: np.ndarray
    faces: np.ndarray


def load_mesh(path: str | Path) -> MeshData:
    """The mesh's triangles (every geometry of a scene file, placed); SceneError (one line) when
    it cannot be read or holds no triangle."""
    import trimesh

    path = Path(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise SceneError(f"{path}: not a mesh file (expected {', '.join(MESH_SUFFIXES)})")
    if not path.is_file():
        raise SceneError(f"{path}: no such mesh file")
    try:
        # process=False: no vertex merging or validation copies, which slicing does not need
        loaded = trimesh.load(str(path), process=False, maintain_order=True)
        parts = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    except _READ_ERRORS as e:
        raise SceneError(f"{path}: cannot read mesh ({type(e).__name__}: {e})".splitlines()[0]) from None
    mesh = _stack([p for p in parts if isinstance(p, trimesh.Trimesh)])
    if len(mesh.faces) == 0:
        raise SceneError(f"{path}: mesh has no triangles")
    return mesh


def _stack(parts: list[Any]) -> MeshData:
    verts, faces, base = [], [], 0
    for p in parts:
        v = np.asarray(p.vertices, dtype=float).view(np.ndarray).reshape(-1, 3)
        f = np.asarray(p.faces, dtype=np.int64).view(np.ndarray).reshape(-1, 3)
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    if not verts:
        return MeshData(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    return MeshData(np.concatenate(verts), np.concatenate(faces))


def slab_triangles(mesh: Any, floor: float, height: float) -> np.ndarray:
    """Triangles (n, 3, 3) of the mesh clipped to the slab above `floor` (robot height band).

    Only the faces that cross a slab plane are cut (trimesh's plane slice, once per plane);
    the others are kept or dropped whole, which keeps a large mesh cheap.
    """
    lo, hi = floor + FLOOR_CLEARANCE, floor + height
    verts = np.asarray(mesh.vertices, dtype=float).view(np.ndarray)  # plain arrays: no trimesh hashing
    faces = np.asarray(mesh.faces, dtype=np.int64).view(np.ndarray)
    if hi <= lo or len(faces) == 0:
        return np.zeros((0, 3, 3))
    fz = verts[:, 2][faces]
    zmin = np.minimum(np.minimum(fz[:, 0], fz[:, 1]), fz[:, 2])
    zmax = np.maximum(np.maximum(fz[:, 0], fz[:, 1]), fz[:, 2])
    inside = (zmin >= lo) & (zmax <= hi)
    crossing = ~inside & (zmax >= lo) & (zmin <= hi)
    kept = verts[faces[inside]]
    if not crossing.any():
        return kept
    return np.concatenate([kept, _cut(verts, faces[crossing], lo, hi)])


def _cut(verts: np.ndarray, faces: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The faces cut by the two slab planes (trimesh's plane slice, on just these faces)."""
    import trimesh
    from trimesh.intersections import slice_mesh_plane

    used, local = np.unique(faces, return_inverse=True)
    part = trimesh.Trimesh(vertices=verts[used], faces=local.reshape(-1, 3), process=False)
    part = slice_mesh_plane(part, [0.0, 0.0, 1.0], [0.0, 0.0, lo])
    if len(part.faces):
        part = slice_mesh_plane(part, [0.0, 0.0, -1.0], [0.0, 0.0, hi])
    v, f = np.asarray(part.vertices).view(np.ndarray), np.asarray(part.faces).view(np.ndarray)
    return v[f].reshape(-1, 3, 3)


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
        segs = merge_collinear(_segments(xy[~flat]))
        pieces.append(shapely.buffer(shapely.multilinestrings(segs), EDGE_PAD, quad_segs=2))
    merged = shapely.union_all(pieces)
    return [g for g in shapely.get_parts(merged) if isinstance(g, Polygon) and not g.is_empty]


def _segments(xy: np.ndarray) -> np.ndarray:
    """The longest side of each degenerate projected triangle: (m, 2, 2), none of zero length."""
    sides = np.stack([xy[:, [0, 1]], xy[:, [1, 2]], xy[:, [2, 0]]], axis=1)  # (n, 3, 2, 2)
    length = np.linalg.norm(sides[:, :, 1] - sides[:, :, 0], axis=2)
    best = np.argmax(length, axis=1)
    keep = length[np.arange(len(xy)), best] > 0
    return sides[np.arange(len(xy)), best][keep]


def merge_collinear(seg: np.ndarray) -> np.ndarray:
    """Segments on one line that overlap or touch become one: a wall's many faces project to
    many overlapping pieces of the same line, which would make the union slow."""
    if len(seg) == 0:
        return seg
    d = seg[:, 1] - seg[:, 0]
    theta = np.mod(np.arctan2(d[:, 1], d[:, 0]), np.pi)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    offset = np.einsum("ij,ij->i", seg[:, 0], n)
    t0, t1 = np.einsum("ij,ij->i", seg[:, 0], u), np.einsum("ij,ij->i", seg[:, 1], u)
    t0, t1 = np.minimum(t0, t1), np.maximum(t0, t1)
    key_a, key_c = np.round(theta / LINE_ANGLE_TOL).astype(np.int64), np.round(offset / LINE_OFFSET_TOL).astype(np.int64)
    order = np.lexsort((t0, key_c, key_a))
    key_a, key_c, t0, t1 = key_a[order], key_c[order], t0[order], t1[order]
    group = np.r_[0, np.cumsum((np.diff(key_a) != 0) | (np.diff(key_c) != 0))]
    # One running maximum across all groups: shift each group far beyond the previous one.
    span = float(t1.max() - t0.min()) + 1.0
    s0, s1 = t0 - t0.min() + group * span, t1 - t0.min() + group * span
    reach = np.maximum.accumulate(s1)
    start = np.r_[True, s0[1:] > reach[:-1]]
    first = np.flatnonzero(start)
    lo, hi = t0[first], np.maximum.reduceat(t1, first)
    uu, nn, cc = u[order][first], n[order][first], offset[order][first]
    a = uu * lo[:, None] + nn * cc[:, None]
    b = uu * hi[:, None] + nn * cc[:, None]
    return np.stack([a, b], axis=1)


def tiles(polygons: list[Polygon], size: float = TILE) -> list[Polygon]:
    """The polygons cut along a grid of `size`: one wall network becomes many local pieces, so
    a query near the robot meets (and grows by the robot radius) only what is near it."""
    out: list[Polygon] = []
    for poly in polygons:
        x0, y0, x1, y1 = poly.bounds
        if x1 - x0 <= size and y1 - y0 <= size:
            out.append(poly)
            continue
        gx, gy = np.meshgrid(np.arange(np.floor(x0 / size), np.ceil(x1 / size)), np.arange(np.floor(y0 / size), np.ceil(y1 / size)))
        cells = shapely.box(gx.ravel() * size, gy.ravel() * size, (gx.ravel() + 1) * size, (gy.ravel() + 1) * size)
        cut = shapely.intersection(poly, cells[shapely.intersects(poly, cells)])
        out.extend(g for g in shapely.get_parts(cut) if isinstance(g, Polygon) and g.area > 0)
    return out


def mesh_footprint(path: str | Path, floor: float, height: float) -> list[Polygon]:
    """Read the mesh at `path` and return its obstacle polygons for a robot of `height`, cut
    into tiles."""
    return tiles(project(slab_triangles(load_mesh(path), floor, height)))
