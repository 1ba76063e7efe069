"""Whether a scene change leaves a plan's remaining steps alone: the shortcut of repair's first
attempt for a plan known to verify on the old scene (a session's held plans).

A plan that verifies on the old problem still verifies, from the same state after its done steps,
on a new scene whose changes none of its remaining steps can meet: every added, moved or changed
object stands (with its clearance, and its hazard disk while suspicious and not inspected) clear
of the remaining paths, every removed or changed place is clear of them in both its shapes, no
object the remaining steps or the goal name changed, no place the goal or a report reads changed,
the goal reads the same over both scenes and names no region. Anything
nearer, or anything this test does not look at (a put-down step, a new start), gives False: the
caller verifies the remaining steps in full then. So the answer never differs from the verifier's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry import Point
from shapely.geometry.base import BaseGeometry

from sgplan.goals import REGION_ATOMS, atoms_of, ground_goal, objects_of, places_of
from sgplan.plan import FollowPath, InspectObject, MotionStep, Pick, PlaceObject
from sgplan.problem import Problem
from sgplan.scene.diff import diff_scenes
from sgplan.space import object_obstacle

XY = tuple[float, float]
SLACK = 1e-3  # m beyond every clearance: nearer than this counts as touching (then the verifier decides)


def untouched(old: Problem, new: Problem, motion: Sequence[MotionStep], at: XY) -> bool:
    """Whether no change from `old.scene` to `new.scene` can meet `motion` (the remaining steps,
    from `at`, where the done steps left the robot in `old`), so that they verify on `new` as
    they did on `old` from there."""
    if new.robot.start_xy != at or any(isinstance(m, PlaceObject) for m in motion):
        return False
    goal = ground_goal(old.goal, old.scene, old.suspicious)
    if any(a.pred in REGION_ATOMS for a in atoms_of(goal)) or ground_goal(new.goal, new.scene, new.suspicious) != goal:
        return False  # a region's places, or a quantifier's labels, may have changed
    d = diff_scenes(old.scene, new.scene, 0.0, tolerance=0.0)  # every move and every vertex counts
    if d.regions.added or d.regions.removed or d.regions.changed:
        return False
    touched = d.touched_objects()
    named = {m.object for m in motion if isinstance(m, (InspectObject, Pick))} | set(objects_of(goal))
    if touched & named or touched & set(new.progress.placed) or set(old.progress.placed) - set(new.progress.placed):
        return False
    route = _route(motion, at)
    places = {c.id for c in d.places.changed} | set(d.places.removed)
    if places & ({*places_of(goal), *old.home}):  # ObjectAtPlace, or a report, reads those polygons
        return False
    return _clear_of_objects(new, touched, route) and _clear_of_places(old, new, places, route)


def _route(motion: Sequence[MotionStep], at: XY) -> BaseGeometry:
    """Every point the remaining steps put the robot's centre on: the paths, and the start."""
    lines = [shapely.linestrings(m.path) for m in motion if isinstance(m, FollowPath) and len(m.path) > 1]
    return shapely.union_all([Point(at), *lines])


def _clear_of_objects(new: Problem, ids: set[str] | frozenset[str], route: BaseGeometry) -> bool:
    """Whether every touched object the new scene has keeps its clearance (and its hazard) from the route."""
    hazards = new.hazards
    for oid in sorted(ids):
        obj = new.scene.object_index.get(oid)
        if obj is None:  # removed: only frees space (none of the named objects: checked before)
            continue
        ob = object_obstacle(obj, new.robot)
        if ob is not None and shapely.distance(route, ob.shape) <= ob.radius + SLACK:
            return False
        if oid in hazards and shapely.distance(route, Point(obj.xy)) <= hazards[oid] + SLACK:
            return False
    return True


def _clear_of_places(old: Problem, new: Problem, ids: set[str], route: BaseGeometry) -> bool:
    """Whether every removed or changed place, as it was and as it is, stays off the route (its
    free space and its visits unchanged); added places only add free space and visits of places
    no goal names (the goal's ids are the old scene's)."""
    shapes = [s.place_index[p].polygon for s in (old.scene, new.scene) for p in ids if p in s.place_index]
    if not shapes:
        return True
    return not bool(np.any(shapely.dwithin(np.array(shapes, dtype=object), route, SLACK)))
