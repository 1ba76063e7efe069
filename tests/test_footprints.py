"""Object footprints and heights: the motion level, `sgplan validate` and the format agree."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from sgplan.motion import MotionPlanner
from sgplan.space import object_obstacle, point_free
from sgplan.plan import FollowPath, Plan
from sgplan.errors import ProblemError
from sgplan.problem import Problem, Robot
from sgplan.scene.native import scene_from_dict, scene_to_dict
from sgplan.verify import verify_plan

ROBOT = Robot(start=(1.0, 1.5, 0.0), radius=0.3)
START, GOAL = (1.0, 1.5), (9.0, 1.5)


def box(cx: float, cy: float, length: float, width: float, angle_deg: float) -> list[list[float]]:
    """Corners of a length x width box centred at (cx, cy), its long side at `angle_deg`."""
    a = math.radians(angle_deg)
    u, v = (math.cos(a), math.sin(a)), (-math.sin(a), math.cos(a))
    return [
        [cx + su * length / 2 * u[0] + sv * width / 2 * v[0], cy + su * length / 2 * u[1] + sv * width / 2 * v[1]]
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]


def corridor(objects: list[dict]) -> dict:
    """A 10 m x 3 m corridor of three places; the middle one is 4 <= x <= 6."""
    cells = [(0, 4), (4, 6), (6, 10)]
    places = [{"id": f"P{i}", "polygon": [[a, 0], [b, 0], [b, 3], [a, 3]]} for i, (a, b) in enumerate(cells)]
    return {"format": "sgplan-scene/1", "name": "corridor", "places": places,
            "edges": [["P0", "P1"], ["P1", "P2"]], "objects": objects}


# A 2.4 m x 0.5 m table turned by 20 degrees: its bounding disk (radius 1.23 m + robot 0.3 m)
# spans the 3 m corridor, the box itself leaves 0.85 m free below it.
TABLE_BOX = box(5.0, 1.5, 2.4, 0.5, 20.0)
TABLE_R = 0.5 * math.hypot(2.4, 0.5)


def table(**extra) -> dict:
    return {"id": "T", "label": "table", "position": [5.0, 1.5, 0.0], "radius": TABLE_R, "place": "P1", **extra}


def problem_for(scene_dict: dict, robot: Robot = ROBOT) -> Problem:
    return Problem(scene=scene_from_dict(scene_dict), robot=robot, goal="(VisitedPlace P2)")


def plan_of(path) -> Plan:
    return Plan(status="solved", motion=(FollowPath(tuple(path)),))


def test_a_rotated_box_lets_the_robot_pass_where_its_disk_did_not():
    disk_only = problem_for(corridor([table()]))
    res = MotionPlanner(disk_only.scene, ROBOT).plan(START, GOAL)
    assert not res.ok

    boxed = problem_for(corridor([table(footprint=TABLE_BOX)]))
    res = MotionPlanner(boxed.scene, ROBOT).plan(START, GOAL)
    assert res.ok, res.reason
    verdict = verify_plan(plan_of(res.path), boxed)
    assert verdict.valid, verdict.violation
    line = LineString(res.path)
    assert line.distance(shapely.Polygon(TABLE_BOX)) >= ROBOT.radius - 1e-6
    assert line.distance(Point(5.0, 1.5)) < TABLE_R + ROBOT.radius  # through the old disk


def test_an_object_above_the_height_band_is_no_obstacle():
    # A shelf hanging 1.2-1.6 m above the floor across the whole corridor.
    shelf = {"id": "S", "label": "shelf", "position": [5.0, 1.5, 1.4], "radius": 1.6,
             "footprint": [[4.5, -0.5], [5.5, -0.5], [5.5, 3.5], [4.5, 3.5]], "z_range": [1.2, 1.6]}
    low = problem_for(corridor([shelf]))
    res = MotionPlanner(low.scene, ROBOT).plan(START, GOAL)
    assert res.ok, res.reason
    assert verify_plan(plan_of(res.path), low).valid
    assert object_obstacle(low.scene.object("S"), ROBOT) is None

    tall = Robot(start=ROBOT.start, radius=ROBOT.radius, height=1.5)
    high = problem_for(corridor([shelf]), tall)
    assert not MotionPlanner(high.scene, tall).plan(START, GOAL).ok
    verdict = verify_plan(plan_of([START, GOAL]), high)
    assert not verdict.valid and "object 'S'" in verdict.violation


def test_the_straight_line_through_a_footprint_is_rejected_by_both():
    boxed = problem_for(corridor([table(footprint=TABLE_BOX)]))
    verdict = verify_plan(plan_of([START, GOAL]), boxed)
    assert not verdict.valid and "collides with object 'T'" in verdict.violation
    assert not point_free(boxed.scene, ROBOT, (5.0, 1.5), hazards={})
    # A point inside the old disk but clear of the box is free for both.
    assert point_free(boxed.scene, ROBOT, (5.0, 0.35), hazards={})
    verdict = verify_plan(plan_of([START, (3.0, 0.35), (5.0, 0.35)]), boxed)
    assert verdict.violation.startswith("goal not satisfied")  # no collision on the way


@settings(max_examples=25)
@given(
    cx=st.floats(2.0, 8.0), cy=st.floats(0.5, 2.5), length=st.floats(0.3, 2.5), width=st.floats(0.1, 0.8),
    angle=st.floats(0.0, 180.0), px=st.floats(0.05, 9.95), py=st.floats(0.05, 2.95),
)
def test_validate_and_the_motion_level_agree_on_footprints(cx, cy, length, width, angle, px, py):
    obj = {"id": "B", "label": "box", "position": [cx, cy, 0.0], "radius": 0.0, "footprint": box(cx, cy, length, width, angle)}
    scene = scene_from_dict(corridor([obj]))
    gap = shapely.Polygon(obj["footprint"]).distance(Point(px, py)) - ROBOT.radius
    if abs(gap) > 1e-4:  # away from the exact boundary, the three tests give one answer
        assert point_free(scene, ROBOT, (px, py), hazards={}) == (gap > 0)
        robot = Robot(start=(px, py, 0.0), radius=ROBOT.radius)
        if gap > 0:
            verdict = verify_plan(plan_of([(px, py)]), Problem(scene=scene, robot=robot, goal="(VisitedPlace P0)"))
            assert verdict.violation is None or verdict.violation.startswith("goal not satisfied")
        else:
            with pytest.raises(ProblemError, match="collides with object 'B'"):
                Problem(scene=scene, robot=robot, goal="(VisitedPlace P0)")
    ends_free = all(point_free(scene, ROBOT, xy, hazards={}) for xy in (START, GOAL))
    res = MotionPlanner(scene, ROBOT).plan(START, GOAL) if ends_free else None
    if res is not None and res.ok:  # a trajectory of the motion level is one validate accepts
        verdict = verify_plan(plan_of(res.path), Problem(scene=scene, robot=ROBOT, goal="(VisitedPlace P2)"))
        assert verdict.valid, verdict.violation


def test_footprint_and_z_range_round_trip_byte_identical():
    data = corridor([table(footprint=TABLE_BOX, z_range=[0.0, 0.75])])
    text = json.dumps(scene_to_dict(scene_from_dict(data)), separators=(",", ":"))
    again = json.dumps(scene_to_dict(scene_from_dict(json.loads(text))), separators=(",", ":"))
    assert text == again
    o = json.loads(text)["objects"][0]
    assert o["z_range"] == [0.0, 0.75] and len(o["footprint"]) == 4
    plain = json.dumps(scene_to_dict(scene_from_dict(corridor([table()]))))
    assert "footprint" not in plain and "z_range" not in plain


def test_a_moved_object_takes_its_footprint_along():
    scene = scene_from_dict(corridor([table(footprint=TABLE_BOX)]))
    o = scene.object("T")
    here, there = object_obstacle(o, ROBOT), object_obstacle(o, ROBOT, (8.0, 1.0))
    assert here is not None and there is not None
    moved = shapely.affinity.translate(here.footprint, 3.0, -0.5)
    assert there.footprint.equals_exact(moved, 1e-9)
    assert point_free(scene, ROBOT, (5.0, 1.5), hazards={}, moved={"T": (8.0, 1.0)})
    assert not point_free(scene, ROBOT, (8.0, 1.0), hazards={}, moved={"T": (8.0, 1.0)})


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"footprint": [[0, 0], [1, 1]]}, "at least 3"),
        ({"footprint": [[4, 0], [6, 2], [6, 0], [4, 2]]}, "invalid footprint"),
        ({"z_range": [1.0, 0.5]}, "z_range"),
        ({"z_range": [1.0]}, "z_range"),
    ],
)
def test_bad_footprints_are_exit_2_with_one_line(tmp_path, bad, message):
    path = tmp_path / "bad.scene.json"
    path.write_text(json.dumps(corridor([table(**bad)])))
    out = subprocess.run([sys.executable, "-m", "sgplan.cli", "info", str(path)], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.startswith("sgplan: error:") and out.stderr.count("\n") == 1 and message in out.stderr


# --- the Hydra loader: footprints from oriented bounding boxes ---------------------------------


def _dsg_with_boxes(boxes):
    """A real spark_dsg graph: one 2D place (its boundary at z = 0.3) and objects with boxes
    given as (centre xyz, dimensions, yaw in degrees)."""
    import numpy as np
    import spark_dsg

    g = spark_dsg.DynamicSceneGraph()
    g.add_layer(3, 1, "MESH_PLACES")
    a = spark_dsg.Place2dNodeAttributes()
    a.position = np.array([5.0, 5.0, 0.3])
    a.boundary = [np.array([x, y, 0.3]) for x, y in ((0, 0), (10, 0), (10, 10), (0, 10))]
    assert g.add_node(3, spark_dsg.NodeSymbol("P", 1), a, 1)
    for k, (centre, dims, yaw) in enumerate(boxes):
        t = math.radians(yaw)
        rot = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]], dtype=np.float32)
        o = spark_dsg.ObjectNodeAttributes()
        o.position = np.array(centre, dtype=float)
        o.bounding_box = spark_dsg.BoundingBox(spark_dsg.BoundingBoxType.OBB, np.array(dims, dtype=np.float32),
                                               np.array(centre, dtype=np.float32), rot)
        assert g.add_node(2, spark_dsg.NodeSymbol("O", k), o)
    return g


def test_hydra_objects_get_their_oriented_box_and_height_above_the_floor(tmp_path):
    from sgplan.scene.load import load_scene

    g = _dsg_with_boxes([((3.0, 4.0, 0.7), (2.0, 0.4, 0.8), 30.0), ((7.0, 7.0, 2.3), (1.0, 0.5, 0.4), 0.0)])
    path = tmp_path / "boxes.json"
    g.save(str(path), False)
    scene = load_scene(path)
    desk, shelf = scene.objects
    want = shapely.Polygon(box(3.0, 4.0, 2.0, 0.4, 30.0))
    assert shapely.Polygon(desk.footprint).symmetric_difference(want).area < 1e-5
    assert desk.z_range == pytest.approx((0.0, 0.8), abs=1e-5)  # floor: the place boundary's z
    assert shelf.z_range == pytest.approx((1.8, 2.2), abs=1e-5)
    robot = Robot(start=(1.0, 1.0, 0.0), radius=0.3)
    assert object_obstacle(desk, robot) is not None and object_obstacle(shelf, robot) is None
    assert object_obstacle(shelf, Robot(start=(1.0, 1.0, 0.0), height=2.0)) is not None


def test_real_hydra_objects_keep_their_axis_aligned_boxes():
    from pathlib import Path

    import spark_dsg
    from sgplan.scene.load import load_scene

    path = Path(__file__).parent / "data" / "real" / "b45_mesh_places.json"
    scene = load_scene(path)
    g = spark_dsg.DynamicSceneGraph.load(str(path))
    for n in g.get_layer(2).nodes:
        o = scene.object(f"O{n.id.category_id}")
        bb = n.attributes.bounding_box
        lo, hi = [float(v) for v in bb.min], [float(v) for v in bb.max]
        assert shapely.Polygon(o.footprint).hausdorff_distance(shapely.box(lo[0], lo[1], hi[0], hi[1])) < 1e-5  # float32 boxes
        assert o.z_range[1] - o.z_range[0] == pytest.approx(hi[2] - lo[2], abs=1e-5)
    # signs on the walls and the like: objects, but no obstacle for a 1 m robot
    above = [o for o in scene.objects if o.z_range[0] >= 1.0]
    assert 0 < len(above) < len(scene.objects)
