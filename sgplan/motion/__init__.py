"""Motion planning in a scene graph: place-graph A* (mid level), shortcut polylines with OMPL
repair (low level), blocking feedback for the incremental solver, and pose streams.

The names below are imported from their modules on first use, so that importing one module of
the package (`sgplan.motion.starts` for `--start ID`, the context for a bench trial) loads no planner."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sgplan.motion.context import SceneContext
    from sgplan.motion.places import PlaceIndex, place_path
    from sgplan.motion.planner import MotionPlanner, MotionResult
    from sgplan.motion.streams import (
        Draw,
        clear_of_placed,
        grasp_poses,
        inspection_poses,
        placed_obstacles,
        placements,
        sample_poses_in_place,
    )

_MODULE_OF = {
    "SceneContext": "context",
    "PlaceIndex": "places",
    "place_path": "places",
    "MotionPlanner": "planner",
    "MotionResult": "planner",
    **dict.fromkeys(("Draw", "clear_of_placed", "grasp_poses", "inspection_poses", "placed_obstacles", "placements",
                     "sample_poses_in_place"), "streams"),
}

__all__ = [
    "Draw",
    "MotionPlanner",
    "MotionResult",
    "PlaceIndex",
    "SceneContext",
    "clear_of_placed",
    "grasp_poses",
    "inspection_poses",
    "place_path",
    "placed_obstacles",
    "placements",
    "sample_poses_in_place",
]


def __getattr__(name: str) -> Any:
    if name not in _MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"sgplan.motion.{_MODULE_OF[name]}"), name)
