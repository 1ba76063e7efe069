"""Wide disjunctions are planned a few alternatives at a time, nearest first, and stay complete:
the narrowed goal entails the goal, the kept alternatives are the nearest by an independent
shortest-path oracle, a solved plan verifies on the whole goal, and a goal none of whose
alternatives can be reached is still proved infeasible (after widening), not timed out."""

from __future__ import annotations

import math
import time

import networkx as nx
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.goals import And, Not, Or, format_goal, visited
from sgplan.problem import Problem, Robot, load_problem
from sgplan.scene.generators import generate
from sgplan.solve import SolveOptions, solve
from sgplan.solve.narrow import narrow
from sgplan.verify import verify_plan

GRID = generate("grid", 0, 7)


def _oracle(scene, start: str) -> dict[str, float]:  # type: ignore[no-untyped-def]
    g = nx.Graph()
    for a, b in scene.graph.edges:
        pa, pb = scene.place_index[a], scene.place_index[b]
        if pa.traversable and pb.traversable:
            g.add_edge(a, b, w=math.dist(pa.centroid, pb.centroid))
    return nx.single_source_dijkstra_path_length(g, start, weight="w")


@settings(max_examples=30, deadline=None)
@given(st.lists(st.sampled_from([p.id for p in GRID.places]), min_size=1, max_size=40, unique=True), st.integers(1, 12))
def test_each_wide_or_keeps_its_nearest_alternatives_and_entails_the_goal(places: list[str], width: int) -> None:
    start = GRID.places[0]
    problem = Problem(scene=GRID, robot=Robot(start=(*start.centroid, 0.0), radius=0.1), goal="(VisitedPlace %s)" % places[0])
    goal = And((Or(tuple(visited(p) for p in places)), Not(visited(places[-1]))))
    got = narrow(goal, problem, width)
    assert got.whole == (len(places) <= width)
    kept = got.goal.args[0].args  # type: ignore[union-attr]
    assert set(kept) <= set(goal.args[0].args) and len(kept) == min(width, len(places))
    assert got.goal.args[1] == goal.args[1]  # outside the `or`, nothing changes
    dist = _oracle(GRID, start.id)
    worst_kept = max(dist[a.args[0]] for a in kept)
    left_out = [dist[p] for p in places if visited(p) not in kept]
    assert all(d >= worst_kept - 1e-9 for d in left_out)


def test_visiting_any_road_place_of_the_city_is_planned_for_the_nearest_and_verified() -> None:
    # 7,885 alternatives: planned whole, the relaxed task would have 62 million moves.
    problem = load_problem("problems/city.problem.json")
    from dataclasses import replace

    for goal in ("(exists (?p - road) (VisitedPlace ?p))",  # and two of them, 17,921 atoms:
                 "(and (exists (?p - road) (VisitedPlace ?p)) (exists (?p - sidewalk) (VisitedPlace ?p)))"):
        wide = replace(problem, goal=goal)
        t0 = time.perf_counter()
        plan = solve(wide, SolveOptions(time_limit=60)).plan
        assert plan.status == "solved", plan.message
        assert verify_plan(plan, wide).valid
        assert time.perf_counter() - t0 < 60


def test_visiting_every_room_of_the_office_keeps_one_place_per_room_and_verifies() -> None:
    # 43 rooms of 10-25 places: planned whole, 538 poses and 289,000 moves, which the translator
    # did not get through in 90 s (1.9 GB).
    from dataclasses import replace

    problem = replace(load_problem("problems/office.problem.json"), goal="(forall (?r - region) (VisitedRegion ?r))")
    plan = solve(problem, SolveOptions(time_limit=120)).plan
    assert plan.status == "solved", plan.message
    assert plan.stats["kept_places"] <= 2 * len(problem.scene.regions)
    assert verify_plan(plan, problem).valid


def test_a_wide_goal_no_alternative_of_which_can_be_reached_is_proved_infeasible_after_widening() -> None:
    # The alley closed by a plain barrel for a 1.25 m robot (tests/test_completeness.py): the
    # place graph reaches the 19 places beyond it, the free space does not. With 4 alternatives
    # at a time the solver must widen to all 19 before the proof counts.
    scene = generate("alley", 0)
    robot = Robot(start=(1.5, 3.0, 0.0), radius=1.25)
    bx = scene.object("O0").xy[0]
    far = [p.id for p in scene.places if p.traversable and p.centroid[0] > bx + 2]
    assert len(far) > 8
    problem = Problem(scene=scene, robot=robot, goal=format_goal(Or(tuple(visited(p) for p in far))))
    plan = solve(problem, SolveOptions(time_limit=60, width=4)).plan
    assert plan.status == "infeasible", plan.message
    assert plan.stats["tasks_compiled"] >= 4  # 4, 8, 16, then all 19
    near = [p.id for p in scene.places if p.traversable and p.centroid[0] < bx - 3]
    reachable = Problem(scene=scene, robot=robot, goal=format_goal(Or(tuple(visited(p) for p in far + near[-1:]))))
    plan = solve(reachable, SolveOptions(time_limit=60, width=4)).plan
    assert plan.status == "solved" and verify_plan(plan, reachable).valid


def test_a_task_too_large_to_compile_in_time_ends_in_a_timeout_that_says_so() -> None:
    # Every road place (an `and` of 7,885 visits: nothing to narrow) is 62 million moves; the
    # drive estimates give up at the time limit instead of running for many minutes past it.
    from dataclasses import replace

    problem = replace(load_problem("problems/city.problem.json"), goal="(forall (?p - road) (VisitedPlace ?p))")
    t0 = time.perf_counter()
    # 10 s: loading the city and narrowing end well before it, also on a loaded machine
    plan = solve(problem, SolveOptions(time_limit=10)).plan
    assert plan.status == "timeout"
    assert "estimating the drives between 7,887 poses" in plan.message
    assert plan.explanation[0].kind == "timeout" and "compiling" in plan.explanation[0].doing
    assert time.perf_counter() - t0 < 60  # it ran past 300 s before
