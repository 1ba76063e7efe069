"""Motion planning in a scene graph: place-graph A* (mid level), shortcut polylines with OMPL
repair (low level), blocking feedback for the incremental solver, and pose streams."""

from sgplan.motion.context import SceneContext
from sgplan.motion.places import PlaceIndex, place_path
from sgplan.motion.planner import MotionPlanner, MotionResult
from sgplan.motion.streams import clear_of_placed, grasp_poses, inspection_poses, placed_obstacles, placements, sample_poses_in_place

__all__ = [
    "MotionPlanner",
    "MotionResult",
    "PlaceIndex",
    "SceneContext",
    "clear_of_placed",
    "grasp_poses",
    "inspection_poses",
    "placed_obstacles",
    "placements",
    "place_path",
    "sample_poses_in_place",
]
