"""`verify_plan`: a plan replayed on the full scene, then the goal evaluated on the final
state; the outcome is a `Verdict`."""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence, Set
from dataclasses import dataclass
from types import MappingProxyType
from operator import attrgetter
from typing import Any

import numpy as np
import shapely

from sgplan.errors import InputError, InvalidPlan
from sgplan.plan import MAX_TOLERANCE, FollowPath, InspectObject, MotionStep, Pick, Plan, PlaceObject, Report
from sgplan.problem import Problem
from sgplan.verify.index import Keeper, SceneIndex
from sgplan.verify.replay import Replay, Violation
from sgplan.verify.visits import start_visits


XY = tuple[float, float]


@dataclass(frozen=True)
class Verdict:
    """The outcome of replaying a plan; `violation` is the first one, as one line."""

    valid: bool
    violation: str | None
    step: int | None
    visited: tuple[str, ...]  # place ids in order of first visit
    safe: tuple[str, ...]
    goal_satisfied: bool
    reported: bool = False
    steps: int = 0
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "valid": self.valid,
            "violation": self.violation,
            "step": self.step,
            "steps": self.steps,
            "visited": list(self.visited),
            "safe": list(self.safe),
            "goal_satisfied": self.goal_satisfied,
            "reported": self.reported,
            "notes": list(self.notes),
        }


def _true_atoms(rep: Replay, wanted: Set[Any]) -> set[Any]:
    """The atoms of `wanted` (the goal's) that hold on the final state: a long route visits tens
    of thousands of places, the goal names a few."""
    from sgplan.goals import OBJECT_AT_PLACE, VISITED_PLACE, object_at, reported, safe

    st = rep.state
    scene = rep.scene
    at = scene.place_position
    atoms: set[Any] = {a for a in wanted if a.pred == VISITED_PLACE and at.get(a.args[0], -1) in st.visited_set}
    atoms |= {safe(o) for o in st.safe}
    final = rep.final_positions() if any(a.pred == OBJECT_AT_PLACE for a in wanted) else {}
    if final:
        objs = list(final)
        pts = shapely.points(np.array([final[o] for o in objs], dtype=float))
        oi, pi = rep.geo.tree.query(pts, predicate="intersects")
        for o, p in zip(oi.tolist(), pi.tolist()):
            atoms.add(object_at(objs[o], scene.places[p].id))
    if rep.reported:
        atoms.add(reported())
    return atoms


def _started(problem: Problem, tolerance: float, context: Keeper | None) -> Replay:
    """A replay at time 0: the progress's visits, in their order, then the start place(s) whose
    interior holds the start; on a shared boundary, the places covering it (the compiler treats
    the start place as visited in any case)."""
    rep = Replay(problem, tolerance, SceneIndex.of(problem.scene, problem.robot, context))
    st = rep.state
    at0 = set(start_visits(rep.scene, st.pos, tolerance=tolerance))
    before = [rep.index.pos[p] for p in problem.progress.visited]
    done = set(before)
    for i in [*before, *sorted(rep.index.pos[p] for p in at0 if rep.index.pos[p] not in done)]:
        st.visited_set.add(i)
        st.visited.append(i)
    return rep


def _execute(rep: Replay, motion: Sequence[MotionStep]) -> None:
    """Replay the motion steps in order; a `Violation` at the first one that breaks a rule."""
    for k, m in enumerate(motion):
        if isinstance(m, FollowPath):
            rep.follow(k, m)
        elif isinstance(m, InspectObject):
            rep.inspect(k, m)
        elif isinstance(m, Pick):
            rep.pick(k, m)
        elif isinstance(m, PlaceObject):
            rep.place(k, m)
        elif isinstance(m, Report):
            rep.report(k)
        else:  # pragma: no cover - plan.py only builds the four kinds
            raise Violation(k, f"step {k}: unknown motion step {m!r}")


@dataclass(frozen=True)
class History:
    """The world after a plan's first steps, replayed: where the robot stands and what is done
    (`placed`: objects standing somewhere else than the scene says, the held one not among them)."""

    position: XY
    visited: tuple[str, ...]
    safe: tuple[str, ...]
    holding: str | None
    placed: Mapping[str, XY]
    reported: bool


def replay_steps(plan: Plan, problem: Problem, steps: int, *, tolerance: float = 1e-6, context: Keeper | None = None,
                 judge: bool = True, places: Collection[str] | None = None) -> History:
    """Replay the first `steps` motion steps of `plan` from `problem`'s progress; InvalidPlan
    naming the first violation among them. The goal is not checked. `judge` False: the steps
    are history (the robot drove them): free space is not checked again, only what they did is
    recorded (every other rule still holds), which needs none of the obstacles; `places` then
    limits the visits recorded to those places (the ones a goal names: no other changes it)."""
    rep = _started(problem, float(tolerance), context)
    rep.judge = judge
    if places is not None and not judge:
        rep.only = {rep.index.pos[p] for p in places if p in rep.index.pos}
    try:
        _execute(rep, plan.motion[:steps])
    except Violation as v:
        raise InvalidPlan(f"the plan's first {steps} steps do not replay on the problem: {v.message}") from None
    st = rep.state
    return History(position=st.pos, visited=tuple(rep.scene.places[i].id for i in st.visited), safe=tuple(st.safe_order),
                   holding=st.held, placed=MappingProxyType({o: st.positions[o] for o in sorted(rep.moved) if o != st.held}),
                   reported=rep.reported)


def verify_plan(plan: Plan, problem: Problem, *, tolerance: float = 1e-6, context: Keeper | None = None) -> Verdict:
    """Replay `plan` on the full scene of `problem`; the Verdict names the first violation.
    `context`: the scene's `SceneContext`, which keeps the verifier's `SceneIndex` across calls."""
    from sgplan.goals import REPORTED, atoms_of, evaluate, read_goal

    if not (isinstance(tolerance, (int, float)) and 0 <= tolerance <= MAX_TOLERANCE):  # NaN fails too
        raise InputError(f"tolerance must be a finite number in [0, {MAX_TOLERANCE:g}] m, got {tolerance!r}")
    # a bad goal is bad input (GoalError), not an invalid plan
    formula = read_goal(problem.goal, problem.scene, problem.suspicious)
    rep = _started(problem, float(tolerance), context)
    st = rep.state
    notes: list[str] = []

    def verdict(violation: str | None, step: int | None, goal_ok: bool) -> Verdict:
        return Verdict(
            valid=violation is None and goal_ok,
            violation=violation,
            step=step,
            visited=tuple(map(attrgetter("id"), map(rep.scene.places.__getitem__, st.visited))),  # C loops
            safe=tuple(st.safe_order),
            goal_satisfied=goal_ok,
            reported=rep.reported,
            steps=len(plan.motion),
            notes=tuple(notes),
        )

    if plan.status != "solved":
        return verdict(f"plan status is {plan.status!r}", None, False)
    try:
        _execute(rep, plan.motion)
    except Violation as v:
        return verdict(v.message, v.step, False)

    if rep.reported:
        notes.append(f"{REPORTED} is true: the robot reported from a home place")
    ok = bool(evaluate(formula, _true_atoms(rep, set(atoms_of(formula)))))
    if not ok:
        goal = " ".join(problem.goal.split())
        goal = goal if len(goal) <= 120 else goal[:117] + "..."
        return verdict(f"goal not satisfied on the final state: {goal}", None, False)
    return verdict(None, None, True)
