"""Compile-time benchmark: relaxed (3,3) goals and the direct encoding on the city map.

    python scripts/bench_compile.py [--goals 20] [--seed 0]

Uses problems/city.problem.json when present (else the city generator, else a 134x134 grid),
samples 20 seeded (3 clauses x 3 literals) goals, and prints the median relaxed compile time
and the direct encoding time. Scene loading and the first (cache-filling) call are excluded.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
from pathlib import Path

from sgplan.compile import compile_problem
from sgplan.goals import format_goal, visited
from sgplan.bench.sampler import sample_goal
from sgplan.bench.timing import Timing, in_process
from sgplan.problem import Problem, Robot, load_problem

ROOT = Path(__file__).resolve().parents[1]


def city_problem() -> Problem:
    path = ROOT / "problems" / "city.problem.json"
    if path.is_file():
        return load_problem(path)
    try:
        from sgplan.scene.generators.city import generate

        scene = generate(0)
    except ImportError:  # no generator: a plain 134x134 grid (~17.9k places)
        from tests.test_compile import grid_scene  # type: ignore[import-not-found]

        scene = grid_scene(134, 134)
    start = next(p for p in scene.places if p.traversable)
    x, y = start.centroid
    return Problem(scene=scene, robot=Robot(start=(x, y, 0.0)), goal=format_goal(visited(start.id)), name="city")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    prob = city_problem()
    scene = prob.scene
    print(f"scene {scene.name}: {len(scene.places):,} places, {len(scene.edges):,} edges, {len(scene.objects):,} objects")
    start = prob.start_place.id
    compile_problem(prob, "relaxed")  # warm the scene's lazy indexes once
    problems = [dataclasses.replace(prob, goal=format_goal(sample_goal(scene, prob.suspicious, start, 3, 3, args.seed + k)))
                for k in range(args.goals)]
    timings, tasks = zip(*(in_process(lambda p=p: compile_problem(p, "relaxed")) for p in problems))
    relaxed = Timing(tuple(t.seconds[0] for t in timings))
    print(relaxed.line(f"relaxed (3,3), one run per goal over {len(problems)} goals", "ms")
          + f"; median {statistics.median(len(t[0].places) for t in tasks):.0f} places kept")
    timing, (task,) = in_process(lambda: compile_problem(problems[0], "direct"))
    print(timing.line("direct") + f": {len(task.places):,} places, {task.problem_pddl.count('(Motion '):,} Motion facts, "
          f"{len(task.problem_pddl) / 1e6:.1f} MB problem.pddl")


if __name__ == "__main__":
    main()
