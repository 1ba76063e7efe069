"""Whether a plan still holds on a changed scene: its remaining steps replayed on the new one.

`sgplan diff --plan` and the session's `update` answers ask this of a plan; the verifier
decides, so "still valid" means exactly what `sgplan validate` means on the new scene.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from sgplan.errors import InputError

if TYPE_CHECKING:
    from sgplan.motion.context import SceneContext
    from sgplan.plan import Plan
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


__all__ = ["Affects", "on_scene", "plan_affects"]
