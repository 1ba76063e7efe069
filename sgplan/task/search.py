"""Which Fast Downward search a solve runs: ``--search cost`` (the default), ``fast``, or FD's own.

``cost`` minimises the tasks' action costs (sgplan.compile.costs): on a relaxed task (few poses)
an optimal A* first, for ``OPTIMAL_CAP`` CPU seconds, then a cost-aware weighted A* if that ran
out; on a direct task (every place) the weighted A* alone. ``fast`` is lama-first, which counts
actions and ignores costs (sgplan's search before costs). Anything else is an FD alias or a
``--search`` string, run as given (a plan from it is never called cost-optimal).

Disjunctive goals and ``forall`` preconditions become axioms in FD, which LM-cut does not support:
the optimal search uses h^max, admissible with axioms and costs.
"""

from __future__ import annotations

from dataclasses import dataclass

OPTIMAL = "astar(hmax())"
SATISFICING = "lazy_wastar([ff()], preferred=[ff()], w=3)"
FAST = "lama-first"
OPTIMAL_CAP = 2.0  # CPU seconds for the optimal search before the satisficing one takes over
NAMED = ("cost", "fast")


@dataclass(frozen=True)
class SearchPlan:
    """The search to run first, whether it is optimal, and what takes over after ``cap``."""

    search: str
    optimal: bool = False
    cap: float | None = None  # CPU seconds for `search` when a fallback follows
    fallback: str | None = None


def search_plan(name: str, encoding: str) -> SearchPlan:
    """The searches ``--search name`` runs on a task of ``encoding``."""
    if name == "cost":
        if encoding == "relaxed":
            return SearchPlan(OPTIMAL, optimal=True, cap=OPTIMAL_CAP, fallback=SATISFICING)
        return SearchPlan(SATISFICING)
    if name == "fast":
        return SearchPlan(FAST)
    return SearchPlan(name)
