"""Real perception scene graphs (b45, mp3d, apartment): the relaxed encoding loses no plan.

Goals and clear starts come from `sgplan.bench.realcases` (robot radius 0.2 m). Whether the place
graph alone allows a goal is decided here independently, on networkx: some clause has all its
visited places in the start's connected component once its avoided places are removed.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest
from shapely.geometry import Point

from sgplan.bench.realcases import case_problem, sample_cases
from sgplan.goals import parse_goal, to_dnf
from sgplan.load import load_any
from sgplan.problem import Problem, Robot
from sgplan.solve import SolveOptions, solve
from sgplan.verify import verify_plan

REAL = Path(__file__).resolve().parent / "data" / "real"
SCENES = {
    "b45": "b45_mesh_places.json",
    "mp3d": "mp3d_x8F5xyUWy9e_places3d.json",
    "apartment": "uhumans_apartment_places3d.json",
}


def _scene(name: str):
    return load_any(REAL / SCENES[name])[0]


def place_graph_allows(problem: Problem) -> bool:
    """Some clause has a walk over the place graph from the start that visits its places and
    never enters its avoided ones (places whose interior holds the start are visited at time 0)."""
    scene = problem.scene
    g = scene.graph.subgraph(p.id for p in scene.places if p.traversable)
    x, y = problem.robot.start_xy
    inside = {p.id for p in scene.places if p.polygon.contains(Point(x, y))}
    homes = {p.id for p in scene.places if p.polygon.intersects(Point(x, y)) and p.traversable}
    for clause in to_dnf(parse_goal(problem.goal)):
        visit = {lit.atom.args[0] for lit in clause if lit.positive}
        avoid = {lit.atom.args[0] for lit in clause if not lit.positive}
        if avoid & inside:
            continue
        rest = g.subgraph(set(g) - avoid)
        reach = set().union(*(nx.node_connected_component(rest, h) for h in homes - avoid))
        if visit <= reach:
            return True
    return False


def _solved_and_valid(problem: Problem, encoding: str, time_limit: float = 60.0) -> str:
    plan = solve(problem, SolveOptions(encoding=encoding, time_limit=time_limit)).plan
    if plan.status == "solved":
        verdict = verify_plan(plan, problem)
        assert verdict.valid, f"{problem.name} {encoding}: {verdict.violation}"
    return plan.status


def test_reported_mp3d_goal_is_solved_by_the_relaxed_encoding() -> None:
    # Issue 8: relaxed said infeasible (every move "blocked") while direct found a plan.
    scene = _scene("mp3d")
    goal = "(or (and (not (VisitedPlace p7219)) (VisitedPlace p7465)) (and (VisitedPlace p2705) (VisitedPlace p2234)))"
    problem = Problem(scene=scene, robot=Robot(start=(4.4935, -1.8872, 0.0), radius=0.2), goal=goal)
    assert _solved_and_valid(problem, "relaxed") == "solved"


def _compare(name: str, goals: int, direct: int, time_limit: float) -> tuple[int, int]:
    """Solve `goals` sampled cases relaxed (the first `direct` also direct): every plan validates,
    and a goal direct solves is solved relaxed. Returns (allowed by the place graph, solved of those)."""
    scene = _scene(name)
    allowed = solved = 0
    for case in sample_cases(scene, goals, seed=8):
        problem = case_problem(scene, case)
        relaxed = _solved_and_valid(problem, "relaxed", time_limit)
        if case.index < direct and _solved_and_valid(problem, "direct", time_limit) == "solved":
            assert relaxed == "solved", f"{name} #{case.index}: direct solved {case.goal}, relaxed {relaxed}"
        if place_graph_allows(problem):
            allowed += 1
            solved += relaxed == "solved"
    return allowed, solved


def test_relaxed_solves_what_the_place_graph_allows_on_real_scenes() -> None:
    # 5 goals a scene, pooled; the first also direct. The full protocol is the slow test below.
    counts = [_compare(name, goals=5, direct=1, time_limit=30) for name in SCENES]
    allowed, solved = (sum(c) for c in zip(*counts))
    assert allowed >= 10 and solved >= 0.9 * allowed, counts


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SCENES))
def test_relaxed_never_loses_a_direct_plan_on_real_scenes(name: str) -> None:
    allowed, solved = _compare(name, goals=20, direct=20, time_limit=60)
    assert allowed >= 10 and solved >= 0.9 * allowed, (allowed, solved)


def test_places_whose_interior_holds_the_start_are_visited_at_time_0() -> None:
    # mp3d's 3D places overlap: the start lies inside p1842 (the start place), p1862 and p1890.
    scene = _scene("mp3d")
    robot = Robot(start=(1.0273695230738307, 7.207324555556558, 0.0), radius=0.2)
    goal = "(or (and (not (VisitedPlace p1890)) (not (VisitedPlace p1862))) (and (VisitedPlace p2250) (VisitedPlace p1890)))"
    assert _solved_and_valid(Problem(scene=scene, robot=robot, goal=goal), "relaxed") == "solved"
    plan = solve(Problem(scene=scene, robot=robot, goal="(not (VisitedPlace p1890))"), SolveOptions()).plan
    assert plan.status == "infeasible" and plan.stats["planner_calls"] == 0
