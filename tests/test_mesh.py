"""The mesh layer: a problem's mesh cut to the robot's height band closes and opens the way."""

from __future__ import annotations

import json
from dataclasses import replace
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from sgplan.errors import ProblemError
from sgplan.motion import MotionPlanner
from sgplan.space import point_free
from sgplan.plan import FollowPath, Plan, load_plan
from sgplan.problem import Problem, load_problem, problem_to_dict
from sgplan.scene.generators.office import furniture
from sgplan.scene.mesh import EDGE_PAD, merge_collinear, mesh_footprint, project, slab_triangles
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parent.parent


def sgplan(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def box(x0, y0, x1, y1, z0, z1) -> trimesh.Trimesh:
    centre = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)
    return trimesh.creation.box(extents=(x1 - x0, y1 - y0, z1 - z0), transform=trimesh.transformations.translation_matrix(centre))


def write_corridor(tmp: Path, mesh: trimesh.Trimesh | None, mesh_name: str = "walls.ply", **robot) -> Path:
    """A 10 m x 3 m corridor of three places (x in [0,4], [4,6], [6,10]); the problem asks to
    reach the far place from (1, 1.5), with `mesh` as its mesh."""
    cells = [(0, 4), (4, 6), (6, 10)]
    scene = {"format": "sgplan-scene/1", "name": "corridor",
             "places": [{"id": f"P{i}", "polygon": [[a, 0], [b, 0], [b, 3], [a, 3]]} for i, (a, b) in enumerate(cells)],
             "edges": [["P0", "P1"], ["P1", "P2"]], "objects": []}
    (tmp / "corridor.scene.json").write_text(json.dumps(scene))
    prob = {"format": "sgplan-problem/1", "scene": "corridor.scene.json",
            "robot": {"start": [1.0, 1.5], "radius": 0.3, **robot}, "goal": "(VisitedPlace P2)"}
    if mesh is not None:
        mesh.export(tmp / mesh_name)
        prob["mesh"] = {"path": mesh_name, "floor": 0.0}
    path = tmp / "corridor.problem.json"
    path.write_text(json.dumps(prob))
    return path


def wall_across(gap: tuple[float, float] | None = None) -> trimesh.Trimesh:
    """A 2.5 m wall across the corridor at 4.9 <= x <= 5.1, optionally with a doorway (and a
    lintel over it from 2.1 m up), on a floor plate just below z = 0."""
    parts = [box(-1, -1, 11, 4, -0.02, 0.0)]
    if gap is None:
        parts.append(box(4.9, -1, 5.1, 4, 0, 2.5))
    else:
        lo, hi = gap
        parts += [box(4.9, -1, 5.1, lo, 0, 2.5), box(4.9, hi, 5.1, 4, 0, 2.5), box(4.9, lo, 5.1, hi, 2.1, 2.5)]
    return trimesh.util.concatenate(parts)


def test_a_wall_from_the_mesh_closes_a_corridor_the_places_leave_open(tmp_path):
    open_path = write_corridor(tmp_path, None)
    r = sgplan("solve", str(open_path), "-o", "open.plan.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    walled = write_corridor(tmp_path, wall_across())
    r = sgplan("solve", str(walled), "-o", "walled.plan.json", cwd=tmp_path)
    assert r.returncode == 5, r.stdout + r.stderr
    assert json.loads((tmp_path / "walled.plan.json").read_text())["status"] == "infeasible"
    # the plan that was fine without the wall goes through it: validate says where
    r = sgplan("validate", "open.plan.json", str(walled), cwd=tmp_path)
    assert r.returncode == 1 and "collides with the mesh" in r.stdout + r.stderr


def test_a_mesh_with_a_doorway_lets_the_robot_through(tmp_path):
    path = write_corridor(tmp_path, wall_across(gap=(1.0, 2.0)))
    r = sgplan("solve", str(path), "-o", "door.plan.json", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    r = sgplan("validate", "door.plan.json", str(path), cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    plan = load_plan(tmp_path / "door.plan.json")
    line = LineString([xy for m in plan.motion for xy in getattr(m, "path", ())])
    crossing = line.intersection(LineString([(5.0, -1), (5.0, 4)]))
    assert 1.3 - 1e-6 <= crossing.y <= 1.7 + 1e-6  # through the doorway, 0.3 m from each jamb
    # a doorway narrower than the robot is a wall
    narrow = write_corridor(tmp_path, wall_across(gap=(1.2, 1.7)))
    prob = load_problem(narrow)
    assert not MotionPlanner(prob.scene, prob.robot).plan((1.0, 1.5), (9.0, 1.5)).ok


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".glb", ".stl"])
def test_every_mesh_format_gives_the_same_obstacles(tmp_path, suffix):
    mesh = wall_across(gap=(1.0, 2.0))
    mesh.export(tmp_path / f"w{suffix}")
    got = shapely.union_all(mesh_footprint(tmp_path / f"w{suffix}", 0.0, 1.0))
    want = shapely.union_all([shapely.box(4.9, -1, 5.1, 1.0), shapely.box(4.9, 2.0, 5.1, 4)])
    # vertical faces only: the outlines of the two jambs (the lintel and floor are outside the slab)
    assert got.buffer(0.01).covers(want.boundary) and want.buffer(0.01).covers(got)


def test_the_slab_keeps_only_the_height_band_above_the_floor():
    shelf, rug = box(0, 0, 1, 1, 1.2, 2.0), box(2, 0, 3, 1, 0.0, 0.04)
    table = box(4, 0, 5, 1, 0.7, 0.75)  # a table top inside the band: its area counts
    mesh = trimesh.util.concatenate([shelf, rug, table])
    polys = project(slab_triangles(mesh, 0.0, 1.0))
    assert len(polys) == 1 and polys[0].buffer(1e-6).covers(shapely.box(4, 0, 5, 1))
    assert project(slab_triangles(mesh, 0.0, 1.5))[0].bounds[0] == pytest.approx(0.0, abs=1e-2)  # the shelf now meets it
    assert project(slab_triangles(mesh, 10.0, 1.0)) == []  # a floor above everything
    # a wall crossing the slab planes is cut to the band, then projected
    wall = box(0, 0, 2, 0.1, -1.0, 3.0)
    (p,) = project(slab_triangles(wall, 0.0, 1.0))
    assert p.buffer(0.01).covers(shapely.box(0, 0, 2, 0.1).boundary)


def test_collinear_pieces_merge_into_one_segment():
    segs = np.array([[[0, 0], [1, 0]], [[0.5, 0], [2, 0]], [[3, 0], [4, 0]], [[0, 1], [1, 1]], [[1, 1], [2, 1]]], dtype=float)
    merged = shapely.union_all(shapely.linestrings(merge_collinear(segs)))
    want = shapely.union_all(shapely.linestrings(segs))
    assert len(merge_collinear(segs)) == 3 and merged.equals(want)


def test_the_office_mesh_has_its_walls_and_tables_and_not_its_lintels(tmp_path):
    r = sgplan("generate", "office", "-o", "office.json", "--mesh", "walls.ply", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    prob = {"format": "sgplan-problem/1", "scene": "office.json", "mesh": {"path": "walls.ply"},
            "robot": {"start": [1.0, 1.0], "radius": 0.3}, "goal": "(VisitedPlace P1)"}
    (tmp_path / "p.json").write_text(json.dumps(prob))
    p = load_problem(tmp_path / "p.json")
    scene = p.scene
    tables = shapely.union_all([shapely.box(b.x0, b.y0, b.x1, b.y1) for b in furniture(scene)]).buffer(2 * EDGE_PAD)
    walls = shapely.union_all(list(scene.mesh_obstacles)).difference(tables)
    places = shapely.union_all([q.polygon for q in scene.places])
    # the walls are where the places are not: they touch the places but never enter them
    # (beyond the padding given to a vertical face's projection); the tables stand inside
    assert not walls.intersects(places.buffer(-2 * EDGE_PAD))
    assert walls.intersects(places)
    doors = [q for q in scene.places if q.terrain == "door"]
    assert doors and all(point_free(scene, p.robot, q.centroid, hazards={}) for q in doors)
    # a table (top at 0.72 m on four legs) is an obstacle for a 1 m robot; a 0.5 m one passes
    # under it, between the legs, but not through a leg
    top, leg = furniture(scene)[:2]
    under = ((top.x0 + top.x1) / 2, (top.y0 + top.y1) / 2)
    assert not point_free(scene, p.robot, under, hazards={})
    low_robot = replace(p.robot, radius=0.1, height=0.5)
    low = scene.with_mesh_obstacles(mesh_footprint(tmp_path / "walls.ply", 0.0, low_robot.height))
    assert point_free(low, low_robot, under, hazards={})
    assert not point_free(low, low_robot, (leg.x0 + 0.02, leg.y0 + 0.02), hazards={})
    info = sgplan("info", "p.json", "--json", cwd=tmp_path)
    assert info.returncode == 0 and json.loads(info.stdout)["mesh_obstacles"] == scene.mesh_obstacle_count >= 1
    shown = sgplan("show", "p.json", "-o", "p.png", cwd=tmp_path)
    assert shown.returncode == 0 and (tmp_path / "p.png").stat().st_size > 10_000


def test_robot_height_and_mesh_round_trip_through_the_problem_writer(tmp_path):
    path = write_corridor(tmp_path, wall_across(), height=1.4)
    prob = load_problem(path)
    out = problem_to_dict(prob, relative_to=tmp_path)
    assert out["robot"]["height"] == 1.4 and out["mesh"] == {"path": "walls.ply", "floor": 0.0}
    plain = problem_to_dict(load_problem(write_corridor(tmp_path / ".", None)), relative_to=tmp_path)
    assert "height" not in plain["robot"] and "mesh" not in plain


@pytest.mark.parametrize(
    "content, name, message",
    [
        (b"\x00\x01garbage", "walls.ply", "cannot read mesh"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n", "walls.ply", "cannot read mesh"),
        (b"", "walls.obj", "no triangles"),
        (b"1 2 3", "walls.xyz", "not a mesh file"),
        (None, "missing.ply", "no such mesh file"),
    ],
)
def test_an_unreadable_mesh_is_exit_2_with_one_line(tmp_path, content, name, message):
    check_unreadable(tmp_path, content, name, message, "info")


@pytest.mark.parametrize("command", ["solve", "validate"])
def test_every_command_reading_the_problem_rejects_an_unreadable_mesh(tmp_path, command):
    check_unreadable(tmp_path, b"\x00\x01garbage", "walls.ply", "cannot read mesh", command)


def check_unreadable(tmp_path, content, name, message, command):
    path = write_corridor(tmp_path, None)
    data = json.loads(path.read_text())
    data["mesh"] = {"path": name, "floor": 0.0}
    path.write_text(json.dumps(data))
    if content is not None:
        (tmp_path / name).write_bytes(content)
    (tmp_path / "plan.json").write_text(json.dumps({"format": "sgplan-plan/1", "status": "solved", "actions": [], "motion": []}))
    args = {"info": ["info", str(path)], "solve": ["solve", str(path), "-o", "out.json"],
            "validate": ["validate", "plan.json", str(path)]}[command]
    r = sgplan(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.startswith("sgplan: error:") and r.stderr.count("\n") == 1 and message in r.stderr
    assert not (tmp_path / "out.json").exists()


def test_a_start_too_close_to_the_mesh_is_bad_input(tmp_path):
    mesh = trimesh.util.concatenate([box(1.1, 0, 1.3, 3, 0, 2)])
    path = write_corridor(tmp_path, mesh)
    with pytest.raises(ProblemError, match="within the robot radius of the mesh"):
        load_problem(path)


@settings(max_examples=20)
@given(st.lists(st.tuples(st.floats(0.5, 9.0), st.floats(-0.5, 2.5), st.floats(0.1, 1.0), st.floats(0.1, 1.5)), min_size=1, max_size=4),
       st.floats(0.2, 9.8), st.floats(0.2, 2.8))
def test_validate_and_the_motion_level_agree_on_mesh_obstacles(tmp_path_factory, walls, px, py):
    tmp = tmp_path_factory.mktemp("mesh")
    mesh = trimesh.util.concatenate([box(x, y, x + w, y + h, 0.0, 2.0) for x, y, w, h in walls])
    prob = load_problem(write_corridor(tmp, None))
    pieces = project(slab_triangles(mesh, 0.0, prob.robot.height))
    scene = prob.scene.with_mesh_obstacles(pieces)
    gap = shapely.union_all(pieces).distance(Point(px, py)) - prob.robot.radius
    if abs(gap) > 1e-4:
        assert point_free(scene, prob.robot, (px, py), hazards={}) == (gap > 0)
    ends = [(1.0, 1.5), (9.0, 1.5)]
    if not all(point_free(scene, prob.robot, xy, hazards={}) for xy in ends):
        return
    res = MotionPlanner(scene, prob.robot).plan(*ends)
    if res.ok:  # a trajectory of the motion level is one validate accepts
        walled = Problem(scene=scene, robot=prob.robot, goal=prob.goal)
        verdict = verify_plan(Plan(status="solved", motion=(FollowPath(res.path),)), walled)
        assert verdict.valid, verdict.violation
    else:  # the walls leave no way: no straight line either
        assert LineString(ends).distance(shapely.union_all(pieces)) < prob.robot.radius + 1e-6
