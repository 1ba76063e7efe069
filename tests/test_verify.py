"""The plan verifier on small hand-built scenes: every kind of violation, at the right step."""

from __future__ import annotations

from dataclasses import replace

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.cli import cli
from sgplan.errors import GoalError
from sgplan.plan import FollowPath, InspectObject, Pick, Plan, PlaceObject, write_plan
from sgplan.problem import Problem, Robot, problem_to_dict
from sgplan.scene.native import scene_from_dict, write_scene
from sgplan.verify import verify_plan, visited_places
from scenes import rect


# A B C in a row along y in [0, 4]; D above A; W (a building, not traversable) above B and C.
SCENE = {
    "format": "sgplan-scene/1",
    "name": "lshape",
    "places": [
        {"id": "A", "polygon": rect(0, 0, 4, 4), "terrain": "road"},
        {"id": "B", "polygon": rect(4, 0, 8, 4), "terrain": "road"},
        {"id": "C", "polygon": rect(8, 0, 12, 4), "terrain": "sidewalk"},
        {"id": "D", "polygon": rect(0, 4, 4, 8), "terrain": "grass"},
        {"id": "W", "polygon": rect(4, 4, 12, 8), "terrain": "building", "traversable": False},
    ],
    "edges": [["A", "B"], ["B", "C"], ["A", "D"]],
    "objects": [
        {"id": "O1", "label": "barrel", "position": [6.0, 3.2, 0.0], "radius": 0.3, "place": "B"},
        {"id": "S1", "label": "box", "position": [10.0, 2.0, 0.0], "radius": 0.2, "place": "C"},
        {"id": "O2", "label": "cone", "position": [1.0, 7.0, 0.0], "radius": 0.2, "place": "D"},
    ],
}


def problem(scene, goal, start=(1.0, 1.0)):
    return Problem(
        scene=scene,
        robot=Robot(start=(*start, 0.0), radius=0.3, inspect_range=3.0, reach=1.0),
        goal=goal,
        suspicious={"S1": 1.5},
    )


def plan(*steps, actions=()):
    return Plan(status="solved", actions=actions, motion=tuple(steps))


def fp(*pts):
    return FollowPath(tuple((float(x), float(y)) for x, y in pts))


GOAL_C = "(and (VisitedPlace C) (Safe S1))"
GOOD = plan(fp((1, 1), (7.5, 1)), InspectObject("S1"), fp((7.5, 1), (10, 1), (11, 1)))


def test_valid_plan_passes(scene):
    v = verify_plan(GOOD, problem(scene, GOAL_C))
    assert v.valid and v.violation is None and v.goal_satisfied
    assert v.visited == ("A", "B", "C")
    assert v.safe == ("S1",)


def test_a_kept_scene_index_gives_the_same_verdicts(scene):
    """A batch keeps the verifier's scene index in its SceneContext: verdicts do not change, on
    plans that pass and plans that fail, and the index is built once."""
    from sgplan.motion import SceneContext
    from sgplan.verify import SceneIndex

    context = SceneContext(scene, problem(scene, GOAL_C).robot)
    through_o1 = plan(fp((1, 1), (6, 3.0), (7.5, 1)))  # clips the barrel's clearance
    for p, goal, start in [(GOOD, GOAL_C, (1.0, 1.0)), (through_o1, "(VisitedPlace B)", (1.0, 1.0)),
                           (plan(fp((2, 2), (10, 1))), "(VisitedPlace C)", (2.0, 2.0))]:
        prob = problem(scene, goal, start)
        assert verify_plan(p, prob, context=context) == verify_plan(p, prob)
    assert not verify_plan(through_o1, problem(scene, "(VisitedPlace B)"), context=context).valid
    first = SceneIndex.of(scene, problem(scene, GOAL_C).robot, context)
    assert SceneIndex.of(scene, problem(scene, GOAL_C, (2.0, 2.0)).robot, context) is first


def test_plan_status_not_solved_is_invalid(scene):
    v = verify_plan(Plan(status="infeasible"), problem(scene, GOAL_C))
    assert not v.valid and v.violation == "plan status is 'infeasible'"


def test_start_mismatch(scene):
    v = verify_plan(plan(fp((1, 1), (2, 1)), fp((2.5, 1), (3, 1))), problem(scene, "(VisitedPlace A)"))
    assert not v.valid and v.step == 1
    assert "starts at" in v.violation


def test_segment_through_object_disk_with_free_vertices(scene):
    # O1 at (6, 3.2), disk 0.3 + 0.3; both vertices are 1.4 m away, the segment passes 0.2 m away
    p = plan(fp((1, 1), (5, 3)), fp((5, 3), (7, 3)))
    v = verify_plan(p, problem(scene, "(VisitedPlace B)"))
    assert not v.valid and v.step == 1
    assert "O1" in v.violation and "collides" in v.violation


def test_leaving_traversable_space_between_free_vertices(scene):
    # (3, 7) in D and (7, 3) in B are free; the segment cuts through the building W at (5, 5)
    p = plan(fp((1, 1), (3, 7)), fp((3, 7), (7, 3)))
    v = verify_plan(p, problem(scene, "(VisitedPlace B)"))
    assert not v.valid and v.step == 1
    assert "leaves traversable space" in v.violation
    assert "W" not in v.visited  # the verdict stops at the violation


def test_crossing_uninspected_hazard(scene):
    # S1's hazard (1.5 m): (11, 0.5) is 1.8 m away, (8.5, 1) is 1.8 m away, the segment passes 1.0 m away
    p = plan(fp((1, 1), (8.5, 1)), fp((8.5, 1), (11, 0.5)))
    v = verify_plan(p, problem(scene, "(VisitedPlace C)"))
    assert not v.valid and v.step == 1
    assert "hazard" in v.violation and "S1" in v.violation


def test_inspection_removes_the_hazard(scene):
    p = plan(fp((1, 1), (8.5, 1)), InspectObject("S1"), fp((8.5, 1), (11, 0.5)))
    assert verify_plan(p, problem(scene, "(VisitedPlace C)")).valid


def test_inspect_out_of_range(scene):
    p = plan(fp((1, 1), (6, 1)), InspectObject("S1"))  # 4.1 m > 3
    v = verify_plan(p, problem(scene, GOAL_C))
    assert not v.valid and v.step == 1 and "inspect_range" in v.violation


def test_inspect_of_non_suspicious_object(scene):
    p = plan(fp((1, 1), (5, 1.5)), InspectObject("O1"))
    v = verify_plan(p, problem(scene, "(VisitedPlace B)"))
    assert not v.valid and v.step == 1 and "not suspicious" in v.violation


def test_goal_not_satisfied(scene):
    v = verify_plan(plan(fp((1, 1), (3, 3))), problem(scene, "(VisitedPlace C)"))
    assert not v.valid and not v.goal_satisfied and v.step is None
    assert v.violation.startswith("goal not satisfied")


def test_not_visited_violated_by_merely_crossing(scene):
    # no vertex in B, but the segment from A to C crosses it
    p = plan(fp((1, 1), (8.5, 1)))
    assert verify_plan(p, problem(scene, "(VisitedPlace C)")).valid
    v = verify_plan(p, problem(scene, "(and (VisitedPlace C) (not (VisitedPlace B)))"))
    assert not v.valid and not v.goal_satisfied and "B" in v.visited


def test_path_along_shared_boundary_visits_neither_side(scene):
    # from A's interior to the corner shared by A, B, then along the A|D boundary... stays in A
    p = plan(fp((1, 1), (1, 4), (3, 4)))
    v = verify_plan(p, problem(scene, "(and (VisitedPlace A) (not (VisitedPlace D)))"))
    assert v.valid, v.violation
    assert v.visited == ("A",)


def retrieval(scene, goal, movable=("O1",)):
    """The same robot in the retrieval domain, where `movable` objects can be picked."""
    return replace(problem(scene, goal), domain="retrieval", movable=movable)


def test_start_is_visited_at_time_zero(scene):
    v = verify_plan(plan(), problem(scene, "(VisitedPlace A)"))
    assert v.valid and v.visited == ("A",)


def test_pick_and_place(scene):
    goal = "(ObjectAtPlace O1 A)"
    p = plan(fp((1, 1), (6.0, 2.4)), Pick("O1"), fp((6.0, 2.4), (3.0, 2.0)), PlaceObject("O1", (2.5, 2.8)))
    v = verify_plan(p, retrieval(scene, goal))
    assert v.valid, v.violation
    # the held object is no obstacle; after placing, it is one at its new position
    back = plan(*p.motion, fp((3.0, 2.0), (2.5, 2.5)))
    v = verify_plan(back, retrieval(scene, goal))
    assert not v.valid and v.step == 4 and "O1" in v.violation


def test_pick_out_of_reach_and_place_not_held(scene):
    v = verify_plan(plan(fp((1, 1), (5, 1)), Pick("O1")), retrieval(scene, "(VisitedPlace B)"))
    assert not v.valid and v.step == 1 and "reach" in v.violation
    v = verify_plan(plan(PlaceObject("O1", (1.5, 1.5))), retrieval(scene, "(VisitedPlace A)"))
    assert not v.valid and v.step == 0 and "not held" in v.violation


def test_place_outside_traversable_space(scene):
    p = plan(fp((1, 1), (6.0, 2.4)), Pick("O1"), fp((6.0, 2.4), (6.0, 3.0)), PlaceObject("O1", (6.0, 3.85)))
    v = verify_plan(p, retrieval(scene, "(VisitedPlace B)"))
    assert not v.valid and v.step == 3 and "traversable" in v.violation


def _with_home(scene, goal, home):
    return Problem(scene=scene, robot=Robot(start=(1.0, 1.0, 0.0), radius=0.3, inspect_range=3.0, reach=1.0),
                   goal=goal, suspicious={"S1": 1.5}, home=home)


def test_reported_needs_a_report_step_at_a_home_place(scene):
    from sgplan.plan import Report

    goal = "(and (VisitedPlace B) (Reported))"
    to_b = fp((1, 1), (6.0, 1.0))
    assert verify_plan(plan(to_b, Report()), _with_home(scene, goal, ("B",))).valid
    assert verify_plan(plan(Report(), to_b), _with_home(scene, goal, ("A",))).valid  # reported at the start, in A
    v = verify_plan(plan(to_b, Report()), _with_home(scene, goal, ("A",)))
    assert not v.valid and v.step == 1 and "in no home place" in v.violation


def test_forged_report_is_rejected(scene):
    """The action list is the planner's account: a reportHome there proves nothing, and a
    problem without `home` cannot report at all."""
    from sgplan.plan import Action, Report

    goal = "(and (VisitedPlace A) (Reported))"
    forged = plan(actions=(Action("reportHome", ("q0", "p-a")),))
    v = verify_plan(forged, problem(scene, goal))
    assert not v.valid and not v.reported and "goal not satisfied" in v.violation
    assert not verify_plan(forged, _with_home(scene, goal, ("A",))).valid
    v = verify_plan(plan(Report()), problem(scene, goal))
    assert not v.valid and v.step == 0 and "no home place" in v.violation


def test_bad_goal_is_input_error(scene):
    with pytest.raises(GoalError):
        verify_plan(plan(), problem(scene, "(VisitedPlace NOPE)"))


def test_visited_places_orders_by_first_entry(scene):
    assert visited_places(scene, [(11, 1), (1, 1)]) == ["C", "B", "A"]
    assert visited_places(scene, [(1, 5)]) == ["D"]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.01, 3.99), st.floats(0.01, 3.99)), min_size=1, max_size=8))
def test_random_paths_inside_one_convex_place_are_valid(pts):
    sc = scene_from_dict(SCENE)
    prob = problem(sc, "(and (VisitedPlace A) (not (VisitedPlace B)) (not (VisitedPlace D)))", start=pts[0])
    v = verify_plan(plan(FollowPath(tuple(pts))), prob)
    assert v.valid, v.violation
    assert v.visited == ("A",)
    assert visited_places(sc, pts) == ["A"]


# --- the CLI -----------------------------------------------------------------------------
@pytest.fixture()
def files(tmp_path: Path, scene):
    write_scene(scene, tmp_path / "s.scene.json")
    prob = problem(scene, GOAL_C)
    object.__setattr__(prob, "scene_path", tmp_path / "s.scene.json")
    (tmp_path / "p.json").write_text(json.dumps(problem_to_dict(prob, tmp_path)))
    write_plan(GOOD, tmp_path / "good.plan.json")
    write_plan(plan(fp((1, 1), (5, 3)), fp((5, 3), (7, 3))), tmp_path / "bad.plan.json")
    return tmp_path


def test_cli_valid(files):
    r = CliRunner().invoke(cli, ["validate", str(files / "good.plan.json"), str(files / "p.json")])
    assert r.exit_code == 0, r.output
    assert "valid: 3 steps, visited 3 places, goal satisfied" in r.output


def test_cli_invalid_one_line(files):
    r = subprocess.run(
        [sys.executable, "-m", "sgplan.cli", "validate", str(files / "bad.plan.json"), str(files / "p.json")],
        capture_output=True, text=True,
    )
    assert r.returncode == 1
    lines = (r.stdout + r.stderr).strip().splitlines()
    assert len(lines) == 1 and "step 1" in lines[0] and "O1" in lines[0]


def test_cli_json(files):
    r = CliRunner().invoke(cli, ["validate", "--json", str(files / "bad.plan.json"), str(files / "p.json")])
    assert r.exit_code == 1
    d = json.loads(r.stdout)
    assert d["valid"] is False and d["step"] == 1 and d["visited"] == ["A", "B"]
    r = CliRunner().invoke(cli, ["validate", "--json", str(files / "good.plan.json"), str(files / "p.json")])
    assert r.exit_code == 0 and json.loads(r.stdout)["valid"] is True


@pytest.mark.parametrize("which", ["missing-plan", "malformed-plan", "missing-problem", "scene-as-problem"])
def test_cli_bad_input_exit_2(files, which):
    plan_f, prob_f = files / "good.plan.json", files / "p.json"
    if which == "missing-plan":
        plan_f = files / "nope.json"
    elif which == "malformed-plan":
        plan_f = files / "m.json"
        plan_f.write_text("{not json")
    elif which == "missing-problem":
        prob_f = files / "nope.json"
    else:
        prob_f = files / "s.scene.json"
    r = CliRunner().invoke(cli, ["validate", str(plan_f), str(prob_f)])
    assert r.exit_code == 2, r.output
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_grid_row_visits_cells_in_order():
    cells = [{"id": f"G{i}_{j}", "polygon": rect(i, j, i + 1, j + 1)} for i in range(8) for j in range(3)]
    sc = scene_from_dict({"format": "sgplan-scene/1", "name": "g", "places": cells, "edges": []})
    # y = 1.5 runs through row 1 only; x from 0.5 to 7.5 crosses columns 0..7 left to right
    assert visited_places(sc, [(0.5, 1.5), (7.5, 1.5)]) == [f"G{i}_1" for i in range(8)]
    # right to left, and a diagonal through cell corners (2,1) and (3,2) enters no third row cell
    assert visited_places(sc, [(7.5, 1.5), (0.5, 1.5)]) == [f"G{i}_1" for i in reversed(range(8))]
    assert visited_places(sc, [(1.5, 0.5), (3.5, 2.5)]) == ["G1_0", "G2_1", "G3_2"]
