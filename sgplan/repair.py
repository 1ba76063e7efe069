"""Plan repair: a plan part done, in a scene that changed under it (docs/changing-world.md).

The progress is the plan's first K motion steps replayed on the problem's scene as it was; the
new problem is the problem on the new scene with that progress, ids carried over by name. Then,
in order, the first attempt that gives a verified plan answers: (a) the remaining steps as they
are (no planner call, no refinement); (b) the remaining actions refined again on the new scene
(the same skeleton, new motion; no planner call); (c) a new solve from the progress that refines
the remaining actions before any skeleton of its own, so that the new plan stays close.
"""

from __future__ import annotations

import difflib
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from sgplan.compile.actions import spec_of
from sgplan.compile.names import START_POSE
from sgplan.errors import InputError
from sgplan.goals import PREDICATES, atoms_of, ground_goal
from sgplan.plan import Action, FollowPath, MotionStep, Plan, path_length
from sgplan.problem import Problem, Progress, scene_as_seen, with_obstacles_of
from sgplan.progress import history, moved_robot
from sgplan.scene.model import SceneGraph
from sgplan.untouched import untouched
from sgplan.verify import History, Verdict, verify_plan

if TYPE_CHECKING:
    from sgplan.motion import SceneContext
    from sgplan.solve import SolveOptions
    from sgplan.task import TaskPlanner

XY = tuple[float, float]
MOVE_THRESHOLD = 0.5  # m: an object put down that the new scene shows this far from the old one was moved since
NEAREST = 3  # same-label candidates named for an id the new scene lost


@dataclass(frozen=True)
class Repaired:
    """`plan`: an `sgplan-plan/1` plan for what remains, with its `repair` record; `problem`:
    the new problem (the new scene, the progress, the robot where it stands now)."""

    plan: Plan
    problem: Problem


@dataclass(frozen=True)
class _Rest:
    """The plan's remaining actions, and their motion steps (one tuple per action)."""

    actions: tuple[Action, ...]
    steps: tuple[tuple[MotionStep, ...], ...]
    pose: str  # the pose symbol the robot stands at after the done steps (the start pose if none)
    last_move: Action | None  # the done move that reached it


def repair(problem: Problem, plan: Plan, done: int, *, scene: SceneGraph | None = None, at: XY | None = None,
           options: SolveOptions | None = None, context: SceneContext | None = None,
           task_planner: TaskPlanner | None = None, verified: bool = False) -> Repaired:
    """Repair `plan`, whose first `done` motion steps were executed on `problem`'s scene, for
    `scene` (the new scene as the problem sees it, with the mesh's obstacles if it has one;
    default: the problem's files read again). `at`: where the robot stands now, in the new
    scene's frame. `context`: the new scene's `SceneContext`, kept warm by the caller.
    `verified`: the caller knows `plan` verifies on `problem` (it was solved or repaired for it):
    then a change that none of the remaining steps can meet keeps them without replaying them
    (`sgplan.untouched`)."""
    t0 = time.perf_counter()
    old_ctx = context if context is not None and context.fits(problem.scene, problem.robot) else None
    # executed: what it did counts, not whether it may; every visit is recorded (the new problem's
    # progress is the replay's, as `sgplan progress` writes it), not only those the goal sees
    h = history(problem, plan, done, old_ctx, judge=False)
    new_scene = scene_as_seen(problem) if scene is None else with_obstacles_of(problem, scene)
    new = carried_over(problem, new_scene, h, at)
    rest = remaining(plan, done, problem.domain)
    ctx = context if context is not None and context.fits(new.scene, new.robot) else None
    motion = tuple(s for ss in rest.steps for s in ss)
    if verified and untouched(problem, new, motion, h.position):
        return Repaired(_kept(rest, done, t0, "no change meets the remaining steps, which verified on the old scene"), new)
    verdict = verify_plan(Plan("solved", rest.actions, motion), new, context=ctx)
    if verdict.valid:
        return Repaired(_kept(rest, done, t0), new)
    broken = _broken(verdict, rest, done)
    return Repaired(_anew(new, rest, done, broken, t0, options, ctx, task_planner), new)


def carried_over(problem: Problem, scene: SceneGraph, h: History, at: XY | None) -> Problem:
    """`problem` on `scene` after the history `h`, ids carried over by name. What the new scene
    lost drops out of the progress and of the suspicious, movable and home lists; a goal that
    names a lost id is an InputError naming it and its nearest same-label candidates."""
    _check_goal_ids(problem, scene)
    objs, places = scene.object_index, scene.place_index
    if h.holding is not None and h.holding not in objs:
        raise InputError(f"the robot holds object {h.holding!r}, which the new scene does not have")
    placed = {o: xy for o, xy in h.placed.items() if o in objs and not _seen(problem.scene, scene, o, xy)}
    progress = Progress(visited=tuple(p for p in h.visited if p in places), inspected=tuple(o for o in h.safe if o in objs),
                        holding=h.holding, placed=placed, reported=h.reported)
    return replace(problem, scene=scene, robot=moved_robot(problem.robot, at if at is not None else h.position), progress=progress,
                   suspicious={o: r for o, r in problem.suspicious.items() if o in objs},
                   movable=tuple(o for o in problem.movable if o in objs), home=tuple(p for p in problem.home if p in places))


def _seen(old: SceneGraph, new: SceneGraph, oid: str, put: XY) -> bool:
    """Whether the new scene knows where object `oid`, put down at `put`, is now: the old scene
    already showed it there (perception tracks it, so the new one is right even after a loop
    closure moved every position), or the new one shows it moved since (a person moved it, or
    perception saw it again). Else the new scene still has it where it was picked: `put` holds."""
    if oid not in old.object_index:
        return True
    was = old.object_index[oid].xy
    return math.dist(was, put) <= MOVE_THRESHOLD or math.dist(was, new.object_index[oid].xy) > MOVE_THRESHOLD


def _check_goal_ids(problem: Problem, scene: SceneGraph) -> None:
    indexes = {"place": scene.place_index, "object": scene.object_index, "region": scene.region_index}
    for a in atoms_of(ground_goal(problem.goal, problem.scene, problem.suspicious)):
        for kind, v in zip(PREDICATES[a.pred], a.args):
            if kind in indexes and v not in indexes[kind]:
                raise InputError(f"the goal names {kind} {v!r}, which the new scene does not have; {_nearest(problem.scene, scene, kind, v)}")


def _nearest(old: SceneGraph, new: SceneGraph, kind: str, oid: str) -> str:
    """The same-label ids of the new scene nearest the lost id's last known position."""
    if kind == "object":
        label, where = old.object_index[oid].label, old.object_index[oid].xy
        cands = [(math.dist(where, o.xy), o.id) for o in new.objects if o.label == label]
        what = f"{label!r} objects"
    elif kind == "place":
        label, where = old.place_index[oid].terrain, old.place_index[oid].centroid
        cands = [(math.dist(where, p.centroid), p.id) for p in new.places if p.terrain == label]
        what = f"places of terrain {label!r}"
    else:
        label = old.region_index[oid].label
        cands = [(0.0, r.id) for r in new.regions if r.label == label]
        return f"regions labelled {label!r}: {', '.join(i for _d, i in cands[:NEAREST]) or 'none'}"
    near = sorted(cands)[:NEAREST]
    return f"nearest {what}: {', '.join(f'{i} ({d:.2g} m)' for d, i in near) if near else 'none'}"


def align(actions: Sequence[Action], motion: Sequence[MotionStep], domain: str) -> list[tuple[int, int]] | None:
    """Each action's span [start, end) of motion steps: a move owns the FollowPath that follows
    it, if any (a move of no length has none), every other action the one step it yields; None
    when the actions and steps do not match (a plan not made by sgplan)."""
    encoding = "relaxed" if any(a.name.lower().startswith("moverelaxed") for a in actions) else "direct"
    spans, i = [], 0
    for a in actions:
        try:
            spec = spec_of(a.name, domain, encoding)
        except InputError:
            return None
        if spec.is_move:
            n = 1 if i < len(motion) and isinstance(motion[i], FollowPath) else 0
        elif spec.yields is None:
            n = 0
        elif i < len(motion) and isinstance(motion[i], spec.yields):
            n = 1
        else:
            return None
        spans.append((i, i + n))
        i += n
    return spans if i == len(motion) else None


def remaining(plan: Plan, done: int, domain: str) -> _Rest:
    """The actions not yet done after `done` motion steps; a plan whose actions cannot be
    matched with its steps has none (only its steps are kept or not)."""
    spans = align(plan.actions, plan.motion, domain)
    if spans is None:
        return _Rest((), (tuple(plan.motion[done:]),) if done < len(plan.motion) else (), START_POSE, None)
    first = next((k for k, (a, b) in enumerate(spans) if not (b <= done and a < done)), len(spans))
    pose, last = START_POSE, None
    for a in plan.actions[:first]:
        spec = spec_of(a.name, domain, _encoding(plan.actions))
        if spec.is_move and spec.target is not None:
            pose, last = a.args[spec.target], a
    return _Rest(plan.actions[first:], tuple(tuple(plan.motion[a:b]) for a, b in spans[first:]), pose, last)


def _encoding(actions: Sequence[Action]) -> str:
    return "relaxed" if any(a.name.lower().startswith("moverelaxed") for a in actions) else "direct"


def _kept(rest: _Rest, done: int, t0: float, why: str = "the remaining steps still verify on the new scene") -> Plan:
    motion = tuple(s for ss in rest.steps for s in ss)
    stats = {"time_total": round(time.perf_counter() - t0, 4), "planner_calls": 0, "path_length": round(path_length(motion), 3)}
    record = {"done": done, "kept": len(rest.actions), "refined": 0, "replanned": False, "first_broken": None, "reason": why}
    return Plan("solved", rest.actions, motion, stats, "the remaining steps still hold", repair=record)


def _broken(verdict: Verdict, rest: _Rest, done: int) -> tuple[int | None, str]:
    """The first remaining step (numbered in the whole plan) that no longer verifies, and why."""
    return (None if verdict.step is None else done + verdict.step), verdict.violation or "the goal is not met"


def restarted(rest: _Rest, domain: str) -> tuple[Action, ...]:
    """The remaining actions as a skeleton from the start pose: the robot's pose symbol becomes
    the start pose up to the first move; when they begin with an action at that pose (inspect,
    put down), the done move that reached it comes first again, from the start pose."""
    if not rest.actions:
        return ()
    acts = list(rest.actions)
    enc = _encoding(acts + ([rest.last_move] if rest.last_move else []))
    if not spec_of(acts[0].name, domain, enc).is_move and rest.last_move is not None:
        acts.insert(0, rest.last_move)
    out = []
    for k, a in enumerate(acts):
        spec = spec_of(a.name, domain, enc)
        if spec.is_move:
            args = list(a.args)
            if spec.source is not None:
                args[spec.source] = START_POSE
            out.append(Action(a.name, tuple(args)))
            out.extend(acts[k + 1:])
            break
        out.append(Action(a.name, tuple(START_POSE if x == rest.pose else x for x in a.args)))
    return tuple(out)


def _anew(new: Problem, rest: _Rest, done: int, broken: tuple[int | None, str], t0: float, options: SolveOptions | None,
          ctx: SceneContext | None, task_planner: TaskPlanner | None) -> Plan:
    """(b) the remaining actions refined again, else (c) a new solve that tries them first."""
    from sgplan.solve import SolveOptions, solve
    from sgplan.solve.solver import refine_skeleton

    opts = options or SolveOptions()
    skeleton = restarted(rest, new.domain)
    got = refine_skeleton(new, skeleton, opts, ctx) if skeleton else None
    replanned = got is None
    if got is None:
        got = solve(new, replace(opts, encoding=_encoding(skeleton) if skeleton else opts.encoding), task_planner=task_planner,
                    context=ctx, first=skeleton)
    plan = got.plan
    kept, refined = _compare(rest, plan, new.domain)
    record = {"done": done, "kept": kept, "refined": refined, "replanned": replanned, "first_broken": broken[0], "reason": broken[1]}
    stats: dict[str, Any] = {**plan.stats, "time_total": round(time.perf_counter() - t0, 4)}
    return replace(plan, stats=stats, repair=record)


def _compare(rest: _Rest, plan: Plan, domain: str) -> tuple[int, int]:
    """How many of the old remaining actions the new plan has with the same motion (kept) and
    with new motion (refined), matched in order by name and arguments (the start pose aside)."""
    if plan.status != "solved" or not rest.actions:
        return 0, 0
    spans = align(plan.actions, plan.motion, domain)
    if spans is None:
        return 0, 0
    here = {START_POSE, rest.pose.lower()}  # the first move leaves from the start pose now

    def key(a: Action) -> tuple[str, tuple[str, ...]]:
        return a.name.lower(), tuple(x.lower() for x in a.args if x.lower() not in here)

    old, new = [key(a) for a in rest.actions], [key(a) for a in plan.actions]
    kept = refined = 0
    for m in difflib.SequenceMatcher(None, old, new, autojunk=False).get_matching_blocks():
        for j in range(m.size):
            a, b = spans[m.b + j]
            same = rest.steps[m.a + j] == tuple(plan.motion[a:b])
            kept, refined = kept + same, refined + (not same)
    return kept, refined
