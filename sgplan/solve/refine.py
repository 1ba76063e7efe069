"""Refinement: bind a task skeleton's optimistic poses and motions to concrete values.

Walks the skeleton in order with the obstacles of each moment (every suspicious object not yet
inspected is a hazard, including objects the task level does not know about), tries a few samples
per optimistic pose, and backtracks over earlier choices within a budget of motion queries. A
failed skeleton reports what it learnt, for the incremental object solver: blocking objects outside
the task, blocking objects inside it that were not yet safe, and motions that failed outright.
"""

from __future__ import annotations

import random
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

from sgplan.compile import CompiledTask, PoseSymbol
from sgplan.motion import MotionPlanner, inspection_poses, sample_poses_in_place
from sgplan.plan import FollowPath, InspectObject, MotionStep
from sgplan.problem import Problem
from sgplan.task import GroundAction

XY = tuple[float, float]
CERTAIN_FAILURES = frozenset({"blocked", "no place path"})
MOVE_ACTIONS = frozenset({"moverelaxed", "moverelaxedtoinspect", "move", "movetoinspect"})


@dataclass(frozen=True)
class RefineOptions:
    samples: int = 3  # candidate values per optimistic pose occurrence
    budget: int = 60  # motion queries per skeleton beyond one per move, before it is given up
    seed: int = 0


@dataclass
class _Learnt:
    # Mutable scratch space of one refinement; frozen into a RefineOutcome at the end.
    new_objects: set[str] = field(default_factory=set)
    blocks: set[tuple[str, str, str]] = field(default_factory=set)
    failed: set[tuple[str, str]] = field(default_factory=set)
    outside: set[tuple[str, str]] = field(default_factory=set)  # motions blocked by objects not in the task
    calls: int = 0
    time_mid: float = 0.0
    time_low: float = 0.0
    ompl_calls: int = 0
    deepest: int = -1
    reason: str = ""
    uncertain: bool = False  # some failure may go away with more samples or planning time


@dataclass(frozen=True)
class RefineOutcome:
    motion: tuple[MotionStep, ...] | None
    place_path: tuple[str, ...]
    new_objects: frozenset[str]  # blockers outside the task
    blocks: frozenset[tuple[str, str, str]]  # (blocker, q1, q2), blockers inside or outside the task
    failed_motions: frozenset[tuple[str, str]]
    blocked_outside: frozenset[tuple[str, str]]
    uncertain: bool  # a failure came from sampling or the motion planner's time, not geometry
    reason: str
    motion_calls: int
    ompl_calls: int
    time_mid: float
    time_low: float
    time_total: float


def refine(
    skeleton: tuple[GroundAction, ...],
    task: CompiledTask,
    problem: Problem,
    planner: MotionPlanner,
    forbidden: frozenset[str],
    options: RefineOptions = RefineOptions(),
) -> RefineOutcome:
    t0 = time.perf_counter()
    rng = random.Random(options.seed)
    learnt = _Learnt()
    start: XY = problem.robot.start_xy
    # Long skeletons (the direct encoding moves place by place) need one query per move at least.
    moves = sum(1 for a in skeleton if a.name.lower() in MOVE_ACTIONS)
    options = RefineOptions(samples=options.samples, budget=options.budget + moves, seed=options.seed)
    result = _descend(0, start, frozenset(), (), (), skeleton, task, problem, planner, forbidden, options, rng, learnt)
    steps, places = result if result is not None else (None, ())
    return RefineOutcome(
        motion=steps,
        place_path=places,
        new_objects=frozenset(learnt.new_objects),
        blocks=frozenset(learnt.blocks),
        failed_motions=frozenset(learnt.failed),
        blocked_outside=frozenset(learnt.outside),
        uncertain=learnt.uncertain,
        reason="" if steps is not None else (learnt.reason or "refinement budget spent"),
        motion_calls=learnt.calls,
        ompl_calls=learnt.ompl_calls,
        time_mid=learnt.time_mid,
        time_low=learnt.time_low,
        time_total=time.perf_counter() - t0,
    )


def _hazards(problem: Problem, safe: frozenset[str]) -> Mapping[str, float]:
    return {o: r for o, r in problem.suspicious.items() if o not in safe}


def _candidates(
    sym: PoseSymbol, here: XY, problem: Problem, hazards: Mapping[str, float], forbidden: frozenset[str], n: int, rng: random.Random
) -> list[XY]:
    if sym.kind == "start":
        return [problem.robot.start_xy]
    if sym.kind == "place":
        assert sym.place is not None
        return sample_poses_in_place(problem.scene, problem.robot, sym.place, hazards=hazards, rng=rng, n=n, forbidden=forbidden)
    assert sym.object is not None
    return inspection_poses(
        problem.scene,
        problem.robot,
        sym.object,
        problem.suspicious.get(sym.object, 0.0),
        hazards=hazards,
        from_xy=here,
        rng=rng,
        n=n,
        forbidden=forbidden,
    )


def _descend(
    i: int,
    here: XY,
    safe: frozenset[str],
    steps: tuple[MotionStep, ...],
    places: tuple[str, ...],
    skeleton: tuple[GroundAction, ...],
    task: CompiledTask,
    problem: Problem,
    planner: MotionPlanner,
    forbidden: frozenset[str],
    opts: RefineOptions,
    rng: random.Random,
    learnt: _Learnt,
) -> tuple[tuple[MotionStep, ...], tuple[str, ...]] | None:
    learnt.deepest = max(learnt.deepest, i)
    if i == len(skeleton):
        return steps, places
    act = skeleton[i]
    name = act.name.lower()
    if name in MOVE_ACTIONS:
        q1, q2 = act.args[0], act.args[1]
        sym = task.poses[q2]
        hazards = _hazards(problem, safe)
        cands = _candidates(sym, here, problem, hazards, forbidden, opts.samples, rng)
        if not cands:
            learnt.uncertain = True
            learnt.reason = f"step {i + 1} {act}: no free pose for {q2}"
            learnt.failed.add((q1, q2))
            return None
        # What the motion level says about this step is only learnt when no candidate got
        # through: a step that moved and then failed deeper says nothing about its own motion.
        moved = False
        step_blockers: set[str] = set()
        for cand in cands:
            if learnt.calls >= opts.budget:
                learnt.uncertain = True
                learnt.reason = learnt.reason or f"motion budget of {opts.budget} queries spent"
                return None
            learnt.calls += 1
            res = planner.plan(here, cand, hazards=hazards, forbidden=forbidden)
            learnt.time_mid += res.time_mid
            learnt.time_low += res.time_low
            learnt.ompl_calls += int(res.used_ompl)
            if not res.ok:
                learnt.reason = f"step {i + 1} {act}: {res.reason}"
                # "blocked" and "no place path" are facts of the geometry; the rest may be luck.
                learnt.uncertain |= res.reason not in CERTAIN_FAILURES
                # An object cannot be made safe before reaching the pose that inspects it.
                step_blockers |= set(res.blockers) - ({sym.object} if sym.kind == "inspect" else set())
                continue
            moved = True
            step = (FollowPath(res.path),) if len(res.path) > 1 else ()
            found = _descend(
                i + 1, cand, safe, steps + step, places + res.places[1:] if places else res.places,
                skeleton, task, problem, planner, forbidden, opts, rng, learnt,
            )
            if found is not None:
                return found
        if not moved:
            for b in step_blockers:
                # Objects outside the task join it with the fact of what they block.
                learnt.blocks.add((b, q1, q2))
                if b not in task.objects:
                    learnt.new_objects.add(b)
                    learnt.outside.add((q1, q2))
            if not step_blockers:
                learnt.failed.add((q1, q2))
        return None
    if name == "inspect":
        obj = task.symbols.scene_id(act.args[0])
        return _descend(
            i + 1, here, safe | {obj}, steps + (InspectObject(obj),), places,
            skeleton, task, problem, planner, forbidden, opts, rng, learnt,
        )
    # Actions without motion (reportHome): the plan's action list carries them.
    return _descend(i + 1, here, safe, steps, places, skeleton, task, problem, planner, forbidden, opts, rng, learnt)
