"""Poses that no arrangement of the movable objects frees, found when a skeleton first fails.

A skeleton may fail long before it reaches the pose that makes the goal impossible: mp3d's O264
stands enclosed by three objects, and skeleton after skeleton failed at setting those down, while
its put region in the goal place was empty with every movable object gone (docs/learning.md has
what that cost before). So after a failure the solver asks, for the poses that matter most, whether they
are free in the relaxed state where every movable object is out of the way and no hazard is left
(`sgplan.motion.streams.pose_cover`'s first test), which every reachable state is a part of:
- the grasp pose of every object of the task: with none free, the object never moves, and so
  stays where it stands for every other test (a fixed object);
- the put poses the goal asks for, with those unmovable objects in place.
An empty relaxed region is a proof (`PoseCover.dead`, not `sampled`), learnt as the refinement's
own proved `no_pose` facts are, so the task level proves the task unsolvable at once when the goal
needs such a pose.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from typing import Any

from shapely.geometry import Point

from sgplan.compile import CompiledTask, PoseSymbol
from sgplan.goals import goal_puts
from sgplan.motion import regions
from sgplan.motion.streams import PoseCover, free_part, pose_cover, pose_region, put_region_of
from sgplan.problem import Problem
from sgplan.solve.refine import RefineOutcome


def never_free(problem: Problem, task: CompiledTask, cache: dict[tuple, Any], outcome: RefineOutcome) -> dict[str, PoseCover]:
    """The task's grasp poses, the put poses its goal asks for, and the put poses of the objects
    and into the places of the outcome's proved dead put poses (a place too small for one object
    is often too small for the others, and an object too large for one place for the next: mp3d
    learnt six such poses one per skeleton), that are not free in the relaxed state (each tested
    once per solve: `cache` is the solve's region cache)."""
    if problem.progress.holding or problem.progress.placed:
        return {}  # objects stand where the scene does not say: the regions below would not hold
    wanted = goal_puts(task.goal)
    dead = [task.poses[q] for q, c in outcome.no_pose if c.dead and not c.sampled and q in task.poses]
    objects = {s.object for s in dead if s.kind == "put"}
    places = {s.place for s in dead if s.kind == "put"}
    out: dict[str, PoseCover] = {}
    for name, sym in sorted(task.poses.items()):
        if sym.kind == "grasp" or (sym.kind == "put" and ((sym.object, sym.place) in wanted or sym.object in objects or sym.place in places)):
            cover = regions.memo(cache, ("never free", sym.kind, sym.object, sym.place), lambda s=sym: _relaxed(problem, s, cache))
            if cover is not None:
                out[name] = cover
    return out


def unmovable(problem: Problem, objects: Iterable[str], cache: dict[tuple, Any]) -> frozenset[str]:
    """The movable `objects` that no free robot position within reach ever serves."""
    return frozenset(o for o in objects if o in problem.movable and
                     regions.memo(cache, ("never free", "grasp", o, None), lambda o=o: _relaxed(problem, PoseSymbol("", "grasp", object=o), cache)))


def _relaxed(problem: Problem, sym: PoseSymbol, cache: dict[tuple, Any]) -> PoseCover | None:
    """Why `sym` has no free spot with every movable object (but the unmovable ones) out of the
    way and no hazard: a dead cover, or None when it has one."""
    p, every = problem, frozenset(problem.movable)
    if sym.kind == "grasp":
        assert sym.object is not None
        region = pose_region(p.scene, p.robot, "grasp", None, sym.object)
        free_of = lambda removed, _h: not free_part(p.scene, p.robot, region, carried=removed - {sym.object}).is_empty  # noqa: E731
    else:
        assert sym.object is not None and sym.place is not None
        held = p.scene.object(sym.object)
        region = p.scene.place(sym.place).polygon.buffer(Point(held.xy).hausdorff_distance(held.outline_at()) + p.robot.reach)
        near = {o.id for o in p.scene.objects_intersecting(region)} - {sym.object}
        stay = unmovable(p, sorted(near), cache)
        free_of = lambda removed, _h: not put_region_of(p.scene, p.robot, sym.object, sym.place, hazards={}, held=removed - stay,  # type: ignore[arg-type]  # noqa: E731
                                                         placed={}, cache=cache).region.is_empty
    if region is None:
        return None
    cover = pose_cover(p.scene, p.robot, free_of, region, every, frozenset(), {})
    if not cover.dead:
        return None
    keep = every - unmovable(p, cover.objects, cache) if sym.kind == "put" else every - {sym.object}
    objects = tuple(o for o in cover.objects if o not in keep)  # what stays: the fixed objects, and those nothing picks
    return replace(cover, objects=objects, stays=tuple(sorted(o for o in objects if o in every)))


def with_never_free(outcome: RefineOutcome, covers: dict[str, PoseCover]) -> RefineOutcome:
    """`outcome` with the relaxed proofs joined to its own `no_pose` facts; a proof replaces
    what the refinement said of the same pose (objects to move, a guess, or a proof that does
    not name the objects nothing can pick)."""
    had = dict(outcome.no_pose)
    new = {q: c for q, c in covers.items() if q not in had or had[q].sampled or not had[q].dead or (c.stays and not had[q].stays)}
    if not new:
        return outcome
    return replace(outcome, dead_poses=outcome.dead_poses | frozenset(new), no_pose=tuple(sorted({**had, **new}.items())),
                   pose_blockers=frozenset((o, q) for o, q in outcome.pose_blockers if q not in new))
