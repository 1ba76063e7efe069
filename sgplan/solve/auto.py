"""`--encoding auto`: choose direct or relaxed from the goal and the scene, before planning.

Fast Downward's cost follows the size of the grounded move actions. The relaxed encoding moves
between any two kept places (the start, the goal's places, static-fact places and an inspection
pose per kept object), so it grounds about k^2 moves for k kept symbols; the direct encoding
moves along the place graph, about 2|E| moves over every traversable place. The choice is the
smaller of the two, with the factor RELAXED_WEIGHT measured by `sgplan bench run complexity`
(the goal-complexity table of docs/benchmarks.md): on the 10x10 grid (460 direct moves) the relaxed task was
never slower up to 42 goal symbols (about 1,800 relaxed moves), so a relaxed move weighs a
fifth of a direct one and the choice switches to direct from about 48 kept symbols there.
"""

from __future__ import annotations

from sgplan.compile.prune import direct_places, relaxed_places
from sgplan.goals import Formula, objects_of
from sgplan.problem import Problem

RELAXED_WEIGHT = 0.2  # cost of a relaxed grounded move relative to a direct one (measured)


def task_sizes(problem: Problem, goal: Formula) -> tuple[int, int]:
    """Grounded move actions of the relaxed and of the direct task, estimated without compiling."""
    kept = len(relaxed_places(problem, goal).places) + len(objects_of(goal))
    places = set(direct_places(problem, goal).places)
    edges = sum(1 for a, b in problem.scene.edges if a in places and b in places)
    return kept * (kept - 1), 2 * edges + len(places)


def choose_encoding(problem: Problem, goal: Formula) -> str:
    relaxed, direct = task_sizes(problem, goal)
    return "relaxed" if RELAXED_WEIGHT * relaxed <= direct else "direct"
