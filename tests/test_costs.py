"""Plans that drive the shortest way: action costs in the compiled PDDL, cost-aware searches, and
the plan's path_length / plan_cost / cost_optimal. Real Fast Downward, real scenes (the shipped
office map), plans verified on the full scene; orders are checked against place-graph distances
computed here with networkx (an oracle independent of sgplan's cost estimates)."""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import replace
from pathlib import Path

import networkx as nx
import pytest

from sgplan.compile import compile_problem
from sgplan.compile.costs import ACTION_COST, MOVE_STOP, UNITS_PER_M
from sgplan.plan import FollowPath
from sgplan.problem import Problem, load_problem
from sgplan.solve import SolveOptions, solve
from sgplan.task import GroundAction, PlannerConfig, PlannerStatus, iter_skeletons
from sgplan.verify import verify_plan, visited_places

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "pddl"


@pytest.fixture(scope="module")
def office() -> Problem:
    return load_problem(ROOT / "problems" / "office.problem.json")


def _visit_problem(office: Problem, places: list[str], goal: str | None = None) -> Problem:
    goal = goal or "(and " + " ".join(f"(VisitedPlace {p})" for p in places) + ")"
    return replace(office, goal=goal, suspicious={}, name="office-visits")


def _graph_distance(office: Problem):  # type: ignore[no-untyped-def]
    """Shortest place-graph paths between centroids (networkx, traversable places only)."""
    g = office.scene.graph.subgraph([p.id for p in office.scene.places if p.traversable])
    start = office.start_place.id
    memo: dict[str, dict[str, float]] = {}

    def d(a: str, b: str) -> float:
        if a not in memo:
            memo[a] = nx.single_source_dijkstra_path_length(g, a, weight="weight")
        return memo[a][b]

    return start, d


def _solved(problem: Problem, options: SolveOptions = SolveOptions(time_limit=120.0)):  # type: ignore[no-untyped-def]
    result = solve(problem, options)
    assert result.plan.status == "solved", result.plan.message
    verdict = verify_plan(result.plan, problem)
    assert verdict.valid and verdict.goal_satisfied, verdict.violation
    return result


def _path(plan) -> list[tuple[float, float]]:  # type: ignore[no-untyped-def]
    pts: list[tuple[float, float]] = []
    for step in plan.motion:
        if isinstance(step, FollowPath):
            pts.extend(step.path if not pts else step.path[1:])
    return pts


def test_a_disjunction_is_satisfied_by_its_cheaper_clause(office: Problem) -> None:
    start, d = _graph_distance(office)
    traversable = sorted((p.id for p in office.scene.places if p.traversable and p.id != start), key=lambda p: d(start, p))
    near, far = traversable[20:22], traversable[-1:]
    # The far clause has fewer places: a search that counts actions (lama-first) takes it.
    goal = f"(or (VisitedPlace {far[0]}) (and (VisitedPlace {near[0]}) (VisitedPlace {near[1]})))"
    problem = _visit_problem(office, [], goal)
    plan = _solved(problem).plan
    seen = set(visited_places(problem.scene, _path(plan)))
    assert set(near) <= seen
    assert not set(far) & seen
    # Never as far as the far clause's place: it is at least this far in a straight line.
    xy = problem.robot.start_xy
    assert plan.stats["path_length"] < min(problem.scene.place(p).polygon.exterior.distance(_pt(xy)) for p in far)


def _pt(xy):  # type: ignore[no-untyped-def]
    from shapely.geometry import Point

    return Point(xy)


def _unique_best_order(office: Problem, d, start: str) -> tuple[list[str], tuple[str, ...]]:  # type: ignore[no-untyped-def]
    """Four places whose best visiting order from the start (place-graph distances) beats every
    other order by 10 %: a deterministic scan over the office's places."""
    ids = [p.id for p in office.scene.places if p.traversable and p.id != start]
    for k in range(0, len(ids) - 120, 37):
        four = [ids[k], ids[k + 40], ids[k + 80], ids[k + 120]]
        tours = sorted((sum(d(a, b) for a, b in zip((start, *o), o)), o) for o in itertools.permutations(four))
        if tours[1][0] > 1.1 * tours[0][0] and tours[0][1] != tuple(four):
            return four, tours[0][1]
    raise AssertionError("no office case with a unique best order")


def test_the_plan_takes_the_unique_best_of_the_visiting_orders(office: Problem) -> None:
    start, d = _graph_distance(office)
    four, best = _unique_best_order(office, d, start)
    result = _solved(_visit_problem(office, four))
    assert result.task is not None
    order = [result.task.place_of(a.args[2]) for a in result.plan.actions if a.name == "moveRelaxed"]
    assert order == list(best)
    assert result.plan.stats["cost_optimal"] is True


def test_the_fast_search_keeps_lama_first_and_claims_no_optimality(office: Problem) -> None:
    plan = _solved(_visit_problem(office, ["P100", "P300", "P500"]), SolveOptions(search="fast", time_limit=120.0)).plan
    assert plan.stats["cost_optimal"] is False
    assert isinstance(plan.stats["plan_cost"], int)


def test_stats_say_how_far_the_plan_drives(office: Problem) -> None:
    plan = _solved(_visit_problem(office, ["P120", "P420"])).plan
    pts = _path(plan)
    assert plan.stats["path_length"] == pytest.approx(sum(math.dist(a, b) for a, b in zip(pts, pts[1:])), abs=1e-3)
    moves = [a for a in plan.actions if a.name.startswith("move")]
    # Only moves here: the cost is their estimated drive, in centimetres.
    assert plan.stats["plan_cost"] >= len(moves)
    assert plan.stats["plan_cost"] / UNITS_PER_M < 1.5 * plan.stats["path_length"]


def _costs(problem_pddl: str) -> dict[tuple[str, str], int]:
    return {(a, b): int(c) for a, b, c in re.findall(r"\(= \(MoveCost (\S+) (\S+)\) (\d+)\)", problem_pddl)}


def _cost_of(plan: tuple[GroundAction, ...], costs: dict[tuple[str, str], int]) -> int:
    return sum(costs[(a.args[0], a.args[1])] if a.name.startswith("move") else ACTION_COST for a in plan)


def test_later_skeletons_cost_what_their_actions_cost(office: Problem) -> None:
    # The SAS-level forbidding adds zero-cost helper steps: a later skeleton's cost is its own
    # actions' costs, recomputed here from the PDDL, and no skeleton of an optimal search is
    # cheaper than the one before it.
    task = compile_problem(_visit_problem(office, ["P120", "P420", "P300"]), "relaxed")
    config = PlannerConfig(search="astar(hmax())", optimal=True)
    results = list(iter_skeletons(task.domain_pddl, task.problem_pddl, config, max_skeletons=3, distinct="actions"))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 3
    costs = _costs(task.problem_pddl)
    assert [r.cost for r in results] == [_cost_of(r.plan, costs) for r in results]
    assert results[0].cost <= results[1].cost <= results[2].cost
    assert all(r.optimal for r in results)


def _switches(n: int) -> tuple[str, str]:
    domain = """(define (domain switches) (:requirements :typing :negative-preconditions :action-costs)
  (:types bit) (:predicates (on ?b - bit)) (:functions (total-cost) - number)
  (:action set :parameters (?b - bit) :precondition (not (on ?b))
    :effect (and (on ?b) (increase (total-cost) 1))))"""
    bits = " ".join(f"b{i}" for i in range(n))
    problem = (f"(define (problem s) (:domain switches) (:objects {bits} - bit) (:init (= (total-cost) 0))"
               f" (:goal (and {' '.join(f'(on b{i})' for i in range(n))})) (:metric minimize (total-cost)))")
    return domain, problem


def test_the_satisficing_search_takes_over_when_the_optimal_one_runs_out_of_time() -> None:
    # Blind A* must look at all 2^26 subsets cheaper than the plan; greedy search walks straight in.
    domain, problem = _switches(26)
    config = PlannerConfig(search="astar(blind())", optimal=True, cap=1.0, fallback="lazy_greedy([ff()])")
    (result,) = list(iter_skeletons(domain, problem, config, max_skeletons=1))
    assert result.status is PlannerStatus.SOLVED and len(result.plan) == 26
    assert result.optimal is False
    assert len(result.commands) == 2 and "astar(blind())" in result.commands[0] and "lazy_greedy" in result.commands[1]


def test_an_optimal_search_marks_its_plan_optimal_and_proves_unsolvable() -> None:
    domain, problem = _switches(3)
    (ok,) = list(iter_skeletons(domain, problem, PlannerConfig(search="astar(blind())", optimal=True, cap=5.0,
                                                               fallback="lazy_greedy([ff()])"), max_skeletons=1))
    assert ok.status is PlannerStatus.SOLVED and ok.optimal and ok.cost == 3
    (none,) = list(iter_skeletons((DATA / "inspect-domain.pddl").read_text(), (DATA / "inspect-unsolvable.pddl").read_text(),
                                  PlannerConfig(search="astar(hmax())", optimal=True)))
    assert none.status is PlannerStatus.UNSOLVABLE and none.returncode in (10, 11) and not none.optimal


def test_the_cli_reports_the_drive_and_takes_search_fast(tmp_path) -> None:
    from click.testing import CliRunner

    from sgplan.cli import cli
    from sgplan.plan import load_plan, path_length

    problem = str(ROOT / "problems" / "alley.problem.json")
    for search, optimal in (("cost", True), ("fast", False)):
        out = tmp_path / f"{search}.json"
        r = CliRunner().invoke(cli, ["solve", problem, "-o", str(out), "--search", search])
        assert r.exit_code == 0, r.output
        plan = load_plan(out)
        assert plan.stats["cost_optimal"] is optimal
        assert plan.stats["path_length"] == pytest.approx(path_length(plan.motion), abs=1e-3) and plan.stats["path_length"] > 0
        assert "m driven" in r.output


def test_the_bench_database_gains_path_m(tmp_path) -> None:
    import sqlite3

    from sgplan.bench.db import COLUMNS, ResultsDB, iter_csv_rows

    old = tmp_path / "old.sqlite"
    with sqlite3.connect(old) as con:  # a file written before the column existed
        con.execute("CREATE TABLE trials (key TEXT PRIMARY KEY, suite TEXT NOT NULL, map TEXT NOT NULL, encoding TEXT NOT NULL,"
                    " setting TEXT NOT NULL, seed INTEGER NOT NULL, goal TEXT NOT NULL, status TEXT NOT NULL)")
        con.execute("INSERT INTO trials VALUES ('k0', 's', 'm', 'relaxed', 'x', 0, '(VisitedPlace P1)', 'solved')")
    db = ResultsDB(old)
    row = {"key": "k1", "suite": "s", "map": "m", "encoding": "relaxed", "setting": "x", "seed": 1,
           "goal": "(VisitedPlace P2)", "status": "solved", "path_m": 12.5}
    assert db.insert(row)
    rows = {r["key"]: r for r in db.rows()}
    assert rows["k1"]["path_m"] == 12.5 and rows["k0"]["path_m"] is None
    header = next(iter_csv_rows([]))
    assert "path_m" in header and "path_m" in COLUMNS


# --- refinement keeps a taut path over the whole move -------------------------------------------
def test_string_pulling_is_repeated_until_no_kink_is_left() -> None:
    from shapely.geometry import box

    from sgplan.motion.trajectory import WINDOW, shortcut, taut

    free = box(0, -1, 100, 1)
    zigzag = [(x, 0.5 if i % 2 else -0.5) for i, x in enumerate(range(0, 101, 1))]
    once, _bad = shortcut(free, zigzag)
    assert len(zigzag) > 3 * WINDOW and len(once) > 2  # one pass keeps a vertex every WINDOW
    assert taut(free, zigzag) == [zigzag[0], zigzag[-1]]


def test_where_two_windows_meet_no_kink_is_left() -> None:
    from shapely.geometry import box

    from sgplan.motion.trajectory import taut_join

    a, b = box(0, 0, 10, 2), box(10, 0, 20, 2)  # two windows' free spaces, side by side
    pts = [(1.0, 1.0), (9.0, 1.5), (10.0, 0.2), (11.0, 1.5), (19.0, 1.0)]
    assert taut_join(pts, 2, a, b) == 3
    assert pts == [(1.0, 1.0), (19.0, 1.0)]
    wall = [(1.0, 1.0), (10.0, 5.0), (19.0, 1.0)]  # the straight way leaves neither window
    assert taut_join(wall, 1, box(0, 0, 10, 6).difference(box(4, 0, 16, 4)), box(10, 0, 20, 6).difference(box(4, 0, 16, 4))) == 0


def test_office_routes_have_no_kink_a_free_straight_segment_removes(office: Problem) -> None:
    # Free space rebuilt here from the scene (places minus grown object disks), not the planner's.
    import random

    import shapely
    from shapely.geometry import LineString, Point

    from sgplan.motion import MotionPlanner

    scene, robot = office.scene, office.robot
    ground = shapely.union_all([p.polygon for p in scene.places if p.traversable])
    free = ground.difference(shapely.union_all([o.shape_at().buffer(o.clearance(robot.radius), 16) for o in scene.objects]))
    planner = MotionPlanner(scene, robot)
    rng = random.Random(5)
    spots = [p.centroid for p in scene.places if p.traversable and free.contains(Point(p.centroid))]
    routes = 0
    for _ in range(12):
        a, b = rng.sample(spots, 2)
        res = planner.plan(a, b)
        if not res.ok:
            continue
        routes += 1
        for u, w in zip(res.path[:-2], res.path[2:]):
            assert not free.buffer(-1e-6).covers(LineString([u, w])), (a, b, res.path)
    assert routes >= 8


def test_moves_between_places_of_different_goal_terms_cost_the_way_back_through_the_start(office: Problem) -> None:
    # A plan satisfies one term of the goal's DNF: between places of two terms the estimate is not
    # searched; such a move costs start -> one + start -> other, so it is never a shortcut.
    goal = "(or (and (VisitedPlace P100) (VisitedPlace P300)) (and (VisitedPlace P200) (VisitedPlace P400)))"
    task = compile_problem(_visit_problem(office, [], goal), "relaxed")
    c = _costs(task.problem_pddl)
    q = {p: task.pose_of_place(p) for p in ("P100", "P200", "P300", "P400")}
    via_start = c[("q0", q["P100"])] + c[("q0", q["P200"])]
    # one move's stop charge instead of two (move_cost), give or take the rounding of a sum
    assert via_start - MOVE_STOP - 1 <= c[(q["P100"], q["P200"])] <= via_start
    assert c[(q["P100"], q["P300"])] < c[("q0", q["P100"])] + c[("q0", q["P300"])]
    assert c[(q["P100"], q["P300"])] == c[(q["P300"], q["P100"])]
