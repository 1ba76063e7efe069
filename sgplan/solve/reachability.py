"""Drop goal clauses the motion level can never achieve, before any planner call.

A DNF clause is impossible when it avoids a place the robot starts in, asks to visit a place that
fixed objects cover (the robot's centre can never enter it; a skeleton through it would only
fail to refine, at every sample count, before the next clause is tried), or asks to visit a place
while avoiding others that every place-graph path to it crosses. The motion level only moves
along the place graph, so removing such clauses loses no plan it could find, and a goal with no
clause left is infeasible at once instead of after one planner call per pair of poses; the
reasons of each dropped clause go into the explanation of a plan that is not solved.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from sgplan.compile.prune import static_goal_values
from sgplan.explanation import Violated
from sgplan.goals import And, Atom, Clauses, Formula, Lit, Not, Or, format_goal, places_of, reported, safe, substitute, visited
from sgplan.problem import Problem
from sgplan.scene.model import SceneGraph
from sgplan.solve.explain import (
    Cut,
    Reason,
    UnsolvableTask,
    clause_places,
    covered_places,
    dnf,
    unreachable_reasons,
)
from sgplan.verify import start_visits


@dataclass(frozen=True)
class GoalCheck:
    """The goal as the task level should plan for it. `goal` None: no clause can hold (the plan
    is infeasible, `message` says which way); `at_start`: the goal holds at the start. `reasons`:
    why the dropped clauses cannot hold."""

    goal: Formula | None
    at_start: bool = False
    reasons: tuple[Reason, ...] = ()
    message: str = ""


def term_formula(lits: Iterable[Lit]) -> Formula:
    """One DNF term as a formula: its literal, or the conjunction of its literals."""
    parts = [lit.atom if lit.positive else Not(lit.atom) for lit in sorted(lits, key=repr)]
    return parts[0] if len(parts) == 1 else And(tuple(parts))


def reachable_goal(goal: Formula, scene: SceneGraph, start_place: str) -> Formula | None:
    """The goal without its unreachable DNF clauses: `goal` itself when all are reachable (or
    the DNF is too large to build), None when none is. One breadth-first search per distinct
    set of avoided places (a city goal of 27 clauses that avoid nothing needs one, not 27)."""
    terms = dnf(goal)
    if terms is None:
        return goal
    places = [clause_places(t) for t in terms]
    wanted: dict[frozenset[str], set[str]] = {}
    for visit, avoid in places:
        wanted.setdefault(frozenset(avoid), set()).update(visit)
    reached = {avoid: scene.reach(start_place, avoid=avoid, until=visit) for avoid, visit in wanted.items()}
    pos = scene.place_position
    keep = [t for t, (visit, avoid) in zip(terms, places) if all(reached[frozenset(avoid)][pos[p]] for p in visit)]
    if len(keep) == len(terms):
        return goal
    if not keep:
        return None
    return term_formula(keep[0]) if len(keep) == 1 else Or(tuple(term_formula(t) for t in keep))


def fixed_object_reasons(terms: Clauses, problem: Problem, fixed: dict[Atom, bool]) -> tuple[Reason, ...]:
    """Why clauses that ask a fixed object to be somewhere else (or not where it stands) cannot
    hold: nothing moves it (the inspection domain moves nothing; retrieval only `movable`)."""
    scene, out = problem.scene, {}
    for term in terms:
        for lit in term:
            if fixed.get(lit.atom, lit.positive) == lit.positive:
                continue
            obj, place = lit.atom.args
            where = scene.place_at(*problem.object_xy(obj))
            stands = f"it stands in {where.id}" if where is not None else "it stands outside every place"
            why = "the robot has put it down there" if obj in problem.progress.placed else "it is not a movable object of the problem"
            text = format_goal(lit.atom if lit.positive else Not(lit.atom))
            out[UnsolvableTask(objects=(obj,), places=(place,), facts=(text,),
                               message=f"{obj} cannot be moved ({stands}; {why}), so {text} never holds")] = None
    return tuple(out)


def refusal(reasons: tuple[Reason, ...]) -> str:
    """The one-line summary of a goal none of whose clauses can hold: its reason when it has one,
    else the first reason and how many more the explanation lists."""
    texts = list(dict.fromkeys(r.message for r in reasons if r.message))
    if len(texts) <= 1:
        return texts[0] if texts else "no goal clause can hold"
    more = len(texts) - 1
    return f"no goal clause can hold: {texts[0]}; {more} more reason{'s' if more > 1 else ''} in the explanation"


def progress_values(problem: Problem) -> dict[Atom, bool]:
    """The goal atoms the problem's progress already made true: a visit, an inspection, a report
    stays true whatever the plan does."""
    pr = problem.progress
    return {**{visited(p): True for p in pr.visited}, **{safe(o): True for o in pr.inspected}, **({reported(): True} if pr.reported else {})}


def _undivided(goal: Formula, problem: Problem, starts: list[str]) -> tuple[Reason, ...]:
    """Why a goal too large for its DNF holds nowhere: an avoided place already visited (by the
    progress or at the start)."""
    visits = [p for p in problem.progress.visited if p in places_of(goal)]
    if visits:
        return tuple(Violated(None, p, f"the goal avoids {p}, which the robot has already visited") for p in visits)
    return (Cut(None, None, tuple(starts), "the goal avoids a place where the robot starts"),)


def check_goal(problem: Problem, goal: Formula) -> GoalCheck:
    """Simplify `goal` with what holds before planning: the places visited at time 0 (those the
    verifier counts, overlapping places and a start on a shared boundary included), what the
    progress did (visits, inspections, a report, objects put down or held), the covered goal
    places, and place-graph reachability."""
    covered = covered_places(problem, goal)
    starts = start_visits(problem.scene, problem.robot.start_xy)
    fixed = static_goal_values(goal, problem)  # objects nothing moves stay where they stand
    done = progress_values(problem)
    at_start = substitute(goal, {**{visited(p): False for p in covered}, **fixed, **done, **{visited(p): True for p in starts}})
    if at_start is True:
        return GoalCheck(reachable_goal(goal, problem.scene, problem.start_place.id) or goal, at_start=True)
    reachable = None if at_start is False else reachable_goal(at_start, problem.scene, problem.start_place.id)
    if reachable is at_start and not covered and not fixed and not done:
        return GoalCheck(at_start)  # nothing dropped
    terms = dnf(goal)
    reasons = (*unreachable_reasons(terms, problem, covered, starts), *fixed_object_reasons(terms, problem, fixed)) if terms is not None else (
        (*covered.values(),) or _undivided(goal, problem, starts))
    if at_start is False or reachable is None:
        return GoalCheck(None, reasons=reasons, message=refusal(reasons))
    return GoalCheck(reachable, reasons=reasons)
