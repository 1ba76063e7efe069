"""Execution consistency: which places the motion level must not enter for a given skeleton.

The sparse encoding drops places, so the task planner cannot know that a trajectory crosses them.
A skeleton satisfies the goal through one DNF clause; the negated `VisitedPlace` literals of that
clause are what the plan relies on not visiting, so the motion level must keep out of them.
"""

from __future__ import annotations

from collections.abc import Iterable, Set

from sgplan.goals import Atom, Formula, evaluate, to_dnf


def forbidden_places(goal: Formula, symbolic_true: Set[Atom], parameters: Iterable[str] = ()) -> frozenset[str] | None:
    """Places to avoid so that the goal holds in the skeleton's symbolic final state.

    Returns None when no DNF clause of the goal holds in `symbolic_true` (the skeleton does not
    reach the goal at all). Among the clauses that hold, picks the one forbidding the fewest places,
    which leaves the motion level the most room; places that are action parameters are never
    forbidden (the plan visits them on purpose).
    """
    params = set(parameters)
    best: frozenset[str] | None = None
    for clause in to_dnf(goal):
        if not all((lit.atom in symbolic_true) == lit.positive for lit in clause):
            continue
        avoid = frozenset(
            lit.atom.args[0] for lit in clause if not lit.positive and lit.atom.pred == "VisitedPlace"
        ) - params
        if best is None or len(avoid) < len(best):
            best = avoid
    if best is None and evaluate(goal, symbolic_true):
        best = frozenset()
    return best
