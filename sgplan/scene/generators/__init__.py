"""Procedural scene generators: `generate(kind, seed, size)` returns a SceneGraph.

Each kind lives in its own module and is imported on use. Every generator draws from a
`numpy.random.default_rng(seed)` of its own, so the same seed gives the same scene (and, through
the native writer, the same bytes).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from sgplan.errors import InputError

if TYPE_CHECKING:  # the model (numpy, shapely) is imported by the generator modules, on use
    from sgplan.scene.model import SceneGraph

KINDS = ("alley", "grid", "office", "city", "kitti")
MESH_KINDS = ("office", "city")  # the kinds whose module has `mesh(scene)`


def generate(kind: str, seed: int = 0, size: int | None = None) -> SceneGraph:
    """Build the scene of `kind`; `size` is the side length of `grid` and the junctions per side of `kitti` (others ignore it)."""
    if kind not in KINDS:
        raise InputError(f"unknown scene kind {kind!r} (known: {', '.join(KINDS)})")
    if size is not None and size < 1:
        raise InputError(f"--size must be at least 1, got {size}")
    module = importlib.import_module(f"sgplan.scene.generators.{kind}")
    return module.generate(seed, size)


def generate_mesh(kind: str, scene: SceneGraph):  # type: ignore[no-untyped-def]
    """The trimesh of the walls / buildings of a scene that `generate(kind, ...)` built."""
    if kind not in MESH_KINDS:
        raise InputError(f"kind {kind!r} has no mesh (only {', '.join(MESH_KINDS)})")
    return importlib.import_module(f"sgplan.scene.generators.{kind}").mesh(scene)


__all__ = ["KINDS", "MESH_KINDS", "generate", "generate_mesh"]
