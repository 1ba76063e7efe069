"""The retrieval domain end to end: pick and place with real Fast Downward and the verifier,
movable obstructions cleared by the incremental solver, and the hand's rules."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from shapely.geometry import Point

from sgplan.errors import ProblemError
from sgplan.plan import FollowPath, Pick, PlaceObject, Plan
from sgplan.problem import Problem, Robot, problem_from_dict
from sgplan.solve import SolveOptions, solve
from sgplan.scene.native import scene_from_dict
from sgplan.verify import verify_plan
from scenes import rect

ROOT = Path(__file__).resolve().parents[1]


# Room A (start) with a store room D above it, and a 1 m corridor C to room B. The box M stands
# in the corridor: with the robot's 0.3 m radius it closes the only way to B.
SCENE = {
    "format": "sgplan-scene/1",
    "name": "corridor",
    "places": [
        {"id": "A", "polygon": rect(0, 0, 4, 4)},
        {"id": "C", "polygon": rect(4, 1.5, 8, 2.5)},
        {"id": "B", "polygon": rect(8, 0, 12, 4)},
        {"id": "D", "polygon": rect(0, 4, 4, 8)},
    ],
    "edges": [["A", "C"], ["C", "B"], ["A", "D"]],
    "objects": [
        {"id": "M", "label": "box", "position": [6, 2, 0], "radius": 0.3, "place": "C"},
        {"id": "G", "label": "box", "position": [2, 3, 0], "radius": 0.2, "place": "A"},
        {"id": "H", "label": "box", "position": [3, 1, 0], "radius": 0.2, "place": "A"},
    ],
}


def problem(scene, goal: str, movable=("M", "G", "H")) -> Problem:  # type: ignore[no-untyped-def]
    robot = Robot(start=(1.0, 1.0, 0.0), radius=0.3, inspect_range=3.0, reach=1.0)
    return Problem(scene=scene, robot=robot, goal=goal, domain="retrieval", movable=tuple(movable))


def solved(p: Problem, **opts) -> Plan:  # type: ignore[no-untyped-def]
    r = solve(p, SolveOptions(time_limit=60, **opts))
    assert r.plan.status == "solved", r.plan.message
    v = verify_plan(r.plan, p)
    assert v.valid, v.violation
    return r.plan


def kinds(plan: Plan) -> list[str]:
    return [type(m).__name__ for m in plan.motion if not isinstance(m, FollowPath)]


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_object_at_place_goal_is_solved_and_validated(scene, encoding: str) -> None:  # type: ignore[no-untyped-def]
    plan = solved(problem(scene, "(ObjectAtPlace G D)"), encoding=encoding)
    assert kinds(plan) == ["Pick", "PlaceObject"]
    place = next(m for m in plan.motion if isinstance(m, PlaceObject))
    assert place.object == "G" and scene.place("D").polygon.contains(Point(place.position))
    names = [a.name for a in plan.actions]
    assert "pick" in names and "putDown" in names


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_corridor_closed_by_a_movable_object_is_cleared_by_moving_it(scene, encoding: str) -> None:  # type: ignore[no-untyped-def]
    p = problem(scene, "(VisitedPlace B)")
    r = solve(p, SolveOptions(encoding=encoding, time_limit=60))
    assert r.plan.status == "solved", r.plan.message
    assert verify_plan(r.plan, p).valid
    assert r.plan.stats["objects_added"] == ["M"]  # the obstruction, found by the motion level
    assert [m.object for m in r.plan.motion if isinstance(m, Pick)] == ["M"]
    # without the solver's feedback the same problem has no plan
    r = solve(p, SolveOptions(encoding=encoding, objects="goal", time_limit=60))
    assert r.plan.status == "infeasible"


def test_a_fixed_obstruction_is_not_moved(scene) -> None:  # type: ignore[no-untyped-def]
    r = solve(problem(scene, "(VisitedPlace B)", movable=("G",)), SolveOptions(time_limit=60))
    assert r.plan.status == "infeasible"


def test_two_objects_are_carried_one_at_a_time(scene) -> None:  # type: ignore[no-untyped-def]
    plan = solved(problem(scene, "(and (ObjectAtPlace G D) (ObjectAtPlace H D))"))
    assert kinds(plan) == ["Pick", "PlaceObject", "Pick", "PlaceObject"]


def test_a_hand_holding_one_object_cannot_pick_a_second(scene) -> None:  # type: ignore[no-untyped-def]
    p = problem(scene, "(VisitedPlace A)")
    plan = Plan("solved", motion=(FollowPath(((1.0, 1.0), (2.0, 2.2))), Pick("G"), FollowPath(((2.0, 2.2), (2.6, 1.4))), Pick("H")))
    v = verify_plan(plan, p)
    assert not v.valid and v.step == 3 and "already holds 'G'" in v.violation


def test_placing_into_an_occupied_spot_is_refused(scene) -> None:  # type: ignore[no-untyped-def]
    p = problem(scene, "(ObjectAtPlace G A)")
    pick = (FollowPath(((1.0, 1.0), (2.0, 2.2))), Pick("G"), FollowPath(((2.0, 2.2), (2.6, 1.6))))
    v = verify_plan(Plan("solved", motion=(*pick, PlaceObject("G", (3.1, 1.2)))), p)
    assert not v.valid and v.step == 3 and "overlaps object 'H'" in v.violation
    assert verify_plan(Plan("solved", motion=(*pick, PlaceObject("G", (2.2, 1.2)))), p).valid


def test_a_pick_claiming_another_robot_position_is_refused(scene) -> None:  # type: ignore[no-untyped-def]
    plan = Plan("solved", motion=(FollowPath(((1.0, 1.0), (2.0, 2.2))), Pick("G", (2.0, 2.0))))
    v = verify_plan(plan, problem(scene, "(VisitedPlace A)"))
    assert not v.valid and v.step == 1 and "robot given at" in v.violation


def test_only_movable_objects_can_be_picked(scene) -> None:  # type: ignore[no-untyped-def]
    plan = Plan("solved", motion=(FollowPath(((1.0, 1.0), (2.0, 2.2))), Pick("G")))
    v = verify_plan(plan, problem(scene, "(VisitedPlace A)", movable=("M",)))
    assert not v.valid and "not movable" in v.violation


def test_later_motion_sees_the_object_at_its_new_place(scene) -> None:  # type: ignore[no-untyped-def]
    p = problem(scene, "(VisitedPlace A)")
    plan = Plan("solved", motion=(
        FollowPath(((1.0, 1.0), (2.0, 2.2))), Pick("G"), FollowPath(((2.0, 2.2), (2.0, 1.4))), PlaceObject("G", (2.0, 0.6)),
        FollowPath(((2.0, 1.4), (2.0, 3.0))),  # through G's old spot: free now
        FollowPath(((2.0, 3.0), (0.5, 0.6), (3.5, 0.6))),  # through its new spot: a collision
    ))
    v = verify_plan(plan, p)
    assert not v.valid and v.step == 5 and "'G'" in v.violation


def test_movable_needs_the_retrieval_domain(scene, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    data = {"format": "sgplan-problem/1", "domain": "inspection", "movable": ["G"], "robot": {"start": [1, 1]}, "goal": "(VisitedPlace A)"}
    with pytest.raises(ProblemError, match="retrieval domain"):
        problem_from_dict(data, tmp_path, scene)
    data = {**data, "domain": "retrieval", "movable": ["Nope"]}
    with pytest.raises(ProblemError, match="'Nope' is not in the scene"):
        problem_from_dict(data, tmp_path, scene)


def test_cli_solves_and_validates_a_retrieval_problem(tmp_path: Path) -> None:
    (tmp_path / "corridor.scene.json").write_text(json.dumps(SCENE))
    prob = {"format": "sgplan-problem/1", "scene": "corridor.scene.json", "domain": "retrieval",
            "movable": ["M"], "robot": {"start": [1, 1, 0], "radius": 0.3, "reach": 1.0},
            "goal": "(and (VisitedPlace B) (ObjectAtPlace M A))"}
    (tmp_path / "p.problem.json").write_text(json.dumps(prob))
    run = lambda *a: subprocess.run([sys.executable, "-m", "sgplan.cli", *a], capture_output=True, text=True, cwd=tmp_path)  # noqa: E731
    r = run("solve", "p.problem.json", "-o", "plan.json")
    assert r.returncode == 0, r.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    steps = [m["type"] for m in plan["motion"] if m["type"] != "FollowPath"]
    assert steps == ["Pick", "Place"]
    placed = next(m for m in plan["motion"] if m["type"] == "Place")
    assert placed["object"] == "M" and len(placed["position"]) == 2 and len(placed["robot"]) == 2
    walked = [m for m in plan["motion"][: plan["motion"].index(placed)] if m["type"] == "FollowPath"]
    assert placed["robot"] == walked[-1]["path"][-1]  # where the robot stands to put it down
    r = run("validate", "plan.json", "p.problem.json")
    assert r.returncode == 0, r.stdout + r.stderr


def test_show_draws_picks_places_and_moved_objects(scene, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from sgplan.render import render

    p = problem(scene, "(ObjectAtPlace G D)")
    plan = solved(p)
    moved, still = tmp_path / "moved.png", tmp_path / "still.png"
    render(scene, moved, problem=p, plan=plan)
    walk = Plan("solved", motion=tuple(m for m in plan.motion if isinstance(m, FollowPath)))
    render(scene, still, problem=p, plan=walk)
    assert moved.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert moved.read_bytes() != still.read_bytes()  # the same trajectory, plus the hand's marks


# A 1 m corridor from room A to room B with one shallow lay-by L above it. The box M closes the
# corridor; the crate G in A must go to B, and the hand holds one object: M goes into L first,
# where it still reaches into the corridor, and the robot carries G past it.
LAYBY = {
    "format": "sgplan-scene/1",
    "name": "layby",
    "places": [
        {"id": "A", "polygon": rect(0, 0, 4, 4)},
        {"id": "C1", "polygon": rect(4, 1.5, 6, 2.5)},
        {"id": "L", "polygon": rect(4.6, 2.5, 5.4, 2.9)},
        {"id": "C2", "polygon": rect(6, 1.5, 8, 2.5)},
        {"id": "B", "polygon": rect(8, 0, 12, 4)},
    ],
    "edges": [["A", "C1"], ["C1", "L"], ["C1", "C2"], ["C2", "B"]],
    "objects": [{"id": "M", "label": "box", "position": [5.0, 2.0, 0], "radius": 0.35, "place": "C1"},
                {"id": "G", "label": "crate", "position": [2.0, 2.0, 0], "radius": 0.2, "place": "A"}],
}


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_the_robot_drives_past_an_object_it_has_just_put_down(encoding: str) -> None:
    scene = scene_from_dict(LAYBY)
    robot = Robot(start=(1.0, 2.0, 0.0), radius=0.3, reach=1.0)
    p = Problem(scene=scene, robot=robot, goal="(and (ObjectAtPlace M L) (ObjectAtPlace G B))", domain="retrieval",
                movable=("M", "G"))
    plan = solved(p, encoding=encoding)
    steps = [(type(m).__name__, getattr(m, "object", None)) for m in plan.motion if not isinstance(m, FollowPath)]
    assert steps == [("Pick", "M"), ("PlaceObject", "M"), ("Pick", "G"), ("PlaceObject", "G")]
    put = plan.motion.index(next(m for m in plan.motion if isinstance(m, PlaceObject)))
    xs = [x for m in plan.motion[put:] if isinstance(m, FollowPath) for x, _y in m.path]
    assert min(xs) < 4.6 and max(xs) > 5.4  # back past the lay-by to G, and past it again to B
