"""Whether a plan still holds on a changed scene: its remaining steps replayed on the new one.

`sgplan diff --plan` and the session's `update` answers ask this of a plan; the verifier
decides, so "still valid" means exactly what `sgplan validate` means on the new scene. `Touched`
says which plans an update cannot have affected (nothing it changed lies within reach of the
plan's path, and it names none of the ids the plan or its problem names), so that a session
holding many plans verifies again only those that need it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from shapely.geometry import LineString, Point
from shapely.strtree import STRtree

from sgplan.errors import InputError
from sgplan.plan import FollowPath, InspectObject, Pick, PlaceObject

if TYPE_CHECKING:
    from sgplan.motion.context import SceneContext
    from sgplan.plan import Plan
    from sgplan.scene.diff import SceneDiff
    from sgplan.problem import Problem
    from sgplan.scene.model import SceneGraph


@dataclass(frozen=True)
class Affects:
    """`valid`: the remaining steps verify on the new scene; else the first step (counted in the
    whole plan) that does not, or None when every step runs but the goal is no longer met."""

    valid: bool
    first_broken: int | None
    reason: str

    def to_json(self) -> dict[str, Any]:
        return {"valid": self.valid, "first_broken": self.first_broken, "reason": self.reason}


def on_scene(problem: Problem, scene: SceneGraph) -> Problem:
    """`problem` on `scene` (its mesh obstacles kept: they come with the problem, not the
    scene); InputError when the problem no longer fits the scene (its start left the places)."""
    if scene is problem.scene:
        return problem
    mesh = problem.scene.mesh_obstacles
    if scene.mesh_obstacles is not mesh:  # a scene without them: the held context's own stays usable
        scene = scene.with_mesh_obstacles(mesh) if mesh or scene.mesh_obstacles else scene
    return replace(problem, scene=scene)


def remaining_affects(plan: Plan, problem: Problem, done: int, scene: SceneGraph) -> Affects:
    """Whether what remains of `plan` after its first `done` motion steps (executed on
    `problem`'s scene: `sgplan.progress.advance`) verifies on `scene`; steps counted in the whole plan."""
    if done == 0:
        return plan_affects(plan, problem, scene)
    from sgplan.progress import advance

    after = advance(problem, plan, done)
    a = plan_affects(replace(plan, motion=plan.motion[done:]), after, scene)
    return a if a.first_broken is None else replace(a, first_broken=a.first_broken + done)


def plan_affects(plan: Plan, problem: Problem, scene: SceneGraph, *, context: SceneContext | None = None) -> Affects:
    """Whether `plan` (what remains of it, from `problem`'s state) verifies on `scene`."""
    from sgplan.verify import verify_plan

    if plan.status != "solved":
        return Affects(False, None, f"the plan's status is {plan.status!r}")
    try:
        v = verify_plan(plan, on_scene(problem, scene), context=context)
    except InputError as e:  # the problem or its goal no longer fits the scene: nothing of the plan runs
        return Affects(False, 0 if plan.motion else None, str(e))
    if v.valid:
        return Affects(True, None, "the remaining steps verify on the new scene")
    if v.violation is None:
        return Affects(False, None, "every remaining step runs, but the goal is not met")
    return Affects(False, v.step, v.violation)


SLACK = 1.0  # metres beyond the farthest a step reaches (inspection, hazard, clearance): margins and tolerances


@dataclass(frozen=True)
class Touched:
    """What an update changed: the ids of the nodes added, removed or changed (objects moved by
    any distance), and their outlines, old and new (objects' areas, places' polygons), in a tree."""

    ids: frozenset[str]
    tree: STRtree | None
    everything: bool = False  # regions changed: a goal's region atoms may mean other places

    @classmethod
    def of(cls, old: SceneGraph, new: SceneGraph, exact: SceneDiff) -> Touched:
        """From `exact`, the diff of `old` and `new` at move threshold and tolerance 0."""
        objs = exact.touched_objects()
        places = frozenset(exact.places.added) | frozenset(exact.places.removed) | {c.id for c in exact.places.changed}
        shapes = [s.object(i).outline_at() for s in (old, new) for i in objs if i in s.object_index]
        shapes += [s.place(i).polygon for s in (old, new) for i in places if i in s.place_index]
        return cls(objs | places, STRtree(shapes) if shapes else None, not exact.regions.empty)

    def may_break(self, plan: Plan, problem: Problem) -> bool:
        """False when the verdict of `plan` for `problem` cannot have changed: nothing changed
        within reach of its path, and it names no changed id."""
        if self.everything or self.ids & _named(plan, problem):
            return True
        if self.tree is None:
            return False
        r = problem.robot
        reach = r.radius + max(r.inspect_range, r.reach, max(problem.suspicious.values(), default=0.0)) + SLACK
        return len(self.tree.query(_trace(plan, problem), predicate="dwithin", distance=reach)) > 0


def _named(plan: Plan, problem: Problem) -> set[str]:
    """Every id the plan's steps or the problem's goal, hazards, hands and home name."""
    ids = set(re.findall(r"[^\s()]+", problem.goal)) | set(problem.suspicious) | set(problem.movable) | set(problem.home)
    return ids | {s.object for s in plan.motion if isinstance(s, (InspectObject, Pick, PlaceObject))}


def _trace(plan: Plan, problem: Problem) -> LineString | Point:
    """The robot's way: its start, every path point, where it stands to pick and place."""
    pts = [problem.robot.start_xy]
    for s in plan.motion:
        if isinstance(s, FollowPath):
            pts.extend(s.path)
        elif isinstance(s, (Pick, PlaceObject)) and s.robot is not None:
            pts.append(s.robot)
        if isinstance(s, PlaceObject):
            pts.append(s.position)
    return LineString(pts) if len(pts) > 1 else Point(pts[0])


__all__ = ["Affects", "Touched", "on_scene", "plan_affects", "remaining_affects"]
