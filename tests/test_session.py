"""`sgplan.session.Session`, the warm session in Python: updates by snapshot and by changes, the
held plans they break (decided by the verifier), solves, validation, errors that leave the
session going, and the bounded store of held plans."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sgplan.plan import plan_from_dict
from sgplan.problem import load_problem
from sgplan.scene.load import load_scene
from sgplan.scene.native import write_scene
from sgplan.session import Session
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parent.parent
OFFICE = ROOT / "problems" / "office.problem.json"
OFFICE_SCENE = ROOT / "problems" / "scenes" / "office.scene.json"


@pytest.fixture
def session():
    with Session() as s:
        assert s.handle({"id": "l", "op": "load", "problem": str(OFFICE)})["ok"]
        yield s


def blocker_on(plan: dict, oid: str = "B1") -> dict:
    """An object in the middle of the plan's first path."""
    path = plan["motion"][0]["path"]
    x, y = path[len(path) // 2]
    return {"id": oid, "label": "pallet", "position": [x, y, 0.0], "radius": 0.6, "place": None}


def test_a_solved_plan_is_held_validated_and_broken_by_an_update_on_its_path(session):
    a = session.handle({"id": 1, "op": "solve"})
    assert a["ok"] and a["status"] == "solved"
    assert verify_plan(plan_from_dict(a["plan"]), load_problem(OFFICE)).valid  # the verifier agrees, from the file
    assert session.handle({"id": 2, "op": "validate", "plan": 1})["valid"] is True
    far = {"id": "F1", "label": "crate", "position": [-400.0, -400.0, 0.0], "radius": 0.3, "place": None}
    up = session.handle({"id": 3, "op": "update", "changes": {"objects": {"add": [far]}}})
    assert up["ok"] and up["diff"]["objects"]["added"] == ["F1"] and up["broken"] == []
    up = session.handle({"id": 4, "op": "update", "changes": {"objects": {"add": [blocker_on(a["plan"])]}}})
    assert up["ok"] and up["broken"] == [1]
    v = session.handle({"id": 5, "op": "validate", "plan": 1})
    assert v["ok"] and v["valid"] is False and "B1" in v["verdict"]["violation"]
    again = session.handle({"id": 6, "op": "solve"})  # planned around the new object, on the scene in force
    assert again["status"] == "solved"
    up = session.handle({"id": 7, "op": "update", "changes": {"objects": {"add": [dict(far, id="F2")]}}})
    assert up["broken"] == [] and session.handle({"id": 8, "op": "info"})["invalid"] == [1]  # broken once, listed once
    up = session.handle({"id": 9, "op": "update", "changes": {"objects": {"remove": ["B1"]}}})
    assert up["broken"] == [] and up["diff"]["objects"]["removed"] == ["B1"]
    assert session.handle({"id": 10, "op": "info"})["invalid"] == []  # valid again
    up = session.handle({"id": 11, "op": "update", "changes": {"objects": {"add": [blocker_on(a["plan"], "B2")]}}})
    assert up["broken"] == [1]  # 6 was planned around B1, where B2 now stands


def test_an_update_verifies_again_only_the_plans_it_may_break(session):
    from sgplan.affects import Touched
    from sgplan.scene.changes import apply_changes
    from sgplan.scene.diff import diff_scenes

    a = session.handle({"id": 1, "op": "solve"})
    held = session.plans[1]
    old = session.world.scene

    def touched(changes):
        new = apply_changes(old, changes)
        return Touched.of(old, new, diff_scenes(old, new, 0.0, tolerance=0.0))

    far = {"id": "F1", "label": "crate", "position": [-400.0, -400.0, 0.0], "radius": 0.3, "place": None}
    assert not touched({"objects": {"add": [far]}}).may_break(held.plan, held.problem)
    assert touched({"objects": {"add": [blocker_on(a["plan"])]}}).may_break(held.plan, held.problem)
    named = next(iter(held.problem.suspicious))  # a goal or hazard id: verified again wherever it went
    moved = dict(next(o for o in json.loads(OFFICE_SCENE.read_text())["objects"] if o["id"] == named), position=[-300.0, -300.0, 0.0])
    assert touched({"objects": {"change": [moved]}}).may_break(held.plan, held.problem)


def test_an_update_by_snapshot_answers_its_diff(session, tmp_path):
    scene = load_scene(OFFICE_SCENE)
    data = json.loads(OFFICE_SCENE.read_text())
    data["objects"][0]["position"][0] += 2.0
    data["places"] = [p for p in data["places"]]
    new = tmp_path / "moved.json"
    new.write_text(json.dumps(data))
    up = session.handle({"id": 1, "op": "update", "scene": str(new)})
    assert up["ok"] and [m["id"] for m in up["diff"]["objects"]["moved"]] == [scene.objects[0].id]
    d = session.handle({"id": 2, "op": "diff", "scene": str(OFFICE_SCENE)})  # against the scene in force, not applied
    assert d["ok"] and [m["id"] for m in d["diff"]["objects"]["moved"]] == [scene.objects[0].id]
    assert session.handle({"id": 3, "op": "info"})["scene"]["objects"] == len(scene.objects)


def test_a_bare_scene_takes_goal_and_start_per_solve(tmp_path):
    with Session() as s:
        assert s.handle({"id": 1, "op": "load", "scene": str(OFFICE_SCENE)})["ok"]
        no_start = s.handle({"id": 2, "op": "solve", "goal": "(VisitedPlace P5)"})
        assert no_start["ok"] is False and no_start["exit_code"] == 2 and "start" in no_start["message"]
        a = s.handle({"id": 3, "op": "solve", "goal": "(VisitedPlace P5)", "start": [1.0, 1.0], "seed": 3})
        assert a["ok"] and a["status"] == "solved"
        v = s.handle({"id": 4, "op": "validate", "plan": 3})
        assert v["valid"] is True and "P5" in v["verdict"]["visited"]


@pytest.mark.parametrize("request_, code, needle", [
    ({"id": 1, "op": "frobnicate"}, 2, "unknown op"),
    ({"id": 1}, 2, "unknown op"),
    ({"id": 1, "op": "validate", "plan": "nope"}, 2, "'nope'"),
    ({"id": 1, "op": "validate"}, 2, "missing field 'plan'"),
    ({"id": 1, "op": "update", "changes": {"objects": {"remove": ["GHOST"]}}}, 2, "'GHOST'"),
    ({"id": 1, "op": "update"}, 2, "either"),
    ({"id": 1, "op": "update", "scene": "/nonexistent/scene.json"}, 2, "/nonexistent/scene.json"),
    ({"id": 1, "op": "solve", "problem": "/nonexistent/p.json"}, 2, "/nonexistent/p.json"),
    ({"id": 1, "op": "solve", "goal": "(VisitedPlace NOWHERE)"}, 2, "NOWHERE"),
    ({"id": 1, "op": "solve", "time_limit": -1}, 2, "time_limit"),
    ({"id": 1, "op": "info", "extra": 1}, 2, "'extra'"),
    ({"id": [1], "op": "info"}, 2, "id must be"),
    ([1, 2], 2, "JSON object"),
])
def test_a_bad_request_is_an_error_answer_and_the_session_goes_on(session, request_, code, needle):
    a = session.handle(request_)
    assert a["ok"] is False and a["exit_code"] == code and needle in a["message"]
    assert a["id"] == (request_.get("id") if isinstance(request_, dict) and isinstance(request_.get("id"), int) else None)
    assert session.handle({"id": 9, "op": "solve"})["status"] == "solved"


def test_requests_before_a_load_name_what_is_missing():
    with Session() as s:
        a = s.handle({"id": 1, "op": "update", "changes": {}})
        assert a["ok"] is False and "load" in a["message"]
        assert s.handle({"id": 2, "op": "info"})["scene"] is None


def test_held_plans_are_bounded_least_recently_used_first_out():
    with Session(max_plans=2) as s:
        s.handle({"id": "l", "op": "load", "problem": str(OFFICE)})
        for i in (1, 2):
            assert s.handle({"id": i, "op": "solve"})["ok"]
        assert s.handle({"id": 3, "op": "validate", "plan": 1})["ok"]  # 1 is now the most recently used
        assert s.handle({"id": 4, "op": "solve"})["ok"]
        assert s.handle({"id": 5, "op": "info"})["plans"] == [1, 4]
        gone = s.handle({"id": 6, "op": "validate", "plan": 2})
        assert gone["ok"] is False and "no held plan '2'" in gone["message"]


def test_a_plan_object_is_validated_against_the_loaded_problem(session, tmp_path):
    a = session.handle({"id": 1, "op": "solve"})
    v = session.handle({"id": 2, "op": "validate", "plan": a["plan"]})
    assert v["ok"] and v["valid"] is True
    broken = dict(a["plan"], motion=a["plan"]["motion"][:1])
    v = session.handle({"id": 3, "op": "validate", "plan": broken})
    assert v["ok"] and v["valid"] is False and v["verdict"]["goal_satisfied"] is False


def test_mesh_obstacles_stay_with_the_scene_across_updates(tmp_path):
    from click.testing import CliRunner

    from sgplan.cli import cli

    r = CliRunner().invoke(cli, ["generate", "office", "--seed", "1", "-o", str(tmp_path / "o.json"), "--mesh", str(tmp_path / "w.ply")])
    assert r.exit_code == 0, r.output
    prob = json.loads(OFFICE.read_text())
    prob.update(scene="o.json", mesh={"path": "w.ply"})
    (tmp_path / "p.json").write_text(json.dumps(prob))
    with Session() as s:
        assert s.handle({"id": 1, "op": "load", "problem": str(tmp_path / "p.json")})["ok"]
        mesh = s.world.scene.mesh_obstacles
        assert mesh
        oid = s.world.scene.objects[0].id
        assert s.handle({"id": 2, "op": "update", "changes": {"objects": {"remove": [oid]}}})["ok"]
        assert s.world.scene.mesh_obstacles is mesh
        assert s.handle({"id": 3, "op": "update", "scene": str(tmp_path / "o.json")})["ok"]
        assert s.world.scene.mesh_obstacles is mesh and s.world.problem is not None


def test_repair_keeps_a_plan_an_update_left_valid_and_refines_one_it_broke(session):
    a = session.handle({"id": 1, "op": "solve"})
    kept = session.handle({"id": 2, "op": "repair", "plan": 1, "done": 1})
    assert kept["ok"] and kept["status"] == "solved" and kept["plan"]["repair"]["kept"] == len(a["plan"]["motion"]) - 1
    path = a["plan"]["motion"][2]["path"]
    x, y = path[len(path) // 2]
    blocker = {"id": "B1", "label": "pallet", "position": [x, y, 0.0], "radius": 0.6, "place": None}
    up = session.handle({"id": 3, "op": "update", "changes": {"objects": {"add": [blocker]}}})
    assert 1 in up["broken"]
    fixed = session.handle({"id": 4, "op": "repair", "plan": 1, "done": 2})
    assert fixed["ok"] and fixed["status"] == "solved" and fixed["plan"]["repair"]["first_broken"] == 2
    assert session.handle({"id": 5, "op": "validate", "plan": 4})["valid"] is True  # against its new problem, on the scene in force
    assert 4 in session.handle({"id": 6, "op": "info"})["plans"]


@pytest.mark.parametrize("request_, needle", [
    ({"id": 1, "op": "repair", "plan": "s", "done": 99}, "--done"),
    ({"id": 1, "op": "repair", "plan": "s", "done": 1, "at": [1, "x"]}, "at must be"),
    ({"id": 1, "op": "repair", "plan": "s"}, "missing field 'done'"),
    ({"id": 1, "op": "repair", "plan": "nope", "done": 0}, "'nope'"),
])
def test_a_bad_repair_is_an_error_answer(session, request_, needle):
    assert session.handle({"id": "s", "op": "solve"})["ok"]
    a = session.handle(request_)
    assert a["ok"] is False and a["exit_code"] == 2 and needle in a["message"]


def test_repair_trusts_only_the_plans_the_session_verified(session):
    """A held plan the session solved keeps its remaining steps without a replay when no change
    comes near them; a plan object sent by the client is replayed by the verifier first."""
    a = session.handle({"id": 1, "op": "solve"})
    far = {"id": "F1", "label": "crate", "position": [-400.0, -400.0, 0.0], "radius": 0.3, "place": None}
    assert session.handle({"id": 2, "op": "update", "changes": {"objects": {"add": [far]}}})["broken"] == []
    held = session.handle({"id": 3, "op": "repair", "plan": 1, "done": 1})["plan"]["repair"]
    sent = session.handle({"id": 4, "op": "repair", "plan": a["plan"], "done": 1})["plan"]["repair"]
    assert held["kept"] == sent["kept"] == len(a["plan"]["motion"]) - 1
    assert "no change meets" in held["reason"] and "no change meets" not in sent["reason"]
    again = session.handle({"id": 5, "op": "repair", "plan": 3, "done": 0})["plan"]["repair"]  # a repaired plan is verified too
    assert "no change meets" in again["reason"]
