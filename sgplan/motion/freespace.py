"""The free-space rules under their earlier name: they live in `sgplan.space` (a leaf the
verifier and the problem check share with the motion level); this module only re-exports them."""

from sgplan.space import (
    CONTACT,
    EPS,
    FORBIDDEN_PAD,
    MESH_PREFIX,
    QUAD_SEGS,
    Obstacle,
    Robot,
    _grown,
    coverage_union,
    disk,
    dissolved,
    grow_all,
    hazard_obstacles,
    in_hazard,
    mesh_obstacles,
    minus,
    object_obstacle,
    object_obstacles,
    obstacles_near,
    point_conflict,
    point_free,
    scene_obstacles,
    too_close,
    union_of,
    union_of_places,
)

__all__ = [
    "CONTACT", "EPS", "FORBIDDEN_PAD", "MESH_PREFIX", "QUAD_SEGS", "Obstacle", "Robot", "_grown", "coverage_union",
    "disk", "dissolved", "grow_all", "hazard_obstacles", "in_hazard", "mesh_obstacles", "minus", "object_obstacle",
    "object_obstacles", "obstacles_near", "point_conflict", "point_free", "scene_obstacles", "too_close", "union_of", "union_of_places",
]
