"""What verification reads of a scene for one robot body and never changes: the places'
spatial tree and the static obstacles' (`SceneIndex`), kept across plans by a caller's context."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, TypeVar

import numpy as np
import shapely
from shapely.strtree import STRtree

from sgplan.scene.model import SceneGraph
from sgplan.space import Obstacle, Robot, scene_obstacles

T = TypeVar("T")


class Keeper(Protocol):
    """What the verifier asks of a caller's scene context (`sgplan.motion.SceneContext`): the
    context checked for a scene and body, and a structure built once and kept in it."""

    def check(self, scene: SceneGraph, robot: Robot) -> Keeper: ...

    def kept(self, key: str, build: Callable[[], T]) -> T: ...


class SceneIndex:
    """What verification reads of a scene for one robot body and never changes: the places'
    spatial tree and (on first use) the static obstacles' (objects at their scene positions,
    the mesh). Built per verification, or kept in a `SceneContext` by a caller that verifies
    many plans on one scene (most of a cold verification's set-up)."""

    def __init__(self, scene: SceneGraph, robot: Robot | None) -> None:
        self.scene, self.robot = scene, robot
        self.polys = scene.polygons  # the scene's own array and tree: built once per scene
        self.trav = scene.traversable_mask  # the scene's own, read-only: built once per scene
        self.tree = scene.place_tree
        # per place, learnt on first use: 1 convex (clipped in numpy), 0 not (GEOS), -1 unknown
        self.convex = np.full(len(scene.places), -1, dtype=np.int8)

    @property
    def pos(self) -> dict[str, int]:
        """Place id -> index: the scene's own (the motion level's too), not a copy per index."""
        return self.scene.place_position

    @cached_property
    def obstacles(self) -> Static:
        assert self.robot is not None
        static = scene_obstacles(self.scene, self.robot)
        shapes = _shapes(static)
        clear = np.array([ob.radius for ob in static], dtype=float)
        return Static(static, shapes, clear, float(clear.max()) if len(static) else 0.0,
                       STRtree(shapes) if len(static) else None)

    @staticmethod
    def of(scene: SceneGraph, robot: Robot, context: Keeper | None) -> SceneIndex:
        if context is None:
            return SceneIndex(scene, robot)
        return context.check(scene, robot).kept("verify.SceneIndex", lambda: SceneIndex(scene, robot))


def _shapes(static: list[Obstacle]) -> np.ndarray:
    """Each obstacle's `shape`: its footprint, or the Point at its position, made in one call
    (one Point at a time is slow on thousands of objects)."""
    shapes = np.array([ob.footprint for ob in static] + [None], dtype=object)[:-1]  # never 2D
    bare = np.array([ob.footprint is None for ob in static], dtype=bool)
    if bare.any():
        shapes[bare] = shapely.points(np.array([ob.xy for ob in static], dtype=float).reshape(-1, 2)[bare])
    return shapes


@dataclass(frozen=True)
class Static:
    obstacles: list[Obstacle]
    shapes: np.ndarray
    clear: np.ndarray
    max_clear: float
    tree: STRtree | None
