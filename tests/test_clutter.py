"""Put poses in clutter, through the CLI as a user runs it: a place with room for exactly one more
object solves, the same place with an object too big for it is infeasible with a proved
`no_pose` at once, and two boxes that fit a nook only side by side both go in. Real Fast
Downward, the verifier on every plan (`sgplan validate`)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from scenes import rect
from sgplan.motion import regions
from sgplan.scene.native import scene_from_dict


def _box(oid: str, x: float, y: float, side: float) -> dict:
    h = side / 2
    return {"id": oid, "label": "box", "position": [x, y, 0.0], "radius": h, "footprint": rect(x - h, y - h, x + h, y + h)}


def _write(tmp: Path, places: dict[str, list], objects: list[dict], goal: str, movable: list[str]) -> None:
    scene = {"format": "sgplan-scene/1", "name": "clutter", "places": [{"id": k, "polygon": v} for k, v in places.items()],
             "edges": [["Room", k] for k in places if k != "Room"], "objects": objects}
    (tmp / "clutter.scene.json").write_text(json.dumps(scene))
    prob = {"format": "sgplan-problem/1", "scene": "clutter.scene.json", "domain": "retrieval", "movable": movable,
            "robot": {"start": [1.0, -2.5, 0.0], "radius": 0.2, "reach": 1.0}, "goal": goal}
    (tmp / "p.problem.json").write_text(json.dumps(prob))


def _run(tmp: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, cwd=tmp, timeout=300)


def _shelf(tmp: Path, side: float) -> None:
    # Room below a 2 x 1 m shelf that a fixed 1.35 m crate fills but for a 0.65 m slot at its end:
    # a box's outline may hang into the room, but then it meets the crate, so a 0.6 m box fits the
    # slot (a 5 cm play) and a 0.7 m one nowhere.
    places = {"Room": rect(0, -3, 12, 0), "Shelf": rect(10, 0, 12, 1)}
    objects = [{"id": "Crate", "label": "crate", "position": [10.675, 0.5, 0.0], "radius": 0.7, "footprint": rect(10, 0.1, 11.35, 0.9)},
               _box("Box", 3.0, -1.5, side)]
    _write(tmp, places, objects, "(ObjectAtPlace Box Shelf)", ["Box"])


def test_a_place_with_room_for_exactly_one_more_object_solves(tmp_path: Path) -> None:
    _shelf(tmp_path, 0.6)
    r = _run(tmp_path, "solve", "p.problem.json", "-o", "plan.json")
    assert r.returncode == 0, r.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    put = next(m for m in plan["motion"] if m["type"] == "Place")
    assert 11.65 <= put["position"][0] <= 11.7  # the slot
    assert _run(tmp_path, "validate", "plan.json", "p.problem.json").returncode == 0


def test_the_same_place_with_an_object_too_big_for_it_is_infeasible_with_a_proved_no_pose(tmp_path: Path) -> None:
    _shelf(tmp_path, 0.7)
    r = _run(tmp_path, "solve", "p.problem.json", "-o", "plan.json")
    assert r.returncode == 5, r.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["status"] == "infeasible" and plan["stats"]["skeletons_tried"] <= 1
    no_pose = [e for e in plan["explanation"] if e["kind"] == "no_pose"]
    assert [(e["place"], e["object"], e["objects"], e["proved"]) for e in no_pose] == [("Shelf", "Box", ["Crate"], True)]
    assert plan["stats"]["facts_learnt"] == {"no_pose": 1}


def test_two_objects_that_fit_a_nook_only_side_by_side_both_go_in(tmp_path: Path) -> None:
    # A 1.3 x 0.7 m nook: two 0.6 m boxes fit only at its two ends (a box in its middle leaves the
    # other no room, and none can stand above another: their outlines would leave the ground).
    places = {"Room": rect(0, -3, 12, 0), "Nook": rect(10, 0, 11.3, 0.7)}
    _write(tmp_path, places, [_box("A", 3.0, -1.5, 0.6), _box("B", 5.0, -1.5, 0.6)],
           "(and (ObjectAtPlace A Nook) (ObjectAtPlace B Nook))", ["A", "B"])
    r = _run(tmp_path, "solve", "p.problem.json", "-o", "plan.json")
    assert r.returncode == 0, r.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    xs = sorted(m["position"][0] for m in plan["motion"] if m["type"] == "Place")
    assert len(xs) == 2 and xs[1] - xs[0] >= 0.6
    assert _run(tmp_path, "validate", "plan.json", "p.problem.json").returncode == 0


def test_a_crate_too_large_to_pick_that_fills_the_place_proves_it_full_after_one_skeleton(tmp_path: Path) -> None:
    # The crate is movable, but its footprint covers every robot position within reach of its
    # centre, so nothing ever picks it: the shelf it covers is full for good. Before the relaxed
    # test a second skeleton tried to pick the crate to learn that (one per such object on mp3d).
    places = {"Room": rect(0, -3, 12, 0), "Shelf": rect(10, 0, 12, 1)}
    crate = {"id": "Crate", "label": "crate", "position": [10.75, -0.25, 0.0], "radius": 1.25, "footprint": rect(9.5, -1.5, 12, 1)}
    _write(tmp_path, places, [crate, _box("Box", 3.0, -1.5, 0.6)], "(ObjectAtPlace Box Shelf)", ["Box", "Crate"])
    r = _run(tmp_path, "solve", "p.problem.json", "-o", "plan.json")
    assert r.returncode == 5, r.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["status"] == "infeasible" and plan["stats"]["skeletons_tried"] == 1
    no_pose = [(e["place"], e["object"], e["objects"], e["proved"]) for e in plan["explanation"] if e["kind"] == "no_pose"]
    assert ("Shelf", "Box", ["Crate"], True) in no_pose
    assert any("Crate, which nothing can pick" in e["message"] for e in plan["explanation"] if e["kind"] == "no_pose")
    assert plan["stats"]["facts_learnt"].get("no_pose_guessed", 0) == 0


def test_mp3d_an_enclosed_object_into_a_place_with_no_room_for_it_is_infeasible_at_once(tmp_path: Path) -> None:
    # O264 stands enclosed by O0, O195 and O199; p7 has no room for it even with every movable
    # object gone. Skeletons used to fail at setting the three down, one after the other (6
    # skeletons and 16 s, or the 30 s limit); the relaxed test proves the put pose dead after the first.
    from sgplan.bench.realcases import retrieval_cases, retrieval_problem
    from sgplan.load import load_any
    from sgplan.problem import problem_to_dict

    real = Path(__file__).resolve().parent / "data" / "real" / "mp3d_x8F5xyUWy9e_places3d.json"
    scene = load_any(real)[0]
    prob = retrieval_problem(scene, retrieval_cases(scene, 30, 1, crowded=True)[29])
    assert prob.goal == "(and (ObjectAtPlace O264 p7) (VisitedPlace p1564))"
    data = {**problem_to_dict(prob), "scene": str(real)}
    (tmp_path / "p.problem.json").write_text(json.dumps(data))
    r = _run(tmp_path, "solve", "p.problem.json", "--time-limit", "30", "-o", "plan.json")
    assert r.returncode == 5, r.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["status"] == "infeasible" and plan["stats"]["skeletons_tried"] <= 2
    no_pose = {(e["place"], e["object"]): e for e in plan["explanation"] if e["kind"] == "no_pose"}
    assert no_pose[("p7", "O264")]["proved"] and "fixed obstacles" in no_pose[("p7", "O264")]["message"]


def test_mp3d_objects_the_relaxation_calls_unmovable_have_no_free_robot_position_within_reach() -> None:
    # An oracle apart from the streams: a 5 mm x 0.5 degree polar grid of robot centres within reach of each
    # object's centre, none both in a traversable place and a robot radius clear of the footprint.
    import numpy as np
    import shapely

    from sgplan.bench.realcases import standing_objects
    from sgplan.load import load_any
    from sgplan.problem import Problem, Robot
    from sgplan.solve.relaxation import unmovable

    scene = load_any(Path(__file__).resolve().parent / "data" / "real" / "mp3d_x8F5xyUWy9e_places3d.json")[0]
    robot = Robot(start=(0.0, 0.0, 0.0), radius=0.2)
    p = Problem(scene=scene, robot=robot, goal="(VisitedPlace p7)", domain="retrieval", movable=standing_objects(scene))
    stuck = unmovable(p, p.movable, {})
    assert {"O136", "O140", "O147", "O255"} <= stuck and "O0" not in stuck  # O0 is picked in mp3d plans
    r, a = np.meshgrid(np.arange(0.0, robot.reach, 0.005), np.radians(np.arange(0.0, 360.0, 0.5)))
    for o in sorted(stuck):
        obj = scene.object(o)
        pts = shapely.points(obj.xy[0] + (r * np.cos(a)).ravel(), obj.xy[1] + (r * np.sin(a)).ravel())
        clear = pts[shapely.distance(obj.outline_at(), pts) >= robot.radius]
        near = shapely.Point(obj.xy).buffer(robot.reach)
        ground = shapely.union_all([pl.polygon for pl in scene.places_intersecting(near) if pl.traversable])
        assert not np.any(shapely.covers(ground, clear)), o


# --- the region itself: exact against a direct test of the outline ------------------------------
@settings(max_examples=60, deadline=None)
@given(st.floats(0.2, 1.2), st.floats(0.2, 1.2), st.floats(0.0, 1.5), st.floats(-1.0, 3.0), st.floats(-1.0, 3.0))
def test_a_centre_in_the_fit_region_puts_the_outline_inside_the_ground_and_off_the_other(w: float, h: float, turn: float,
                                                                                            x: float, y: float) -> None:
    # An L-shaped ground, a slanted w x h box, a fixed square: the region says exactly where the
    # box's centre may go (away from a hair around its boundary, where rounding decides).
    from shapely import affinity

    ground = Polygon([(0, 0), (3, 0), (3, 1), (1, 1), (1, 3), (0, 3)])
    outline = affinity.rotate(Polygon(rect(-w / 2, -h / 2, w / 2, h / 2)), turn, origin=(0, 0), use_radians=True)
    scene = scene_from_dict({"format": "sgplan-scene/1", "name": "l", "edges": [],
                             "places": [{"id": "L", "polygon": [list(c) for c in ground.exterior.coords[:-1]]}],
                             "objects": [{"id": "B", "position": [0.0, 0.0, 0.0], "radius": 0.1,
                                          "footprint": [list(c) for c in outline.exterior.coords[:-1]]},
                                         {"id": "F", "position": [2.5, 0.5, 0.0], "radius": 0.1, "footprint": rect(2.3, 0.3, 2.7, 0.7)}]})
    fit = regions.fit_region(scene, "B", ground, ground)
    region = regions.off_outlines(scene, "B", fit, [("F", None)])
    at = affinity.translate(outline, x, y)
    fits = ground.contains(Point(x, y)) and ground.covers(at)
    apart = at.distance(scene.object("F").outline_at())
    if region.covers(Point(x, y)):  # every centre it gives is free
        assert ground.buffer(1e-9).covers(at) and apart > 2 * regions.GAP - 1e-9
    elif fits and apart > 2.1 * regions.GAP:  # and it leaves out none that is, but on a hair around its boundary
        assert region.boundary.distance(Point(x, y)) < 1e-6 or at.boundary.distance(ground.boundary) < 1e-6
