"""Execution consistency: which places the motion level must not enter for a given skeleton.

The sparse encoding drops places, so the task planner cannot know that a trajectory crosses them.
A skeleton satisfies the goal through one DNF clause; the negated `VisitedPlace` literals of that
clause are what the plan relies on not visiting, so the motion level must keep out of them.
"""

from __future__ import annotations

from collections.abc import Iterable, Set

from sgplan.goals import Atom, Formula, Lit, NormalFormTooLarge, evaluate, to_dnf, to_nnf, visit_places

DNF_LIMIT = 10_000  # terms; past this, forbid every negated place instead (sound, stricter)


def forbidden_places(goal: Formula, symbolic_true: Set[Atom], parameters: Iterable[str] = ()) -> frozenset[str] | None:
    """Places to avoid so that the goal holds in the skeleton's symbolic final state.

    Returns None when no DNF clause of the goal holds in `symbolic_true` (the skeleton does not
    reach the goal at all). Among the clauses that hold, picks the one forbidding the fewest places,
    which leaves the motion level the most room; places that are action parameters are never
    forbidden (the plan visits them on purpose).
    """
    params = set(parameters)
    best: frozenset[str] | None = None
    try:
        terms = to_dnf(goal, limit=DNF_LIMIT)
    except NormalFormTooLarge:
        if not evaluate(goal, symbolic_true):
            return None
        return frozenset(visit_places(_literals(to_nnf(goal)), positive=False) - params)
    for clause in terms:
        if not all((lit.atom in symbolic_true) == lit.positive for lit in clause):
            continue
        avoid = frozenset(visit_places(clause, positive=False) - params)
        if best is None or len(avoid) < len(best):
            best = avoid
    if best is None and evaluate(goal, symbolic_true):
        best = frozenset()
    return best


def _literals(f: Formula) -> list[Lit]:
    """Literals of a formula in negation normal form."""
    if isinstance(f, Atom):
        return [Lit(f, True)]
    if not hasattr(f, "args"):
        return [Lit(f.arg, False)]  # type: ignore[union-attr]
    return [lit for a in f.args for lit in _literals(a)]  # type: ignore[union-attr]
