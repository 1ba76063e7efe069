"""Sampled problems on a real scene graph: random clear starts and (clauses, literals) goals.

The issue-8 protocol, shared by `scripts/bench_real.py` and the real-scene tests: each case
draws its start uniformly over the traversable places until the robot stands clear of every
object, then a visit/avoid DNF goal from that start's place. Everything is reproducible from
`seed` (one `random.Random` per case).
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from sgplan.errors import GoalError
from sgplan.goals import And, Formula, format_goal, object_at, visited
from sgplan.bench.sampler import sample_goal
from sgplan.space import point_free
from sgplan.problem import Problem, Robot
from sgplan.scene.model import SceneGraph

XY = tuple[float, float]
START_TRIES = 1000  # random points per case before the scene is declared without free start


@dataclass(frozen=True)
class RealCase:
    index: int
    start: XY
    goal: str


def clear_start(scene: SceneGraph, robot: Robot, rng: random.Random, hazards: Mapping[str, float] = {},
                tries: int = START_TRIES) -> XY:
    """A uniformly drawn point of a random traversable place where the robot touches no object
    (nor, given `hazards`, any hazard disk)."""
    places = [p for p in scene.places if p.traversable]
    for _ in range(tries):
        poly = rng.choice(places).polygon
        x0, y0, x1, y1 = poly.bounds
        xy = (rng.uniform(x0, x1), rng.uniform(y0, y1))
        if scene.place_at(*xy) is not None and point_free(scene, robot, xy, hazards=hazards):
            return xy
    raise GoalError(f"scene {scene.name!r}: no clear start found in {tries} draws")


def sample_cases(scene: SceneGraph, n: int, seed: int, radius: float = 0.2, clauses: int = 2, literals: int = 2) -> list[RealCase]:
    """n cases; a start whose place reaches too few places for the goal is drawn again."""
    out: list[RealCase] = []
    for i in range(n):
        rng = random.Random(seed * 100_003 + i)
        while True:
            xy = clear_start(scene, Robot(start=(0.0, 0.0, 0.0), radius=radius), rng)
            home = scene.place_at(*xy)
            assert home is not None  # clear_start checked it
            try:
                goal = sample_goal(scene, {}, home.id, clauses, literals, rng.randrange(2**31), kinds=("visit", "avoid"))
            except GoalError:
                continue
            out.append(RealCase(i, xy, format_goal(goal)))
            break
    return out


def case_problem(scene: SceneGraph, case: RealCase, radius: float = 0.2, scene_path: Path | None = None) -> Problem:
    robot = Robot(start=(case.start[0], case.start[1], 0.0), radius=radius)
    return Problem(scene=scene, robot=robot, goal=case.goal, scene_path=scene_path, name=f"{scene.name}-{case.index}")


# --- retrieval on real scenes (the decisive-failures protocol) ----------------------------------
def standing_objects(scene: SceneGraph) -> tuple[str, ...]:
    """Objects whose position lies in a place: the ones a retrieval case makes movable."""
    return tuple(o.id for o in scene.objects if scene.place_at(*o.xy) is not None)


def _within_hops(scene: SceneGraph, place: str, lo: int, hi: int) -> list[str]:
    """Traversable places lo..hi place-graph hops from `place` (breadth first)."""
    depth = {place: 0}
    frontier = [place]
    for d in range(1, hi + 1):
        frontier = [nb for p in frontier for nb in scene.adjacency[p]
                    if nb not in depth and scene.place_index[nb].traversable and depth.setdefault(nb, d) == d]
    return sorted(p for p, d in depth.items() if lo <= d <= hi)


def crowded_places(scene: SceneGraph, k: int = 5) -> tuple[str, ...]:
    """The k traversable places that hold the most standing objects (ties by id)."""
    count: dict[str, int] = {}
    for oid in standing_objects(scene):
        here = scene.place_at(*scene.object(oid).xy)
        if here is not None and here.traversable:
            count[here.id] = count.get(here.id, 0) + 1
    return tuple(sorted(count, key=lambda p: (-count[p], p))[:k])


def retrieval_cases(scene: SceneGraph, n: int, seed: int, radius: float = 0.2, crowded: bool = False) -> list[RealCase]:
    """n cases: `(ObjectAtPlace O P)` for a standing object O and a place P 1-4 hops from O's
    place, every odd case with a `(VisitedPlace Q)` too (Q reachable from the start); clear starts.
    `crowded`: P is one of the five most crowded places (`crowded_places`) and O an object
    standing 1-4 hops from it (any other standing object when none does)."""
    objects = standing_objects(scene)
    targets = crowded_places(scene) if crowded else ()
    out: list[RealCase] = []
    for i in range(n):
        rng = random.Random(seed * 100_003 + i)
        xy = clear_start(scene, Robot(start=(0.0, 0.0, 0.0), radius=radius), rng)
        obj, target = _crowded_target(scene, objects, targets, rng) if crowded else _near_target(scene, objects, rng)
        goal: Formula = object_at(obj, target)
        if i % 2:
            here = scene.place_at(*xy)
            assert here is not None  # clear_start checked it
            goal = And((goal, visited(rng.choice(scene.reachable(here.id)))))
        out.append(RealCase(i, xy, format_goal(goal)))
    return out


def _home(scene: SceneGraph, obj: str) -> str:
    home = scene.place_at(*scene.object(obj).xy)
    assert home is not None  # standing_objects checked it
    return home.id


def _near_target(scene: SceneGraph, objects: tuple[str, ...], rng: random.Random) -> tuple[str, str]:
    obj = rng.choice(objects)
    home = _home(scene, obj)
    return obj, rng.choice(_within_hops(scene, home, 1, 4) or [home])


def _crowded_target(scene: SceneGraph, objects: tuple[str, ...], targets: tuple[str, ...], rng: random.Random) -> tuple[str, str]:
    target = rng.choice(targets)
    near = set(_within_hops(scene, target, 1, 4))
    pool = [o for o in objects if _home(scene, o) in near] or [o for o in objects if _home(scene, o) != target]
    return rng.choice(pool), target


def retrieval_problem(scene: SceneGraph, case: RealCase, radius: float = 0.2) -> Problem:
    robot = Robot(start=(case.start[0], case.start[1], 0.0), radius=radius)
    return Problem(scene=scene, robot=robot, goal=case.goal, domain="retrieval", movable=standing_objects(scene),
                   name=f"{scene.name}-retrieval-{case.index}")
