"""The solver end to end: real Fast Downward, real OMPL, plans checked by the verifier."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sgplan.plan import FollowPath, InspectObject, load_plan
from sgplan.problem import Problem, Robot
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import scene_from_dict, write_scene

import scenes
from sgplan.solve import SolveOptions, solve
from sgplan.verify import verify_plan, visited_places

ROOT = Path(__file__).resolve().parents[1]


def grid_scene(w: int, h: int) -> SceneGraph:
    """2 m cells named C{i}_{j}."""
    return scenes.grid_scene(w, h, cell=2.0, pid=lambda i, j: f"C{i}_{j}")


def centre(i: int, j: int, cell: float = 2.0) -> tuple[float, float, float]:
    return ((i + 0.5) * cell, (j + 0.5) * cell, 0.0)


def alley_scene():  # type: ignore[no-untyped-def]
    """Two yards joined by one narrow alley; a barrel beside the alley (hazard closes it)."""
    places = [
        {"id": "West", "polygon": [[0, 0], [6, 0], [6, 6], [0, 6]], "terrain": "road"},
        {"id": "Alley", "polygon": [[6, 2.4], [12, 2.4], [12, 3.6], [6, 3.6]], "terrain": "road"},
        {"id": "East", "polygon": [[12, 0], [18, 0], [18, 6], [12, 6]], "terrain": "road"},
    ]
    objects = [
        {"id": "Barrel", "label": "barrel", "position": [9.0, 4.2, 0.0], "radius": 0.2},
        {"id": "Crate", "label": "crate", "position": [2.0, 5.0, 0.0], "radius": 0.3, "place": "West"},
    ]
    return scene_from_dict({"format": "sgplan-scene/1", "name": "alley", "places": places,
                            "edges": [["West", "Alley"], ["Alley", "East"]], "objects": objects})


FAST = SolveOptions(time_limit=60.0, seed=0)


def _check_solved(problem: Problem, result) -> None:  # type: ignore[no-untyped-def]
    assert result.plan.status == "solved", result.plan.message
    verdict = verify_plan(result.plan, problem)
    assert verdict.valid, verdict.violation
    assert verdict.goal_satisfied


def test_avoid_goal_detours_around_the_forbidden_place() -> None:
    scene = grid_scene(3, 3)
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 1)), goal="(and (VisitedPlace C2_1) (not (VisitedPlace C1_1)))")
    result = solve(prob, FAST)
    _check_solved(prob, result)
    path = [p for step in result.plan.motion if isinstance(step, FollowPath) for p in step.path]
    assert "C1_1" not in visited_places(scene, path)
    assert "C2_1" in visited_places(scene, path)


def test_avoid_goal_through_a_cut_place_is_infeasible() -> None:
    scene = grid_scene(3, 1)
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 0)), goal="(and (VisitedPlace C2_0) (not (VisitedPlace C1_0)))")
    result = solve(prob, FAST)
    assert result.plan.status == "infeasible"
    assert not result.plan.motion


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_negated_place_inside_a_disjunction(encoding: str) -> None:
    scene = grid_scene(3, 3)
    goal = "(and (VisitedPlace C2_2) (or (not (VisitedPlace C1_1)) (VisitedPlace C0_0)))"
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 1)), goal=goal)
    _check_solved(prob, solve(prob, SolveOptions(encoding=encoding)))


def test_incremental_solver_inspects_the_object_that_closes_the_only_road() -> None:
    scene = alley_scene()
    prob = Problem(scene=scene, robot=Robot(start=(3.0, 3.0, 0.0)), goal="(VisitedPlace East)",
                   suspicious={"Barrel": 2.0, "Crate": 1.0})
    result = solve(prob, SolveOptions(objects="incremental"))
    _check_solved(prob, result)
    assert InspectObject("Barrel") in result.plan.motion
    assert result.plan.stats["objects_added"] == ["Barrel"]
    # Only the blocking object joined the task; the crate stayed out.
    assert "Crate" not in {a for act in result.plan.actions for a in act.args}


def test_goal_objects_alone_cannot_pass_the_closed_road() -> None:
    prob = Problem(scene=alley_scene(), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(VisitedPlace East)", suspicious={"Barrel": 2.0})
    result = solve(prob, SolveOptions(objects="goal"))
    assert result.plan.status == "infeasible"


def test_all_objects_up_front_also_solves() -> None:
    prob = Problem(scene=alley_scene(), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(VisitedPlace East)",
                   suspicious={"Barrel": 2.0, "Crate": 1.0})
    result = solve(prob, SolveOptions(objects="all"))
    _check_solved(prob, result)


def test_inspection_goal_is_refined_to_a_pose_in_range() -> None:
    scene = alley_scene()
    prob = Problem(scene=scene, robot=Robot(start=(3.0, 3.0, 0.0)), goal="(and (Safe Crate) (VisitedPlace West))",
                   suspicious={"Crate": 1.0})
    result = solve(prob, FAST)
    _check_solved(prob, result)
    assert InspectObject("Crate") in result.plan.motion


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    w=st.integers(2, 4), h=st.integers(2, 4), data=st.data(),
)
def test_solved_plans_validate_and_relaxed_solves_whatever_direct_solves(w: int, h: int, data) -> None:  # type: ignore[no-untyped-def]
    cells = [(i, j) for i in range(w) for j in range(h)]
    start = data.draw(st.sampled_from(cells))
    visit = data.draw(st.sampled_from([c for c in cells if c != start]))
    avoid = data.draw(st.one_of(st.none(), st.sampled_from([c for c in cells if c not in (start, visit)] or [None])))
    goal = f"(VisitedPlace C{visit[0]}_{visit[1]})"
    if avoid is not None:
        goal = f"(and {goal} (not (VisitedPlace C{avoid[0]}_{avoid[1]})))"
    prob = Problem(scene=grid_scene(w, h), robot=Robot(start=centre(*start)), goal=goal)
    direct = solve(prob, SolveOptions(encoding="direct", time_limit=60))
    relaxed = solve(prob, SolveOptions(encoding="relaxed", time_limit=60))
    for res in (direct, relaxed):
        if res.plan.status == "solved":
            assert verify_plan(res.plan, prob).valid
    if direct.plan.status == "solved":
        assert relaxed.plan.status == "solved", relaxed.plan.message


# --- the CLI, as users run it --------------------------------------------------------------

def _sgplan(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_solve_cli_writes_a_plan_that_validate_accepts(tmp_path: Path) -> None:
    scene_path = tmp_path / "alley.scene.json"
    write_scene(alley_scene(), scene_path)
    out = tmp_path / "plan.json"
    r = _sgplan("solve", str(scene_path), "--start", "3,3", "--goal", "(VisitedPlace East)", "--suspicious", "Barrel",
                "--hazard-radius", "2.0", "-o", str(out), "--png", str(tmp_path / "plan.png"))
    assert r.returncode == 0, r.stderr
    assert load_plan(out).status == "solved"
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    prob_path = tmp_path / "alley.problem.json"
    prob_path.write_text(json.dumps({"format": "sgplan-problem/1", "scene": "alley.scene.json",
                                     "robot": {"start": [3, 3, 0]}, "suspicious": {"Barrel": {"hazard_radius": 2.0}},
                                     "goal": "(VisitedPlace East)"}))
    v = _sgplan("validate", str(out), str(prob_path))
    assert v.returncode == 0, v.stderr


def test_solve_cli_stdout_is_only_json(tmp_path: Path) -> None:
    scene_path = tmp_path / "g.scene.json"
    write_scene(grid_scene(3, 3), scene_path)
    r = _sgplan("solve", str(scene_path), "--start", "1,3", "--goal", "(VisitedPlace C2_2)", "-o", "-")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["status"] == "solved"


def test_solve_cli_infeasible_exit_code_and_plan_file(tmp_path: Path) -> None:
    scene_path = tmp_path / "g.scene.json"
    write_scene(grid_scene(3, 1), scene_path)
    out = tmp_path / "plan.json"
    r = _sgplan("solve", str(scene_path), "--start", "1,1", "--goal", "(and (VisitedPlace C2_0) (not (VisitedPlace C1_0)))", "-o", str(out))
    assert r.returncode == 5, r.stderr
    assert load_plan(out).status == "infeasible"


@pytest.mark.parametrize(
    "goal, needle",
    [("(VisitedPlace Nowhere)", "Nowhere"), ("(VisitedPlace C0_0", "goal"), ("(Safe C0_0)", "C0_0")],
)
def test_solve_cli_bad_goal_is_one_line_exit_2(tmp_path: Path, goal: str, needle: str) -> None:
    scene_path = tmp_path / "g.scene.json"
    write_scene(grid_scene(2, 2), scene_path)
    out = tmp_path / "plan.json"
    r = _sgplan("solve", str(scene_path), "--start", "1,1", "--goal", goal, "-o", str(out))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert needle in r.stderr.strip().splitlines()[-1]
    assert not out.exists()


def test_solve_cli_start_outside_the_map(tmp_path: Path) -> None:
    scene_path = tmp_path / "g.scene.json"
    write_scene(grid_scene(2, 2), scene_path)
    r = _sgplan("solve", str(scene_path), "--start", "50,50", "--goal", "(VisitedPlace C1_1)")
    assert r.returncode == 2
    assert "outside every traversable place" in r.stderr


def test_solve_cli_missing_planner_is_exit_3_and_no_plan_file(tmp_path: Path) -> None:
    scene_path = tmp_path / "g.scene.json"
    write_scene(grid_scene(2, 2), scene_path)
    out = tmp_path / "plan.json"
    r = _sgplan("solve", str(scene_path), "--start", "1,1", "--goal", "(VisitedPlace C1_1)", "-o", str(out),
                "--planner", str(tmp_path / "no-such-driver.py"))
    assert r.returncode == 3, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "no-such-driver.py" in last and "Traceback" not in r.stderr
    assert not out.exists()


def test_solve_cli_time_limit_gives_timeout_status_and_exit_4(tmp_path: Path) -> None:
    # The direct encoding of the 17,921-place city cannot even be translated in one second.
    out = tmp_path / "plan.json"
    r = _sgplan("solve", "problems/city.problem.json", "--encoding", "direct", "--time-limit", "1", "-o", str(out))
    assert r.returncode == 4, r.stderr
    assert load_plan(out).status == "timeout"
    assert "Traceback" not in r.stderr


def test_goal_start_and_suspicious_on_the_command_line_replace_a_problem_files_own(tmp_path: Path) -> None:
    # The same plan as the scene solved with those values given in full; the file's own goal
    # (P36, behind the barrel O0) is not what is planned.
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    given = ("--goal", "(VisitedPlace P5)", "--start", "P20", "--suspicious", "")
    r = _sgplan("solve", "problems/alley.problem.json", *given, "-o", str(a))
    assert r.returncode == 0, r.stderr
    r = _sgplan("solve", "problems/scenes/alley.scene.json", *given, "-o", str(b))
    assert r.returncode == 0, r.stderr
    pa, pb = load_plan(a), load_plan(b)
    assert pa.status == "solved" and pa.actions == pb.actions and pa.motion == pb.motion
    bad = _sgplan("solve", "problems/alley.problem.json", "--goal", "(VisitedPlace Nowhere)", "-o", str(tmp_path / "c.json"))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "Nowhere" in bad.stderr.strip().splitlines()[-1] and not (tmp_path / "c.json").exists()


def test_moving_an_object_the_problem_does_not_let_move_is_refused_at_once_and_says_why(tmp_path: Path) -> None:
    # b45: O27 stands in P6567. Without --movable nothing may move it: infeasible before any
    # planner call, the reason naming it; with --movable O27 the same goal is planned and checked.
    scene, out = "problems/scenes/b45_mesh_places.json", tmp_path / "plan.json"
    goal = ("--start", "P3095", "--goal", "(ObjectAtPlace O27 P1424)")
    r = _sgplan("solve", scene, *goal, "-o", str(out))
    assert r.returncode == 5, r.stderr
    plan = load_plan(out)
    assert plan.stats["planner_calls"] == 0
    (why,) = plan.explanation
    assert why.kind == "unsolvable_task" and why.objects == ("O27",) and why.places == ("P1424",)
    last = r.stderr.strip().splitlines()[-1]  # the one-line error is the reason itself
    assert last.startswith("sgplan: error: no plan: O27 cannot be moved") and "P6567" in last
    r = _sgplan("solve", scene, *goal, "--movable", "O27", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert any(a.name == "putDown" for a in load_plan(out).actions)
    lines = tmp_path / "goals.jsonl"
    lines.write_text(json.dumps({"goal": "(ObjectAtPlace O27 P1424)", "movable": ["O27"]}) + "\n")
    b = _sgplan("solve", scene, "--start", "P3095", "--goals", str(lines), "-o", "-")
    assert b.returncode == 0, b.stderr
    assert json.loads(b.stdout)["status"] == "solved"


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "problems").glob("*.problem.json")))
def test_shipped_problems_solve_and_validate(tmp_path: Path, name: str) -> None:
    out = tmp_path / "plan.json"
    r = _sgplan("solve", f"problems/{name}", "-o", str(out))
    assert r.returncode == 0, r.stderr
    v = _sgplan("validate", str(out), f"problems/{name}")
    assert v.returncode == 0, v.stderr + v.stdout


@pytest.mark.parametrize(
    "suspicious, needle",
    [({}, "collides with object 'H'"), ({"S": 2.5}, "hazard disk of suspicious object 'S'")],
)
def test_start_in_collision_is_bad_input(suspicious, needle) -> None:  # type: ignore[no-untyped-def]
    from sgplan.errors import ProblemError

    scene = scenes.grid_scene(3, 3, cell=2.0, objects={"H": (1.2, 1.0, 0.3), "S": (5.0, 1.0, 0.2)})
    start = (1.0, 1.0, 0.0) if not suspicious else (4.0, 1.0, 0.0)
    with pytest.raises(ProblemError, match=needle):
        Problem(scene=scene, robot=Robot(start=start), goal="(VisitedPlace P2_2)", suspicious=suspicious)


def test_refinement_of_a_skeleton_longer_than_the_recursion_limit() -> None:
    from sgplan.compile import compile_problem
    from sgplan.motion import MotionPlanner
    from sgplan.solve.refine import refine
    from sgplan.task import GroundAction

    scene = grid_scene(2, 1)
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 0)), goal="(VisitedPlace C1_0)")
    task = compile_problem(prob, "direct")
    qa, qb = task.pose_of_place("C0_0"), task.pose_of_place("C1_0")
    pa, pb = task.symbols.name("place", "C0_0"), task.symbols.name("place", "C1_0")
    moves = [GroundAction("move", ("q0", qb, pb))]
    for k in range(299):
        moves.append(GroundAction("move", (qb, qa, pa)) if k % 2 == 0 else GroundAction("move", (qa, qb, pb)))
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(150)
    try:
        out = refine(tuple(moves), task, prob, MotionPlanner(scene, prob.robot), frozenset())
    finally:
        sys.setrecursionlimit(old)
    assert out.motion is not None and len(out.motion) == 300


def test_incremental_solver_proves_infeasible_without_objects_the_motion_level_did_not_name() -> None:
    # A plain (not suspicious) object fills the corridor: no hazard to blame, no way through.
    scene = scenes.grid_scene(3, 1, cell=2.0, pid=lambda i, j: f"C{i}_{j}",
                              objects={"Wall": (3.0, 1.0, 0.9), "Far": (5.5, 1.5, 0.1)})
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 0)), goal="(VisitedPlace C2_0)", suspicious={"Far": 0.5})
    result = solve(prob, SolveOptions(objects="incremental"))
    assert result.plan.status == "infeasible"
    assert result.plan.stats["objects_added"] == []  # the suspicious object behind the wall is never blamed
    assert result.task is not None and "Far" not in result.task.objects
    blocked = [r for r in result.plan.explanation if r.kind == "blocked"]
    assert blocked and blocked[0].source == "C0_0" and blocked[0].places == ("C1_0", "C2_0")  # the wall stands in C1_0
    assert result.plan.stats["facts_learnt"]["motion_failed"] >= 2


def test_unreachable_avoid_clauses_are_dropped_before_planning() -> None:
    scene = grid_scene(3, 3)
    # The first clause needs C2_1 with the whole middle column avoided: impossible on the graph.
    goal = ("(or (and (VisitedPlace C2_1) (not (VisitedPlace C1_0)) (not (VisitedPlace C1_1)) (not (VisitedPlace C1_2)))"
            " (and (VisitedPlace C0_2) (not (VisitedPlace C1_1))))")
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 0)), goal=goal)
    result = solve(prob, FAST)
    _check_solved(prob, result)
    assert result.plan.stats["planner_calls"] == 1
    cut = Problem(scene=grid_scene(3, 1), robot=Robot(start=centre(0, 0)), goal="(and (VisitedPlace C2_0) (not (VisitedPlace C1_0)))")
    blocked = solve(cut, FAST)
    assert blocked.plan.status == "infeasible" and blocked.plan.stats["planner_calls"] == 0


def test_object_at_place_goal_uses_where_the_object_stands() -> None:
    scene = scenes.grid_scene(3, 1, cell=2.0, pid=lambda i, j: f"C{i}_{j}", objects={"Box": (5.0, 1.0, 0.2)})
    prob = Problem(scene=scene, robot=Robot(start=centre(0, 0)), goal="(and (ObjectAtPlace Box C2_0) (VisitedPlace C1_0))")
    _check_solved(prob, solve(prob, FAST))
    wrong = Problem(scene=scene, robot=Robot(start=centre(0, 0)), goal="(and (ObjectAtPlace Box C0_0) (VisitedPlace C1_0))")
    assert solve(wrong, FAST).plan.status == "infeasible"


@pytest.mark.parametrize("name", ["uhumans_apartment_places3d.json", "mp3d_x8F5xyUWy9e_places3d.json", "uhumans2_places3d_only.json"])
def test_real_hydra_scenes_solve_and_validate(name: str) -> None:
    """Visit a place a few hops away on scene graphs built from perception."""
    import math

    import networkx as nx

    from sgplan.scene.load import load_scene

    scene = load_scene(ROOT / "tests" / "data" / "real" / name)
    robot_r = 0.3
    clear = [p for p in scene.places if p.traversable
             and all(math.dist(o.xy, p.centroid) > o.radius + robot_r + 0.2 for o in scene.objects)
             and scene.place_at(*p.centroid) is p]
    start = clear[0]
    hops = nx.single_source_shortest_path_length(scene.graph, start.id, cutoff=6)
    target = next(pid for pid, d in sorted(hops.items(), key=lambda kv: (-kv[1], kv[0])) if pid != start.id)
    prob = Problem(scene=scene, robot=Robot(start=(*start.centroid, 0.0), radius=robot_r), goal=f"(VisitedPlace {target})")
    _check_solved(prob, solve(prob, FAST))


def test_a_scene_context_kept_across_goals_gives_the_same_valid_plans() -> None:
    """A caller solving many goals on one scene keeps one SceneContext: it changes no plan."""
    from dataclasses import replace

    from sgplan.goals import format_goal
    from sgplan.bench.sampler import sample_goal
    from sgplan.motion import SceneContext
    from sgplan.problem import load_problem

    base = load_problem(ROOT / "problems" / "office.problem.json")
    context = SceneContext(base.scene, base.robot)
    moves = 0
    for seed in range(4):
        goal = sample_goal(base.scene, base.suspicious, base.start_place.id, 3, 3, seed, kinds=("visit", "avoid"))
        prob = replace(base, goal=format_goal(goal))
        shared = solve(prob, FAST, context=context)
        _check_solved(prob, shared)
        assert shared.plan.motion == solve(prob, FAST).plan.motion
        moves += sum(isinstance(m, FollowPath) for m in shared.plan.motion)
    assert moves > 0  # the goals made the planner use the shared context


def test_a_scene_context_of_another_scene_is_refused() -> None:
    from sgplan.errors import InputError
    from sgplan.motion import SceneContext

    prob = Problem(scene=grid_scene(2, 1), robot=Robot(start=centre(0, 0)), goal="(VisitedPlace C1_0)")
    with pytest.raises(InputError, match="another scene"):
        solve(prob, FAST, context=SceneContext(grid_scene(2, 1), prob.robot))
    wider = Robot(start=centre(0, 0), radius=0.5)
    with pytest.raises(InputError, match="robot body"):
        solve(prob, FAST, context=SceneContext(prob.scene, wider))
