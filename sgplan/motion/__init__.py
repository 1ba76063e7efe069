"""Motion planning in a scene graph: place-graph A* (mid level), shortcut polylines with OMPL
repair (low level), blocking feedback for the incremental solver, and pose streams."""

from sgplan.motion.places import PlaceIndex, place_path
from sgplan.motion.planner import MotionPlanner, MotionResult
from sgplan.motion.streams import inspection_poses, sample_poses_in_place

__all__ = [
    "MotionPlanner",
    "MotionResult",
    "PlaceIndex",
    "inspection_poses",
    "place_path",
    "sample_poses_in_place",
]
