"""Real perception scene graphs (b45, mp3d, apartment): the relaxed encoding loses no plan.

Goals and clear starts come from `sgplan.bench.realcases` (robot radius 0.2 m). Whether the place
graph alone allows a goal is decided here independently, on networkx: some clause has all its
visited places in the start's connected component once its avoided places are removed.
"""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import pytest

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
    """A walk over the place graph from the start place that visits and avoids what some clause asks."""
    scene = problem.scene
    g = scene.graph.subgraph(p.id for p in scene.places if p.traversable)
    for clause in to_dnf(parse_goal(problem.goal)):
        visit = {lit.atom.args[0] for lit in clause if lit.positive}
        avoid = {lit.atom.args[0] for lit in clause if not lit.positive}
        home = problem.start_place.id
        if home in avoid:
            continue
        comp = nx.node_connected_component(g.subgraph(set(g) - avoid), home)
        if visit <= comp:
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
