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
from sgplan.goals import format_goal
from sgplan.bench.sampler import sample_goal
from sgplan.motion.freespace import point_free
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
