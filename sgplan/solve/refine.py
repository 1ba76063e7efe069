"""Refinement: bind a task skeleton's optimistic poses and motions to concrete values.

Walks the skeleton in order with the obstacles of each moment (every suspicious object not yet
inspected is a hazard, including objects the task level does not know about), tries a few samples
per optimistic pose, and backtracks over earlier choices within a budget of motion queries. A
failed skeleton reports what it learnt, for the incremental object solver: blocking objects outside
the task, blocking objects inside it that were not yet safe, and motions that failed outright.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, replace
from typing import Any

from sgplan.compile import CompiledTask
from sgplan.motion import MotionPlanner, MotionResult
from sgplan.motion.streams import PoseCover
from sgplan.plan import FollowPath, InspectObject, MotionStep, Pick, PlaceObject, Report
from sgplan.problem import Problem
from sgplan.solve.binding import XY, Binding, Findings, Move, World, arg
from sgplan.solve.candidates import PoseCandidates
from sgplan.solve.lessons import Lessons
from sgplan.solve.segments import SegmentMotion
from sgplan.task import GroundAction

CERTAIN_FAILURES = frozenset({"blocked", "no place path"})


@dataclass(frozen=True)
class RefineOptions:
    samples: int = 3  # candidate values per optimistic pose occurrence
    budget: int = 60  # motion queries per skeleton beyond one per move, before it is given up
    seed: int = 0
    deadline: float = math.inf  # time.perf_counter() value; no motion query starts after it
    last: bool = False  # the largest sample count: a pose stream that gives nothing now is given up
    firm: frozenset[str] = frozenset()  # poses whose guesses were given up (they proved nothing): no more guesses on them


@dataclass(frozen=True)
class RefineOutcome:
    motion: tuple[MotionStep, ...] | None
    place_path: tuple[str, ...]
    new_objects: frozenset[str]  # blockers outside the task
    blocks: frozenset[tuple[str, str, str]]  # (blocker, q1, q2), blockers inside or outside the task
    failed_motions: frozenset[tuple[str, str]]
    blocked_outside: frozenset[tuple[str, str]]
    dead_poses: frozenset[str]  # poses no spot of which is free with only the fixed obstacles
    pose_blockers: frozenset[tuple[str, str]]  # (object, pose): it occupies every spot of the pose
    no_pose: tuple[tuple[str, PoseCover], ...]  # (pose, what covers it) for the two above
    failed_ends: tuple[tuple[tuple[str, str], tuple[XY, XY]], ...]  # a failed motion's last query's end points
    uncertain: bool  # a failure came from sampling or the motion planner's time, not geometry
    crowded: bool  # some pose had no candidate where objects the skeleton put down stand
    reason: str
    motion_calls: int
    ompl_calls: int
    time_mid: float
    time_low: float
    time_total: float


@dataclass
class _Refiner:
    """One refinement's depth-first search over candidate poses; its parts: the skeleton's
    fixed setting (`Binding`), the motion queries (`SegmentMotion`), the pose candidates
    (`PoseCandidates`) and what failures teach (`Lessons`), all writing one `Findings`."""

    bind: Binding
    motion: SegmentMotion
    poses: PoseCandidates
    lessons: Lessons
    budget: int
    deadline: float = math.inf  # time.perf_counter() value; no motion query starts after it

    @property
    def found(self) -> Findings:
        return self.lessons.found

    def run(self) -> tuple[tuple[MotionStep, ...], tuple[str, ...]] | None:
        # Depth-first over candidate poses with an explicit stack: direct-encoding skeletons
        # can have more moves than Python's recursion limit.
        problem = self.bind.problem
        pr = problem.progress  # the world as the progress left it
        start = World(safe=frozenset(pr.inspected), held=pr.holding, placed=tuple(pr.placed.items()))
        first = self._enter(0, problem.robot.start_xy, start, (), ())
        if not isinstance(first, Move):
            return first
        stack = [first]
        while stack:
            move = stack[-1]
            if move.tried == len(move.candidates):
                if self.lessons.conclude(move):
                    return None
                if not move.moved and move.blockers & set(problem.movable):
                    # Moving an object is a task-level decision: no other earlier pose makes
                    # the way through it free, so hand the Blocks fact to the solver now.
                    return None
                del stack[self.lessons.back_to(stack):]
                continue
            cand = move.candidates[move.tried]
            move.tried += 1
            if self._out_of_budget():
                return None
            nxt = self._try(move, cand)
            if nxt is None:
                continue
            if not isinstance(nxt, Move):
                return nxt
            stack.append(nxt)
        return None

    def _out_of_budget(self) -> bool:
        """Whether the motion queries or the time are spent (an uncertain failure)."""
        f = self.found
        if self.motion.calls >= self.budget:
            f.uncertain = True
            f.reason = f.reason or f"motion budget of {self.budget} queries spent"
            return True
        if time.perf_counter() >= self.deadline:
            f.uncertain = True
            f.reason = "time limit reached during refinement"
            return True
        return False

    def _try(self, move: Move, cand: XY) -> Move | tuple[tuple[MotionStep, ...], tuple[str, ...]] | None:
        """Drive to one candidate of a move: the next move, the bound skeleton, or None (it failed)."""
        res = self.motion.query(move, cand)
        if not res.ok:
            f = self.found
            f.reason = f"step {move.index + 1} {move.action}: {res.reason}"
            # "blocked" and "no place path" are facts of the geometry, unless only the sampled
            # poses are cut off from the rest of their places; the rest may be luck.
            f.uncertain |= res.reason not in CERTAIN_FAILURES or res.cut_off
            # An object cannot be made safe or moved before reaching the pose that serves it.
            own = {move.target.object} if move.target.kind in ("inspect", "grasp") else set()
            move.blockers |= set(res.blockers) - own
            return None
        move.moved = True
        step = (FollowPath(res.path),) if len(res.path) > 1 else ()
        places = move.places + res.places[1:] if move.places else res.places
        return self._enter(move.index + 1, cand, move.world, move.steps + step, places)

    def _enter(
        self, i: int, here: XY, world: World, steps: tuple[MotionStep, ...], places: tuple[str, ...]
    ) -> Move | tuple[tuple[MotionStep, ...], tuple[str, ...]]:
        """Apply the actions without choices from step i on; stop at the next move or the end."""
        skeleton, task = self.bind.skeleton, self.bind.task
        while i < len(skeleton) and not task.action(skeleton[i].name).is_move:
            world, step = self._act(skeleton[i], here, world)
            steps = steps + step
            i += 1
        if i == len(skeleton):
            return steps, places
        act = skeleton[i]
        target = task.poses[self.bind.action_target(act)]
        hazards = {o: r for o, r in self.bind.problem.suspicious.items() if o not in world.safe}
        cands = self.poses.for_move(target, here, hazards, world, i)
        return Move(i, here, world, steps, places, act, target, hazards, cands)

    def _act(self, act: GroundAction, here: XY, world: World) -> tuple[World, tuple[MotionStep, ...]]:
        """A non-move action's motion step (the kind the action table says it yields) and the
        world after it."""
        task = self.bind.task
        spec = task.action(act.name)
        if spec.yields is None:
            return world, ()
        obj = "" if spec.object is None else task.symbols.scene_id(arg(act, spec.object))
        make = {Report: self._report, InspectObject: self._inspect, Pick: self._pick, PlaceObject: self._put}
        return make[spec.yields](obj, here, world)

    def _report(self, obj: str, here: XY, world: World) -> tuple[World, tuple[MotionStep, ...]]:
        return world, (Report(),)  # the robot is at a home pose: report from there

    def _inspect(self, obj: str, here: XY, world: World) -> tuple[World, tuple[MotionStep, ...]]:
        return replace(world, safe=world.safe | {obj}), (InspectObject(obj),)

    def _pick(self, obj: str, here: XY, world: World) -> tuple[World, tuple[MotionStep, ...]]:
        return replace(world, held=obj), (Pick(obj, here),)

    def _put(self, obj: str, here: XY, world: World) -> tuple[World, tuple[MotionStep, ...]]:
        spot = self.poses.spots[(obj, here)]  # the robot stands at a placement pose, whose stream chose the spot
        return replace(world, held=None, placed=world.placed + ((obj, spot),)), (PlaceObject(obj, spot, here),)


def _refiner(skeleton: tuple[GroundAction, ...], task: CompiledTask, problem: Problem, planner: MotionPlanner,
             forbidden: frozenset[str], options: RefineOptions, cache: dict[tuple, MotionResult], regions: dict[tuple, Any]) -> _Refiner:
    bind = Binding(skeleton, task, problem, forbidden, options.samples, random.Random(options.seed), regions,
                   firm=options.firm, last=options.last)
    found = Findings()
    poses = PoseCandidates(bind, found)
    # Long skeletons (the direct encoding moves place by place) need one query per move at least.
    moves = sum(1 for a in skeleton if task.action(a.name).is_move)
    return _Refiner(bind, SegmentMotion(problem, planner, forbidden, cache), poses, Lessons(bind, found, poses),
                    options.budget + moves, deadline=options.deadline)


def refine(
    skeleton: tuple[GroundAction, ...],
    task: CompiledTask,
    problem: Problem,
    planner: MotionPlanner,
    forbidden: frozenset[str],
    options: RefineOptions = RefineOptions(),
    cache: dict[tuple, MotionResult] | None = None,
    regions: dict[tuple, Any] | None = None,
) -> RefineOutcome:
    """Bind `skeleton`; `cache` carries planned motions from one call to the next, `regions` the
    pose regions computed (one per pose and scene state)."""
    t0 = time.perf_counter()
    r = _refiner(skeleton, task, problem, planner, forbidden, options, {} if cache is None else cache, {} if regions is None else regions)
    found = r.run()
    steps, places = found if found is not None else (None, ())
    f, m = r.found, r.motion
    return RefineOutcome(
        motion=steps,
        place_path=places,
        new_objects=frozenset(f.new_objects),
        blocks=frozenset(f.blocks),
        failed_motions=frozenset(f.failed),
        blocked_outside=frozenset(f.outside),
        dead_poses=frozenset(q for q, c in f.no_pose.items() if c.dead),
        pose_blockers=frozenset((o, q) for q, c in f.no_pose.items() for o in c.blockers),
        no_pose=tuple(sorted(f.no_pose.items())),
        failed_ends=tuple(sorted(f.ends.items())),
        uncertain=f.uncertain,
        crowded=f.crowded,
        reason="" if steps is not None else (f.reason or "refinement budget spent"),
        motion_calls=m.calls,
        ompl_calls=m.ompl_calls,
        time_mid=m.time_mid,
        time_low=m.time_low,
        time_total=time.perf_counter() - t0,
    )
