"""Which places a compiled task keeps, and the goal it encodes after pruning.

Relaxed (paper, Sec. sparse encoding): the start place, the goal's places, minus a place whose
only occurrence is a (not (VisitedPlace p)) unit clause of the goal's CNF (Remark 1: the literal
becomes true in the PDDL goal; the motion level must then never enter p), plus every place a
static fact of a non-move action names (HomeBase of problem.home). Direct: every traversable place.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from shapely.geometry import Point

from sgplan.goals import (
    OBJECT_AT_PLACE,
    PREDICATES,
    Atom,
    Formula,
    Lit,
    NormalFormTooLarge,
    atoms_of,
    entailed_literals,
    places_of,
    substitute,
    to_cnf,
    visit_places,
    visited,
)
from sgplan.problem import Problem

CNF_LIMIT = 20_000  # beyond this many clauses fall back to structurally entailed literals


@dataclass(frozen=True)
class PlaceSelection:
    places: tuple[str, ...]
    reasons: Mapping[str, str]
    dropped: Mapping[str, str]
    goal: Formula | bool  # over scene ids, what the PDDL goal says


def with_places(sel: PlaceSelection, extra: Mapping[str, str]) -> PlaceSelection:
    """`sel` plus the places of `extra` (place -> reason) it lacks, e.g. those static facts name."""
    reasons = dict(sel.reasons)
    for p, why in extra.items():
        _prefer(reasons, p, why)
    return PlaceSelection(tuple(reasons), reasons, sel.dropped, sel.goal)


def static_goal_values(goal: Formula, problem: Problem, *, initially: bool = False) -> dict[Atom, bool]:
    """ObjectAtPlace atoms of objects nothing moves (every object in the inspection domain, the
    fixed ones in retrieval, those the progress put down) are static: their value is whether the
    object's position lies in the place's polygon. `initially`: the values at time 0 of the movable objects' atoms instead."""
    scene, pr = problem.scene, problem.progress
    out: dict[Atom, bool] = {}
    for a in atoms_of(goal):
        # an object the progress put down stays there: the domain picks each object once
        if a.pred == OBJECT_AT_PLACE and (a.args[0] in problem.movable and a.args[0] not in pr.placed) == initially:
            o, p = a.args
            out[a] = o != pr.holding and bool(scene.place_index[p].polygon.contains(Point(problem.object_xy(o))))
    return out


def _mentions(lit: Lit) -> list[str]:
    return [v for k, v in zip(PREDICATES[lit.atom.pred], lit.atom.args) if k == "place"]


def negated_unit_places(goal: Formula, protect: set[str]) -> dict[str, str]:
    """Places p (not in `protect`) that Remark 1 lets us drop: {¬VisitedPlace p} is a unit
    clause of the CNF and p occurs in no other clause."""
    try:
        cnf = to_cnf(goal, limit=CNF_LIMIT)
    except NormalFormTooLarge:
        # f entails ¬p  ⇒  f ≡ ¬p ∧ f[p:=false]: dropping stays exact, only less is found
        return {p: "entailed negated literal" for p in visit_places(entailed_literals(goal), False) - protect}
    units: set[str] = set()
    elsewhere: set[str] = set()
    for clause in cnf:
        if len(clause) == 1:
            (lit,) = clause
            if visit_places(clause, positive=False):
                units.add(lit.atom.args[0])
                continue
        for lit in clause:
            elsewhere.update(_mentions(lit))
    return {p: "negated unit clause" for p in sorted(units - elsewhere - protect)}


def _prefer(reasons: dict[str, str], pid: str, why: str) -> None:
    reasons.setdefault(pid, why)


def relaxed_places(problem: Problem, goal: Formula) -> PlaceSelection:
    start = problem.start_place.id
    g1 = substitute(goal, static_goal_values(goal, problem))
    protect = {start, *problem.home}
    dropped: dict[str, str] = {}
    if not isinstance(g1, bool):
        dropped = negated_unit_places(g1, protect)
        if dropped:
            g2 = substitute(g1, {visited(p): False for p in dropped})
            if g2 is False:  # cannot happen for a satisfiable goal; keep the literals then
                dropped = {}
            else:
                g1 = g2
    reasons: dict[str, str] = {}
    _prefer(reasons, start, "start")
    if not isinstance(g1, bool):
        for p in places_of(g1):
            _prefer(reasons, p, "goal")
    for h in problem.home:
        _prefer(reasons, h, "static:HomeBase")
    return PlaceSelection(tuple(reasons), reasons, dropped, g1)


def direct_places(problem: Problem, goal: Formula) -> PlaceSelection:
    start = problem.start_place.id
    g1 = substitute(goal, static_goal_values(goal, problem))
    reasons: dict[str, str] = {start: "start"}
    for p in problem.scene.places:
        if p.traversable:
            _prefer(reasons, p.id, "all")
    # non-traversable places the goal or a static fact names still need a PDDL object
    if not isinstance(g1, bool):
        for p in places_of(g1):
            _prefer(reasons, p, "goal")
    for h in problem.home:
        _prefer(reasons, h, "static:HomeBase")
    return PlaceSelection(tuple(reasons), reasons, {}, g1)
