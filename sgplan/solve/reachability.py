"""Drop goal clauses the motion level can never achieve, before any planner call.

A DNF clause that asks to visit a place while avoiding others is impossible when every place-graph
path from the start to that place crosses an avoided place. The motion level only moves along the
place graph, so removing such clauses loses no plan it could find, and a goal with no clause left
is infeasible at once instead of after one planner call per pair of poses.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from sgplan.goals import And, Formula, Lit, NormalFormTooLarge, Not, Or, to_dnf
from sgplan.scene.model import SceneGraph
from sgplan.solve.consistency import DNF_LIMIT


def _reaches_all(scene: SceneGraph, start: str, targets: set[str], avoid: set[str]) -> bool:
    """Breadth-first over traversable, non-avoided places; stops once every target is seen."""
    if not targets:
        return True
    if start in avoid:
        return False
    adj, idx = scene.adjacency, scene.place_index
    todo = set(targets) - {start}
    seen = {start}
    queue = deque([start])
    while queue and todo:
        for nb in adj[queue.popleft()]:
            if nb in seen or nb in avoid or not idx[nb].traversable:
                continue
            seen.add(nb)
            todo.discard(nb)
            queue.append(nb)
    return not todo


def _term(lits: Iterable[Lit]) -> Formula:
    parts = [lit.atom if lit.positive else Not(lit.atom) for lit in sorted(lits, key=repr)]
    return parts[0] if len(parts) == 1 else And(tuple(parts))


def reachable_goal(goal: Formula, scene: SceneGraph, start_place: str) -> Formula | None:
    """The goal without its unreachable DNF clauses: `goal` itself when all are reachable (or
    the DNF is too large to build), None when none is."""
    try:
        terms = to_dnf(goal, limit=DNF_LIMIT)
    except NormalFormTooLarge:
        return goal
    keep = []
    for term in terms:
        visit = {lit.atom.args[0] for lit in term if lit.positive and lit.atom.pred == "VisitedPlace"}
        avoid = {lit.atom.args[0] for lit in term if not lit.positive and lit.atom.pred == "VisitedPlace"}
        if _reaches_all(scene, start_place, visit, avoid):
            keep.append(term)
    if len(keep) == len(terms):
        return goal
    if not keep:
        return None
    return _term(keep[0]) if len(keep) == 1 else Or(tuple(_term(t) for t in keep))
