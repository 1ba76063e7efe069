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
from sgplan.motion import PlaceIndex
from sgplan.scene.model import SceneGraph
from sgplan.solve.consistency import DNF_LIMIT


def _reaches_all(index: PlaceIndex, start: str, targets: set[str], avoid: set[str]) -> bool:
    """Breadth-first over traversable, non-avoided places; stops once every target is seen."""
    if not targets:
        return True
    if start in avoid:
        return False
    pos, adj = index.pos, index.adj
    banned = {pos[p] for p in avoid if p in pos}
    s = pos[start]
    todo = {pos[t] for t in targets} - {s}
    seen = {s} | banned
    # The index links traversable places only; an untraversable start still leads to its
    # traversable neighbours.
    first = adj[s] if index.traversable[s] else [(pos[nb], 0.0) for nb in index.scene.adjacency[start]
                                                 if index.traversable[pos[nb]]]
    queue = deque(v for v, _w in first if v not in seen)
    seen.update(queue)
    todo.difference_update(queue)
    while queue and todo:
        for v, _w in adj[queue.popleft()]:
            if v not in seen:
                seen.add(v)
                todo.discard(v)
                queue.append(v)
    return not todo


def _term(lits: Iterable[Lit]) -> Formula:
    parts = [lit.atom if lit.positive else Not(lit.atom) for lit in sorted(lits, key=repr)]
    return parts[0] if len(parts) == 1 else And(tuple(parts))


def reachable_goal(goal: Formula, scene: SceneGraph, start_place: str, index: PlaceIndex | None = None) -> Formula | None:
    """The goal without its unreachable DNF clauses: `goal` itself when all are reachable (or
    the DNF is too large to build), None when none is. ``index``: the scene's PlaceIndex, when
    the caller keeps one (built here otherwise)."""
    try:
        terms = to_dnf(goal, limit=DNF_LIMIT)
    except NormalFormTooLarge:
        return goal
    idx = PlaceIndex(scene) if index is None else index
    keep = []
    for term in terms:
        visit = {lit.atom.args[0] for lit in term if lit.positive and lit.atom.pred == "VisitedPlace"}
        avoid = {lit.atom.args[0] for lit in term if not lit.positive and lit.atom.pred == "VisitedPlace"}
        if _reaches_all(idx, start_place, visit, avoid):
            keep.append(term)
    if len(keep) == len(terms):
        return goal
    if not keep:
        return None
    return _term(keep[0]) if len(keep) == 1 else Or(tuple(_term(t) for t in keep))
