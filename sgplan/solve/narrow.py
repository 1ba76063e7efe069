"""A goal of many alternatives planned a few at a time, the nearest first.

A plan needs one alternative of a disjunction, but the relaxed task keeps a pose for every goal
place and a move between every two: "visit any road place" on the city (an `or` of 7,885 visits)
would be 62 million moves, and "visit every room" of the office (43 `or`s of 10-25 places) 289,000,
more than Fast Downward's translator gets through in a solve's time. So when the goal's `or`s (outside a
negation) have more than `width` alternatives in all, each keeps its `width // n` nearest the
start (n: how many `or`s; at least one each), by the place-graph distance to the farthest place
an alternative asks to visit. The narrowed goal entails the goal, and the plan is verified on the
whole goal. A narrowed task that is proved unsolvable proves nothing about the alternatives left
out: the solver widens (doubles `width`) and plans again; only the whole goal can be infeasible.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from sgplan.goals import And, Atom, Formula, Or, places_of
from sgplan.problem import Problem

@dataclass(frozen=True)
class Narrowed:
    """The goal the task level plans for (`goal`), narrowed to `width` alternatives in all;
    `whole` when nothing was left out."""

    goal: Formula
    width: int
    whole: bool


def narrow(goal: Formula, problem: Problem, width: int) -> Narrowed:
    """`goal` with each `or` outside a negation cut to its nearest alternatives, `width` in all."""
    ors = _ors(goal)
    if sum(len(o.args) for o in ors) <= width:
        return Narrowed(goal, width, True)
    each = max(1, width // len(ors))
    whole = all(len(o.args) <= each for o in ors)
    return Narrowed(goal if whole else _cut(goal, _distances(problem), each), width, whole)


def _ors(f: Formula) -> list[Or]:
    """The `or`s of more than one alternative that the goal asks for (not under a negation)."""
    if isinstance(f, Or):
        return ([f] if len(f.args) > 1 else []) + [o for a in f.args for o in _ors(a)]
    return [o for a in f.args for o in _ors(a)] if isinstance(f, And) else []


def _cut(f: Formula, dist: Mapping[str, float], width: int) -> Formula:
    if isinstance(f, And):
        return And(tuple(_cut(a, dist, width) for a in f.args))
    if not isinstance(f, Or):
        return f  # atoms, negations, implications: kept whole
    args = [_cut(a, dist, width) for a in f.args]
    if len(args) <= width:
        return Or(tuple(args))
    far = [max((dist.get(p, math.inf) for p in _visits(a)), default=0.0) for a in args]
    keep = sorted(sorted(range(len(args)), key=lambda i: (far[i], i))[:width])  # the nearest, in the goal's order
    return Or(tuple(args[i] for i in keep))


def _visits(f: Formula) -> list[str]:
    """The places an alternative names outside a negation: where it would make the robot go."""
    if isinstance(f, Atom):
        return list(places_of(f))
    if isinstance(f, (And, Or)):
        return [p for a in f.args for p in _visits(a)]
    return []


def _distances(problem: Problem) -> dict[str, float]:
    """Place-graph distance (centroid to centroid over traversable places) from the start place
    (traversable: the problem checks it)."""
    g = problem.scene.place_graph
    dist, _open = g.distances({g.pos[problem.start_place.id]: 0.0})
    ids = g.ids
    return {ids[i]: d for i, d in dist.items()}
