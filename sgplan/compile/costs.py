"""Action costs: how far each move of a compiled task is estimated to drive.

A relaxed move's estimate is the place-graph distance between the places its poses lie in, edges
as long as the straight line between the places' centroids (refinement tries a place's centroid
first), from the first pose's point to the second's. Walls and the place graph's detours count,
objects do not. The search from each pose is bounded (``SETTLE`` places): past it a pose gets the
lower bound "distance to a place on the search's frontier plus the straight line on", and never
less than the straight line, so a far pair is underestimated, never overestimated. Against the
taut free-space paths of ``scripts/bench_route.py`` the estimates run a few percent above
(centroid chains zig-zag; see docs/performance.md). A pose known only up to a range (an
inspection pose within ``inspect_range`` of its object, a grasp or put pose within ``reach``)
is estimated at its object or place, minus that range. A direct move costs the length of its
edge (centroid to centroid).

Costs are integers for Fast Downward: centimetres, rounded down, plus ``MOVE_STOP`` for a move; every
other action costs ``ACTION_COST``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from shapely.geometry import Point

from sgplan.compile.task import PoseSymbol
from sgplan.errors import NormalFormTooLarge, PlannerTimeout
from sgplan.goals import Formula, places_of, to_dnf
from sgplan.problem import Problem
from sgplan.scene.model import SceneGraph
from sgplan.scene.searches import Settled, dijkstra

XY = tuple[float, float]

UNITS_PER_M = 100  # cost units per metre of driving
ACTION_COST = 10  # inspect, pick, put, report: a small constant (10 cm of driving)
MOVE_STOP = 2  # added to every move: the least that makes a needless stop on the way cost more (move_cost)
SETTLE = 600  # places one estimate's search settles before it bounds the rest
DNF_TERMS = 2_000  # beyond this many DNF terms every pair of poses counts as related


class RouteGraph(Protocol):
    """The integer place graph an estimate searches: the scene's (`SceneGraph.place_graph`), or
    the motion level's PlaceIndex, which reads the same lists."""

    pos: Mapping[str, int]
    xy: list[XY]
    adj: list[list[tuple[int, float]]]  # traversable neighbours, with centroid distances


@dataclass(frozen=True)
class Anchor:
    """Where a pose is, for the estimate: a point, the places it lies in, and how far from the
    point the pose may be (a range to subtract)."""

    xy: XY
    places: tuple[str, ...]
    slack: float = 0.0


def move_cost(metres: float) -> int:
    """A drive's estimate in cost units: rounded down, plus `MOVE_STOP`. Rounding down alone let
    two moves through a place on the way cost less than the one move past it, so optimal plans
    stopped there for nothing; with the stop each extra move costs more
    than the rounding can save whenever the estimates obey the triangle inequality."""
    return int(metres * UNITS_PER_M) + MOVE_STOP


Found = Settled  # settled distances, open frontier


def _complete(found: Found) -> bool:
    """A search that ran out of places or of its SETTLE budget: more goals would not change it."""
    return not found[1] or len(found[0]) >= SETTLE


class RouteCosts:
    """Drive estimates over one scene's place graph."""

    def __init__(self, scene: SceneGraph, graph: RouteGraph | None = None, deadline: float | None = None) -> None:
        self.scene = scene
        self.graph: RouteGraph = graph if graph is not None else scene.place_graph
        self.deadline = deadline  # perf_counter time past which an estimate gives up (PlannerTimeout)
        self._found: dict[Anchor, tuple[frozenset[int], Found]] = {}  # a source's last search, and its goal

    def _search(self, source: Anchor, targets: Sequence[Anchor]) -> Found:
        """A bounded search from the source point towards the targets' places: settled distances
        and the open frontier. Kept, and shared by the anchors of one place (the start and its
        place's pose): a search from the place's centroid, shifted by the way to it."""
        g = self.graph
        goal = frozenset(g.pos[p] for t in targets for p in t.places if p in g.pos)
        base, offset = source, 0.0
        if len(source.places) == 1 and source.places[0] in g.pos:
            centre = g.xy[g.pos[source.places[0]]]
            base, offset = Anchor(centre, source.places), math.dist(source.xy, centre)
        known = self._found.get(base)
        if known is None or not (goal <= known[0] or _complete(known[1])):
            goal = goal | known[0] if known is not None else goal
            known = (goal, _dijkstra(g, base, set(goal)))
            self._found[base] = known
        dist, frontier = known[1]
        if not offset:
            return dist, frontier
        return {u: d + offset for u, d in dist.items()}, [(d + offset, u) for d, u in frontier]

    def _bound(self, found: Found, target: Anchor) -> float:
        """Exact when a target place was settled, else the frontier's lower bound."""
        dist, frontier = found
        g = self.graph
        ids = [g.pos[p] for p in target.places if p in g.pos]
        exact = [dist[i] + math.dist(g.xy[i], target.xy) for i in ids if i in dist]
        if exact:
            return min(exact)
        return min((d + math.dist(g.xy[u], target.xy) for d, u in frontier), default=math.inf)

    def distances(self, anchors: Sequence[Anchor], related: Callable[[int, int], bool] = lambda i, j: True) -> list[list[float]]:
        """Estimated drive in metres between every two `related` anchors (symmetric; each pair's
        best bound from either end, never below the straight line); inf for the others."""
        n = len(anchors)
        found: list = [None] * n
        for r, k in enumerate(rank := self._order(anchors, related)):
            self.check_time(n)
            found[k] = self._search(anchors[k], [anchors[m] for m in rank[r + 1:] if related(k, m)])
        out = [[0.0 if i == j else math.inf for j in range(n)] for i in range(n)]
        for i, j in ((i, j) for i in range(n) for j in range(i + 1, n) if related(i, j)):
            if j == i + 1:
                self.check_time(n)
            a, b = anchors[i], anchors[j]
            straight = math.dist(a.xy, b.xy)
            est = straight if set(a.places) & set(b.places) else max(straight, self._pair(found[i], found[j], a, b))
            out[i][j] = out[j][i] = max(0.0, est - a.slack - b.slack)
        return out

    def check_time(self, poses: int) -> None:
        """Give up when the deadline has passed: a task of thousands of poses (millions of moves)
        is estimated for longer than any time limit a solve is given."""
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise PlannerTimeout(f"time limit reached while compiling: estimating the drives between {poses:,} poses "
                                 f"({poses * (poses - 1):,} moves)")

    def _order(self, anchors: Sequence[Anchor], related: Callable[[int, int], bool]) -> list[int]:
        """Which end searches each pair: the earlier in this order. Anchors related to most come
        first (the start's one search reaches every place); then the one farther from the anchors'
        centre, whose search reaches over to the centre, not across all the anchors."""
        n = len(anchors)
        cx, cy = (sum(a.xy[0] for a in anchors) / max(1, n), sum(a.xy[1] for a in anchors) / max(1, n))
        degree = []
        for k in range(n):
            self.check_time(n)
            degree.append(sum(related(k, m) for m in range(n) if m != k))
        return sorted(range(n), key=lambda k: (-degree[k], -math.dist(anchors[k].xy, (cx, cy))))

    def _pair(self, fa, fb, a: Anchor, b: Anchor) -> float:
        """The pair's distance: exact if either search reached the other, else the larger bound."""
        ab, ba = self._bound(fa, b), self._bound(fb, a)
        ids_b = {self.graph.pos[p] for p in b.places if p in self.graph.pos}
        ids_a = {self.graph.pos[p] for p in a.places if p in self.graph.pos}
        if ids_b & fa[0].keys():
            return ab
        if ids_a & fb[0].keys():
            return ba
        return max(ab, ba) if max(ab, ba) < math.inf else math.dist(a.xy, b.xy)


def _dijkstra(g: RouteGraph, source: Anchor, goal: set[int]) -> Found:
    """Dijkstra from the source point until every goal place is settled or SETTLE places are
    (a heuristic towards several goals cost more per place than it saved)."""
    seeds = [(g.pos[p], math.dist(source.xy, g.xy[g.pos[p]])) for p in source.places if p in g.pos]
    return dijkstra(g.adj, seeds, goal, SETTLE)


def pose_anchors(problem: Problem, poses: Mapping[str, PoseSymbol]) -> dict[str, Anchor]:
    """Where each optimistic pose is estimated to be: the start, a place's centroid (the first
    pose refinement tries there), or the object or place a pose serves, minus its range."""
    scene, robot = problem.scene, problem.robot
    out: dict[str, Anchor] = {}
    for name, sym in poses.items():
        if sym.kind == "start":
            here = tuple(p.id for p in scene.places_at(*robot.start_xy) if p.traversable) or (problem.start_place.id,)
            out[name] = Anchor(robot.start_xy, here)
        elif sym.kind in ("place", "put"):
            assert sym.place is not None
            out[name] = Anchor(scene.place(sym.place).centroid, (sym.place,), robot.reach if sym.kind == "put" else 0.0)
        else:
            assert sym.object is not None
            xy = scene.object(sym.object).xy
            slack = robot.inspect_range if sym.kind == "inspect" else robot.reach
            near = tuple(p.id for p in scene.places_near(Point(xy), slack) if p.traversable)
            out[name] = Anchor(xy, near, slack)
    return out


def relaxed_costs(anchors: Mapping[str, Anchor], route: RouteCosts, poses: Mapping[str, PoseSymbol],
                  goal: Formula | bool = True) -> dict[tuple[str, str], int]:
    """A cost for every ordered pair of distinct poses (the estimate is symmetric). Only pairs a
    plan may drive between directly are estimated (see `_related`); a move between two others
    costs what driving back through the start would, so no plan takes it for a shortcut."""
    names = list(anchors)
    related = _related(names, poses, goal)
    dist = route.distances([anchors[n] for n in names], related)
    s = next(i for i, n in enumerate(names) if poses[n].kind == "start")
    out: dict[tuple[str, str], int] = {}
    for i, a in enumerate(names):
        route.check_time(len(names))
        out.update({(a, b): move_cost(dist[i][j] if related(i, j) else dist[i][s] + dist[s][j]) for j, b in enumerate(names) if i != j})
    return out


def _related(names: Sequence[str], poses: Mapping[str, PoseSymbol], goal: Formula | bool) -> Callable[[int, int], bool]:
    """Whether a plan may drive straight between two poses: always for a pose that is not a
    place's (the start, inspection, grasp, put) and for a place the goal does not name (a home
    base); between the poses of two goal places only when one term of the goal's DNF asks to
    visit both (a plan satisfies one term: visiting places of another is never needed)."""
    groups = _visit_groups(goal)
    if groups is None:
        return lambda i, j: True
    named = set() if isinstance(goal, bool) else set(places_of(goal))
    # Each goal place's terms as the bits of one int: a test per pair is one `&`, not a scan of
    # the terms (an `exists` over the office's 560 places has 560 terms).
    terms: dict[str, int] = {}
    for k, g in enumerate(groups):
        for p in g:
            terms[p] = terms.get(p, 0) | (1 << k)
    mask = [terms.get(poses[n].place, 0) if poses[n].kind == "place" and poses[n].place in named else None for n in names]
    return lambda i, j: mask[i] is None or mask[j] is None or bool(mask[i] & mask[j])  # type: ignore[operator]


def _visit_groups(goal: Formula | bool) -> list[frozenset[str]] | None:
    """The places each DNF term of the goal names positively; None when the DNF is too large."""
    if isinstance(goal, bool):
        return []
    try:
        terms = to_dnf(goal, limit=DNF_TERMS)
    except NormalFormTooLarge:
        return None
    return [frozenset(p for lit in t if lit.positive for p in places_of(lit.atom)) for t in terms]


def direct_costs(pairs: Sequence[tuple[str, str]], anchors: Mapping[str, Anchor]) -> dict[tuple[str, str], int]:
    """The length of each direct move's edge: centroid to centroid between the poses of two
    adjacent places; to or from a pose that serves an object, the straight line less its range."""
    out: dict[tuple[str, str], int] = {}
    for a, b in pairs:
        x, y = anchors[a], anchors[b]
        out[(a, b)] = move_cost(max(0.0, math.dist(x.xy, y.xy) - x.slack - y.slack))
    return out
