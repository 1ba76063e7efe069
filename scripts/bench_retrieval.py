"""Retrieval benchmark: the b45 real-robot task and sampled city retrieval goals, both encodings.

    python scripts/bench_retrieval.py [--goals 10] [--direct-goals N] [--repeats 3]
                                      [--encodings relaxed,direct] [--time-limit 60] [--write-problem]

Each city goal moves one trash bin into a place a few place-graph hops from where it stands,
visits one place and avoids another, all within `--radius` metres of the robot start
(`problems/city.problem.json`'s start and suspicious objects; every trash bin is movable).
Times are in-process with the scene loaded and one Fast Downward worker pool shared by all solves
(solve + verification, as `stats.time_total`;
one Fast Downward call may use the whole time limit); `--direct-goals` runs the direct encoding on
the first N city goals only (its task has every place of the city);
every solved plan is checked again with the verifier. `--write-problem` writes the first sampled
goal as problems/city-retrieval.problem.json.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
from dataclasses import replace
from pathlib import Path

from shapely.geometry import Point

from sgplan.bench.timing import IN_PROCESS, Timing
from sgplan.goals import And, Not, format_goal, object_at, visited
from sgplan.io import atomic_write_text
from sgplan.problem import Problem, load_problem, problem_to_dict
from sgplan.solve import SolveOptions, solve
from sgplan.task import TaskPlanner
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parent.parent / "problems"


def city_problem() -> Problem:
    base = load_problem(ROOT / "city.problem.json")
    bins = tuple(o.id for o in base.scene.objects if o.label == "trash_bin")
    return replace(base, domain="retrieval", movable=bins, name="city-retrieval")


def _hops(problem: Problem, place: str, lo: int, hi: int) -> list[str]:
    """Traversable places between lo and hi place-graph hops from `place`."""
    g, idx = problem.scene.graph, problem.scene.place_index
    depth = {place: 0}
    frontier = [place]
    while frontier and depth[frontier[0]] < hi:
        nxt = []
        for p in frontier:
            for nb in g.adj[p]:
                if nb not in depth and idx[nb].traversable:
                    depth[nb] = depth[p] + 1
                    nxt.append(nb)
        frontier = nxt
    return sorted(p for p, d in depth.items() if lo <= d <= hi)


def sample_goal(problem: Problem, seed: int, radius: float) -> str:
    """One move, one visit, one avoid, near the start; reproducible from `seed`."""
    rng = random.Random(seed)
    scene = problem.scene
    start = problem.robot.start_xy
    start_place = problem.start_place.id
    near = [p for p in scene.reachable(start_place) if math.dist(scene.place(p).centroid, start) <= radius and p != start_place]
    bins = [o for o in problem.movable if math.dist(scene.object(o).xy, start) <= radius and scene.place_at(*scene.object(o).xy)]
    obj = rng.choice(sorted(bins))
    home = scene.place_at(*scene.object(obj).xy).id  # type: ignore[union-attr]
    clear = [p for p in _hops(problem, home, 2, 5) if not scene.objects_intersecting(Point(scene.place(p).centroid), 1.0)]
    target = rng.choice(clear)
    visit = rng.choice([p for p in near if p not in (target, home)])
    avoid = rng.choice([p for p in near if p not in (target, home, visit)])
    return format_goal(And((object_at(obj, target), visited(visit), Not(visited(avoid)))))


def run(problem: Problem, encoding: str, time_limit: float, planner: TaskPlanner, seed: int = 0) -> tuple[str, float]:
    opts = SolveOptions(encoding=encoding, time_limit=time_limit, planner_time_limit=time_limit, seed=seed)
    r = solve(problem, opts, task_planner=planner)
    status = r.plan.status
    if status == "solved" and not verify_plan(r.plan, problem).valid:
        status = "invalid"
    return status, float(r.plan.stats.get("time_total", math.nan))


def report(name: str, encoding: str, results: list[tuple[str, float]]) -> dict:
    times = [t for s, t in results if s == "solved"]
    row = {
        "map": name,
        "encoding": encoding,
        "solved": sum(s == "solved" for s, _ in results),
        "runs": len(results),
        "median_s": round(Timing(tuple(times)).median, 3) if times else None,
        "measured": f"{IN_PROCESS} (the solver's time_total)",
        "statuses": [s for s, _ in results],
    }
    print(json.dumps(row), flush=True)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--goals", type=int, default=10)
    ap.add_argument("--direct-goals", type=int, default=None, help="city goals for the direct encoding (default: all)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of the b45 task (seeds 0..n-1)")
    ap.add_argument("--skip-b45", action="store_true")
    ap.add_argument("--encodings", default="relaxed,direct")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--radius", type=float, default=120.0)
    ap.add_argument("--write-problem", action="store_true")
    a = ap.parse_args(argv)
    with TaskPlanner() as planner:  # one Fast Downward worker pool for every solve, as a service would
        return _bench(a, planner)


def _bench(a: argparse.Namespace, planner: TaskPlanner) -> int:
    encodings = a.encodings.split(",")
    b45 = load_problem(ROOT / "b45-retrieval.problem.json")
    for enc in encodings if not a.skip_b45 else ():
        report("b45", enc, [run(b45, enc, a.time_limit, planner, seed) for seed in range(a.repeats)])
    city = city_problem()
    goals = [sample_goal(city, seed, a.radius) for seed in range(a.goals)]
    if a.write_problem:
        doc = problem_to_dict(replace(city, goal=goals[0]), relative_to=ROOT)
        atomic_write_text(ROOT / "city-retrieval.problem.json", json.dumps(doc, indent=1) + "\n")
    for enc in encodings:
        n = a.direct_goals if enc == "direct" and a.direct_goals is not None else len(goals)
        report("city", enc, [run(replace(city, goal=g), enc, a.time_limit, planner) for g in goals[:n]])
    return 0


if __name__ == "__main__":
    sys.exit(main())
