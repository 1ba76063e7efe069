"""`sgplan repair`: one crafted scene change per event kind, each with the answer it must give
(kept, refined or replanned), through the command line; every repaired plan validates against
the new problem `--problem-out` writes."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.cli import cli
from sgplan.errors import InputError
from sgplan.plan import Plan
from sgplan.verify import verify_plan
from scenes import rect

CELL = 3.0


def grid(w: int = 6, h: int = 3) -> dict[str, Any]:
    """A w×h grid of 3 m cells P{i}_{j}, 4-connected, with a suspicious barrel O1 in P2_1."""
    places = [{"id": f"P{i}_{j}", "polygon": rect(i * CELL, j * CELL, (i + 1) * CELL, (j + 1) * CELL), "terrain": "floor"}
              for i in range(w) for j in range(h)]
    edges = [[f"P{i}_{j}", f"P{i + di}_{j + dj}"] for i in range(w) for j in range(h)
             for di, dj in ((1, 0), (0, 1)) if i + di < w and j + dj < h]
    return {"format": "sgplan-scene/1", "name": "grid", "places": places, "edges": edges,
            "objects": [{"id": "O1", "label": "barrel", "position": [7.5, 4.5, 0], "radius": 0.3}]}


GOAL = "(and (VisitedPlace P5_2) (Safe O1))"


def sgplan(*args: Any) -> Any:
    return CliRunner().invoke(cli, [str(a) for a in args])


class World:
    """A problem on the grid, its plan, and a new scene per event."""

    def __init__(self, tmp: Path, goal: str = GOAL, scene: dict[str, Any] | None = None, **problem: Any) -> None:
        self.tmp, self.scene = tmp, scene or grid()
        (tmp / "old.scene.json").write_text(json.dumps(self.scene))
        data = {"format": "sgplan-problem/1", "scene": "old.scene.json", "robot": {"start": [1.5, 1.5, 0]},
                "suspicious": {"O1": {"hazard_radius": 1.0}}, "goal": goal, **problem}
        (tmp / "problem.json").write_text(json.dumps(data))
        r = sgplan("solve", tmp / "problem.json", "-o", tmp / "plan.json")
        assert r.exit_code == 0, r.output
        self.plan = json.loads((tmp / "plan.json").read_text())

    def changed(self) -> dict[str, Any]:
        return copy.deepcopy(self.scene)

    def repair(self, new: dict[str, Any], done: int, *extra: Any, code: int = 0) -> dict[str, Any]:
        (self.tmp / "new.scene.json").write_text(json.dumps(new))
        r = sgplan("repair", self.tmp / "plan.json", self.tmp / "problem.json", "--done", done, "--scene",
                   self.tmp / "new.scene.json", "-o", self.tmp / "new.plan.json", "--problem-out", self.tmp / "new.problem.json",
                   *extra)
        assert r.exit_code == code, r.output
        if code:
            return {"output": r.output}
        v = sgplan("validate", self.tmp / "new.plan.json", self.tmp / "new.problem.json")
        assert v.exit_code == 0, v.output
        return json.loads((self.tmp / "new.plan.json").read_text())

    def steps(self, kind: str) -> list[int]:
        return [k for k, m in enumerate(self.plan["motion"]) if m["type"] == kind]


@pytest.fixture
def world(tmp_path: Path) -> World:
    w = World(tmp_path)
    assert [m["type"] for m in w.plan["motion"]] == ["FollowPath", "InspectObject", "FollowPath"]
    return w


def test_an_object_off_the_route_keeps_the_plan(world: World) -> None:
    new = world.changed()
    new["objects"].append({"id": "O9", "label": "crate", "position": [16.5, 1.5, 0], "radius": 0.3})
    plan = world.repair(new, 2)
    assert plan["repair"] == {"done": 2, "kept": 1, "refined": 0, "replanned": False, "first_broken": None,
                              "reason": "the remaining steps still verify on the new scene"}
    assert plan["stats"]["planner_calls"] == 0 and plan["motion"] == world.plan["motion"][2:]


def test_the_new_problem_records_the_same_progress_as_sgplan_progress(world: World) -> None:
    # Every visit of the done steps, not only those the goal names: the new problem is a record
    # a later goal (or another tool) reads, and `sgplan progress` writes the same one.
    new = world.changed()
    new["objects"].append({"id": "O9", "label": "crate", "position": [16.5, 1.5, 0], "radius": 0.3})
    world.repair(new, 1)
    cut = world.tmp / "cut.problem.json"
    assert sgplan("progress", world.tmp / "plan.json", world.tmp / "problem.json", "--done", 1, "-o", cut).exit_code == 0
    repaired, progressed = (json.loads(p.read_text())["progress"] for p in (world.tmp / "new.problem.json", cut))
    assert repaired == progressed and len(repaired["visited"]) > 1


def test_new_places_keep_the_plan(world: World) -> None:
    new = world.changed()
    new["places"].append({"id": "P6_2", "polygon": rect(18, 6, 21, 9), "terrain": "floor"})
    new["edges"].append(["P5_2", "P6_2"])
    plan = world.repair(new, 1)
    assert plan["repair"]["kept"] == 2 and not plan["repair"]["replanned"]


def test_a_fixed_object_on_the_path_refines_the_same_actions(world: World) -> None:
    (ax, ay), (bx, by) = world.plan["motion"][2]["path"][-2:]
    new = world.changed()
    new["objects"].append({"id": "O9", "label": "crate", "position": [(ax + bx) / 2, (ay + by) / 2, 0], "radius": 0.3})
    plan = world.repair(new, 2)
    r = plan["repair"]
    assert (r["kept"], r["refined"], r["replanned"], r["first_broken"]) == (0, 1, False, 2)
    assert "collides with object 'O9'" in r["reason"]
    assert plan["stats"]["planner_calls"] == 0
    assert [a["name"] for a in plan["actions"]] == ["moveRelaxed"]


def test_drift_refines_from_where_the_robot_is_now(world: World) -> None:
    dx, dy = 0.2, 0.1
    new = world.changed()
    for p in new["places"]:
        p["polygon"] = [[x + dx, y + dy] for x, y in p["polygon"]]
    for o in new["objects"]:
        o["position"] = [o["position"][0] + dx, o["position"][1] + dy, 0]
    x, y = world.plan["motion"][0]["path"][-1]
    plan = world.repair(new, 2, "--at", f"{x + dx},{y + dy}")
    r = plan["repair"]
    assert (r["kept"], r["refined"], r["replanned"]) == (0, 1, False)
    assert plan["motion"][0]["path"][0] == [x + dx, y + dy]
    assert plan["stats"]["planner_calls"] == 0


def test_a_disappeared_object_replans_without_it(world: World) -> None:
    new = world.changed()
    new["objects"] = []
    sgplan_goal = json.loads((world.tmp / "problem.json").read_text())
    sgplan_goal["goal"] = "(VisitedPlace P5_2)"  # a goal that named O1 could not be repaired: see below
    (world.tmp / "problem.json").write_text(json.dumps(sgplan_goal))
    plan = world.repair(new, 1)
    r = plan["repair"]
    assert r["replanned"] and r["first_broken"] == 1 and "unknown object 'O1'" in r["reason"]
    assert [m["type"] for m in plan["motion"]] == ["FollowPath"]  # nothing left to inspect
    assert r["refined"] == 1  # the move to P5_2 is the old one, from where the robot is


def test_a_goal_naming_a_lost_object_names_its_nearest_namesakes(world: World) -> None:
    new = world.changed()
    new["objects"] = [{"id": "O7", "label": "barrel", "position": [8.0, 4.0, 0], "radius": 0.3},
                      {"id": "O8", "label": "barrel", "position": [15.0, 4.0, 0], "radius": 0.3},
                      {"id": "O6", "label": "crate", "position": [7.5, 4.0, 0], "radius": 0.3}]
    out = world.repair(new, 1, code=2)["output"].strip().splitlines()
    assert len(out) == 1 and out[0].startswith("sgplan: error: ")
    assert "object 'O1'" in out[0] and "O7 (0.71 m), O8" in out[0] and "O6" not in out[0]
    assert not (world.tmp / "new.plan.json").exists()


def test_a_closed_door_replans_for_another_clause(tmp_path: Path) -> None:
    w = World(tmp_path, goal="(or (VisitedPlace P0_2) (VisitedPlace P5_1))", suspicious={})
    assert w.plan["actions"][-1]["args"][-1] == "p-p0-5f-2"  # the near room
    new = w.changed()
    for p in new["places"]:
        if p["id"] in ("P0_1", "P1_2"):  # both ways into P0_2
            p["traversable"] = False
    plan = w.repair(new, 0)
    r = plan["repair"]
    assert r["replanned"] and (r["kept"], r["refined"]) == (0, 0) and r["first_broken"] == 0
    assert plan["actions"][-1]["args"][-1] == "p-p5-5f-1"
    assert plan["stats"]["planner_calls"] >= 1


def test_a_placed_object_moved_by_a_person_is_put_back(tmp_path: Path) -> None:
    scene = grid()
    scene["objects"] = [{"id": "M", "label": "box", "position": [4.5, 1.5, 0], "radius": 0.2}]
    w = World(tmp_path, goal="(and (ObjectAtPlace M P1_2) (VisitedPlace P5_0))", scene=scene, suspicious={},
              domain="retrieval", movable=["M"])
    place = w.steps("Place")
    assert len(place) == 1
    done = place[0] + 1
    kept = w.repair(w.changed(), done)  # nothing changed: the rest holds as it is
    assert kept["motion"] == w.plan["motion"][done:] and not kept["repair"]["replanned"]
    assert kept["repair"]["kept"] == len(kept["actions"]) > 0
    new = w.changed()
    new["objects"][0]["position"] = [16.5, 7.5, 0]  # a person carried it to P5_2
    plan = w.repair(new, done)
    assert plan["repair"]["replanned"]
    assert [m["type"] for m in plan["motion"] if m["type"] != "FollowPath"] == ["Pick", "Place"]
    prob = json.loads((tmp_path / "new.problem.json").read_text())
    assert prob["progress"]["placed"] == {}  # the new scene says where it is now


def test_the_problem_scene_read_again_by_default(world: World) -> None:
    r = sgplan("repair", world.tmp / "plan.json", world.tmp / "problem.json", "--done", 1, "-o", world.tmp / "new.plan.json")
    assert r.exit_code == 0, r.output
    plan = json.loads((world.tmp / "new.plan.json").read_text())
    assert plan["repair"]["kept"] == 2 and plan["motion"] == world.plan["motion"][1:]
    world.scene["objects"].append({"id": "O9", "label": "crate", "position": [16.5, 1.5, 0], "radius": 0.3})
    (world.tmp / "old.scene.json").write_text(json.dumps(world.scene))  # a snapshot rewritten in place
    r = sgplan("repair", world.tmp / "plan.json", world.tmp / "problem.json", "--done", 1, "-o", world.tmp / "new.plan.json")
    assert r.exit_code == 0, r.output


def test_a_goal_naming_a_lost_place_names_the_nearest_places(world: World) -> None:
    new = world.changed()
    new["places"] = [p for p in new["places"] if p["id"] != "P5_2"]
    new["edges"] = [e for e in new["edges"] if "P5_2" not in e]
    out = world.repair(new, 1, code=2)["output"]
    assert "place 'P5_2'" in out and "P4_2 (3 m), P5_1 (3 m)" in out


def test_repair_with_no_way_left_is_infeasible_exit_5(world: World) -> None:
    new = world.changed()
    for p in new["places"]:
        if p["id"] in ("P4_2", "P5_1"):  # both ways into the goal place
            p["traversable"] = False
    world.repair(new, 2, code=5)
    plan = json.loads((world.tmp / "new.plan.json").read_text())
    assert plan["status"] == "infeasible" and plan["explanation"] and plan["repair"]["replanned"]


@pytest.mark.parametrize("done", ["-1", "4", "x"])
def test_repair_done_out_of_range_is_exit_2(world: World, done: str) -> None:
    r = sgplan("repair", world.tmp / "plan.json", world.tmp / "problem.json", "--done", done, "-o", world.tmp / "new.plan.json")
    assert r.exit_code == 2, r.output
    assert not (world.tmp / "new.plan.json").exists()


def _problem_and_plan(tmp: Path) -> tuple[Any, Any]:
    from sgplan.plan import load_plan
    from sgplan.problem import load_problem

    World(tmp)
    return load_problem(tmp / "problem.json"), load_plan(tmp / "plan.json")


@pytest.fixture(scope="module")
def grid_plan(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    return _problem_and_plan(tmp_path_factory.mktemp("grid"))


def _with_objects(scene: Any, extra: list[tuple[float, float, float]]) -> Any:
    from sgplan.scene.model import SceneObject

    objs = [SceneObject(f"N{k}", "crate", (x, y, 0.0), r) for k, (x, y, r) in enumerate(extra)]
    return scene.with_objects((*scene.objects, *objs))


@settings(max_examples=60)
@given(extra=st.lists(st.tuples(st.floats(0.5, 17.5), st.floats(0.5, 8.5), st.floats(0.05, 0.6)), min_size=1, max_size=4),
       closed=st.sets(st.sampled_from([f"P{i}_{j}" for i in range(6) for j in range(3)]), max_size=2),
       done=st.integers(0, 3))
def test_the_untouched_shortcut_never_keeps_what_the_verifier_breaks(grid_plan: tuple[Any, Any], extra: list[Any],
                                                                       closed: set[str], done: int) -> None:
    from dataclasses import replace as dc_replace

    from sgplan.progress import history
    from sgplan.repair import carried_over, remaining
    from sgplan.scene.model import SceneGraph
    from sgplan.untouched import untouched
    from sgplan.verify import verify_plan

    problem, plan = grid_plan
    scene = _with_objects(problem.scene, extra)
    places = [dc_replace(p, traversable=p.id not in closed) if p.id in closed else p for p in scene.places]
    scene = SceneGraph.assemble(scene.name, places, scene.edges, scene.objects, scene.regions, dict(scene.metadata))
    h = history(problem, plan, done, judge=False)
    try:
        new = carried_over(problem, scene, h, None)
    except InputError:  # the start is covered now: no repair of any kind
        return
    rest = remaining(plan, done, problem.domain)
    motion = tuple(s for ss in rest.steps for s in ss)
    if untouched(problem, new, motion, h.position):
        assert verify_plan(Plan("solved", rest.actions, motion), new).valid


def test_the_untouched_shortcut_keeps_a_far_change_without_replaying(grid_plan: tuple[Any, Any]) -> None:
    from sgplan.repair import repair

    problem, plan = grid_plan
    far = _with_objects(problem.scene, [(16.5, 1.5, 0.3)])
    got = repair(problem, plan, 1, scene=far, verified=True)
    assert got.plan.repair["reason"].startswith("no change meets") and got.plan.repair["kept"] == 2
    near = _with_objects(problem.scene, [tuple(plan.motion[2].path[-1]) + (0.3,)])
    got = repair(problem, plan, 1, scene=near, verified=True)
    assert not got.plan.repair["reason"].startswith("no change meets")
    assert verify_plan(got.plan, got.problem).valid


def test_a_put_down_object_the_scene_already_tracks_takes_the_new_scenes_position() -> None:
    from sgplan.repair import carried_over
    from sgplan.scene.model import SceneObject
    from sgplan.problem import Problem, Robot
    from sgplan.scene.native import scene_from_dict
    from sgplan.verify import History

    scene = grid()
    scene["objects"] = [{"id": "M", "label": "box", "position": [4.5, 1.5, 0], "radius": 0.2}]
    old = scene_from_dict(scene)
    problem = Problem(scene=old, robot=Robot(start=(1.5, 1.5, 0.0)), goal="(VisitedPlace P5_2)", domain="retrieval", movable=("M",))
    put = (10.5, 7.5)
    h = History(position=(1.5, 1.5), visited=(), safe=(), holding=None, placed={"M": put}, reported=False)
    drifted = old.with_objects([SceneObject("M", "box", (4.7, 1.6, 0.0), 0.2)])  # not seen again: put holds
    assert dict(carried_over(problem, drifted, h, None).progress.placed) == {"M": put}
    seen = old.with_objects([SceneObject("M", "box", (10.7, 7.6, 0.0), 0.2)])  # seen where it was put
    assert dict(carried_over(problem, seen, h, None).progress.placed) == {}
    tracked = old.with_objects([SceneObject("M", "box", put + (0.0,), 0.2)])  # the old scene saw it there
    problem2 = Problem(scene=tracked, robot=problem.robot, goal=problem.goal, domain="retrieval", movable=("M",))
    after = tracked.with_objects([SceneObject("M", "box", (10.7, 7.6, 0.0), 0.2)])  # a loop closure moved it 0.22 m
    assert dict(carried_over(problem2, after, h, None).progress.placed) == {}
