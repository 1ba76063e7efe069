"""Regressions for defects found by `scripts/stress_trials.py` (one test per defect, each fast)."""

from __future__ import annotations

import random
from dataclasses import replace
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point

from sgplan.space import point_free
from sgplan.motion.crossable import MIN_LENGTH, crossable
from sgplan.motion.places import PlaceIndex
from sgplan.motion.streams import Draw, sample_poses_in_place
from sgplan.plan import Plan, PlaceObject
from sgplan.problem import Problem, Robot
from sgplan.scene.load import load_scene
from sgplan.scene.model import SceneGraph
from sgplan.solve import SolveOptions, solve
from sgplan.verify import start_visits, verify_plan

REAL = Path(__file__).parent / "data" / "real"


def _overlay_crossable(index: PlaceIndex, polys: np.ndarray) -> list[set[int]]:
    """The definition: scene edges, plus traversable places whose common part is an area or a line."""
    n = len(polys)
    out = [{j for j, _w in index.adj[i]} for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            if not (index.traversable[i] and index.traversable[j]):
                continue
            inter = polys[i].intersection(polys[j])
            if inter.area > 0 or inter.length > MIN_LENGTH:
                out[i].add(j)
                out[j].add(i)
    return out


def test_crossable_places_match_the_overlay_definition() -> None:
    scene = load_scene(REAL / "uhumans_apartment_places3d.json")
    index = PlaceIndex(scene)
    polys = np.array([p.polygon for p in scene.places], dtype=object)
    got = [{j for j, _w in nb} for nb in crossable(index, polys)]
    assert got == _overlay_crossable(index, polys)


def test_crossable_places_of_overlapping_disks_skip_the_overlay() -> None:
    """Stress defect: every uhumans2 solve spent ~4 s CPU (20 s wall on a shared machine) in
    `crossable`, which overlaid all 83,000 pairs of overlapping 3D-place disks only to learn
    that they share area. Overlapping interiors are now told by a relate test; the cost must
    stay well under that of the overlay it replaced (measured on the same pairs, same machine;
    mp3d's 3D places are such disks too, and load in a fraction of a second)."""
    scene = load_scene(REAL / "mp3d_x8F5xyUWy9e_places3d.json")
    index = PlaceIndex(scene)
    polys = np.array([p.polygon for p in scene.places], dtype=object)
    a, b = shapely.STRtree(polys).query(polys, predicate="intersects")
    a, b = a[a < b], b[a < b]
    t0 = time.process_time()
    shapely.intersection(polys[a], polys[b])
    overlay = time.process_time() - t0
    t0 = time.process_time()
    crossable(index, polys)
    took = time.process_time() - t0
    assert took < 0.6 * overlay, (took, overlay)



def test_a_start_on_a_shared_vertex_visits_both_places_and_the_other_clause_solves() -> None:
    """QA defect: b45's places share vertices; a start exactly on one lies in no interior, so
    the verifier counts both places as visited at time 0 but the solver counted neither. For
    `(or (not (VisitedPlace B)) (VisitedPlace C))` it planned the empty skeleton for the first
    clause, the verifier rejected it, and plan forbidding cannot forbid an empty plan: the solve
    said `infeasible` although visiting C is a plan."""
    scene = load_scene(REAL / "b45_mesh_places.json")
    a, b = scene.place_index["P754"].polygon, scene.place_index["P2410"].polygon
    corner = min(set(a.exterior.coords) & set(b.exterior.coords), key=lambda c: (c[0] - 2.13) ** 2 + (c[1] + 2.37) ** 2)
    robot = Robot(start=(corner[0], corner[1], 0.0), radius=0.2)
    problem = Problem(scene=scene, robot=robot, goal="(or (not (VisitedPlace P2410)) (VisitedPlace P1833))", name="corner")
    assert set(start_visits(scene, corner)) == {"P754", "P2410"}
    assert set(verify_plan(Plan(status="solved"), problem).visited) == {"P754", "P2410"}
    plan = solve(problem, SolveOptions(time_limit=30)).plan
    assert plan.status == "solved", plan.message
    verdict = verify_plan(plan, problem)
    assert verdict.valid and "P1833" in verdict.visited


@pytest.mark.parametrize(("encoding", "target"), [("relaxed", "p7538"), ("direct", "p7538"), ("relaxed", "p411")])
def test_an_object_in_no_place_can_still_be_picked(encoding: str, target: str) -> None:
    """QA defect: 22 of mp3d's 65 objects (a table beside the 3D places' disks) stand in no
    place, although the robot can reach them from free space; the compiler left them out of the
    hand, so every retrieval goal on them was `infeasible`. p411 is the place the task level
    stands O63 in; a goal to put it there must still make the robot move it."""
    scene = load_scene(REAL / "mp3d_x8F5xyUWy9e_places3d.json")
    assert scene.place_at(*scene.object_index["O63"].xy) is None
    robot = Robot(start=(-0.16265, 2.14693, 0.0), radius=0.3, reach=1.0)
    problem = Problem(scene=scene, robot=robot, goal=f"(ObjectAtPlace O63 {target})", domain="retrieval",
                      movable=("O63",), name="o63")
    plan = solve(problem, SolveOptions(encoding=encoding, time_limit=60)).plan
    assert plan.status == "solved", plan.message
    assert verify_plan(plan, problem).valid
    assert any(isinstance(m, PlaceObject) for m in plan.motion)


def _grid_free(scene: SceneGraph, robot: Robot, place: str, n: int = 12) -> bool:
    poly = scene.place_index[place].polygon
    x0, y0, x1, y1 = poly.bounds
    pts = [(x0 + (x1 - x0) * (i + 0.5) / n, y0 + (y1 - y0) * (j + 0.5) / n) for i in range(n) for j in range(n)]
    return any(poly.covers(Point(q)) and point_free(scene, robot, q, hazards={}) for q in pts)


def test_pose_sampling_skips_covered_places_and_finds_small_free_parts() -> None:
    """QA defect: the pose stream drew 40 n candidates over a place's bounding box, each tested
    against every nearby object, also for mp3d places that objects cover entirely; a direct
    refinement re-sampled such a place on every backtrack (16,000 tests, 24 s of a 30 s solve
    that then timed out). And a small free part in a crowded place (p7) was never hit."""
    scene = load_scene(REAL / "mp3d_x8F5xyUWy9e_places3d.json")
    robot = Robot(start=(-5.41215, -1.76401, 0.0), radius=0.3)
    t0 = time.process_time()
    assert sample_poses_in_place(scene, robot, "p83", Draw({}, random.Random(0), 12)) == []
    assert time.process_time() - t0 < 0.1
    assert not _grid_free(scene, robot, "p83")
    got = sample_poses_in_place(scene, robot, "p7", Draw({}, random.Random(0), 3))
    assert got and all(point_free(scene, robot, q, hazards={}) and scene.place_index["p7"].polygon.covers(Point(q)) for q in got)
    problem = Problem(scene=scene, robot=robot, domain="inspection", name="covered",
                      goal="(or (and (VisitedPlace p3902) (not (VisitedPlace p1653)) (VisitedPlace p8989)))")
    assert not _grid_free(scene, robot, "p8989")  # so the goal has no plan
    assert solve(problem, SolveOptions(encoding="direct", time_limit=30)).plan.status == "infeasible"


def test_placement_ground_is_the_union_of_the_places_under_the_outline() -> None:
    """QA defect: the placement stream built the union of the traversable places under the
    object's outline for every candidate spot; with the apartment's overlapping 3D-place disks
    that was 17 of a 30 s retrieval solve (then a timeout). One union per query must give the
    same verdict on every spot as the definition."""
    from sgplan.motion.streams import ground_for

    scene = load_scene(REAL / "uhumans_apartment_places3d.json")
    rng = random.Random(0)
    verdicts = []
    for place in ("p720", "p4701", "p531"):
        poly = scene.place_index[place].polygon
        ground = ground_for(scene, "O24", poly)
        x0, y0, x1, y1 = poly.bounds
        for _ in range(60):
            spot = (rng.uniform(x0, x1), rng.uniform(y0, y1))
            shape = scene.object("O24").outline_at(spot)
            under = shapely.union_all([p.polygon for p in scene.places_intersecting(shape) if p.traversable])
            verdicts.append(under.covers(shape))
            assert ground.covers(shape) == verdicts[-1]
    assert any(verdicts) and not all(verdicts)  # both outcomes were tried


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_a_goal_place_that_objects_cover_is_never_planned_for(encoding: str) -> None:
    """QA defect: apartment place p4751 lies under objects (no point of it is free), yet every
    skeleton visiting it was refined with 3, 6 and 12 samples per pose before the next was
    tried: (VisitedPlace p4751) alone took 10 s to be found infeasible relaxed and timed out
    direct (30 s). Such a goal place is now never visited by assumption, before planning."""
    scene = load_scene(REAL / "uhumans_apartment_places3d.json")
    robot = Robot(start=(-9.56027, -6.09770, 0.0), radius=0.3)
    assert not _grid_free(scene, robot, "p4751")
    covered = Problem(scene=scene, robot=robot, goal="(VisitedPlace p4751)", name="covered")
    plan = solve(covered, SolveOptions(encoding=encoding, time_limit=30)).plan
    assert plan.status == "infeasible" and plan.stats["planner_calls"] == 0, plan.message
    either = replace(covered, goal="(or (VisitedPlace p4751) (VisitedPlace p1559))")
    plan = solve(either, SolveOptions(encoding=encoding, time_limit=30)).plan
    assert plan.status == "solved" and plan.stats["skeletons_tried"] == 1, plan.message
    assert verify_plan(plan, either).valid
    # p4365 holds the start too (overlapping disks): nothing to plan
    done = replace(covered, goal="(or (VisitedPlace p4751) (VisitedPlace p4365))")
    plan = solve(done, SolveOptions(encoding=encoding, time_limit=30)).plan
    assert plan.status == "solved" and plan.motion == () and plan.stats["planner_calls"] == 0
    assert verify_plan(plan, done).valid


def test_a_put_pose_the_sampler_gave_up_on_is_no_proof_of_infeasibility() -> None:
    """QA defect: O195 fits into p7768 only at few spots (a spot region of 0.09 m^2 in a 1.9 m^2
    box, 1 draw in 20 of 80 tries finds one), so the put pose was declared dead after the largest
    sample count, and Fast Downward's proof on the task with that pose dead was reported as
    `infeasible`, although the session's base code solved it (a plan this verifier accepts). A
    task proved unsolvable only with such a pose dead is not infeasible: here, solved or timeout."""
    scene = load_scene(REAL / "mp3d_x8F5xyUWy9e_places3d.json")
    robot = Robot(start=(2.818626761146882, -3.104200089881063, 0.0), radius=0.3, reach=1.0)
    problem = Problem(scene=scene, robot=robot, goal="(ObjectAtPlace O195 p7768)", domain="retrieval",
                      movable=("O195", "O216"), name="mp3d-put")
    plan = solve(problem, SolveOptions(encoding="relaxed", time_limit=40, seed=209555340)).plan
    assert plan.status != "infeasible", plan.message
    assert plan.status == "timeout" or verify_plan(plan, problem).valid


@pytest.mark.slow
def test_a_failed_move_nobody_is_blamed_for_is_no_proof_of_infeasibility() -> None:
    """QA defect: on a kitti map with 13 barrels the direct encoding learnt `step 17 move q-p60
    q-p59: blocked` (no single barrel to blame) as a failed motion, Fast Downward then proved the
    task unsolvable and the answer was `infeasible`, although the plan shipped beside the problem
    (found by the session's base code) is valid. Such a move proves nothing: a plan or a timeout."""
    from sgplan.plan import load_plan
    from sgplan.problem import load_problem

    here = Path(__file__).parent / "data" / "regressions"
    problem = load_problem(here / "kitti-small-0001.problem.json")
    assert verify_plan(load_plan(here / "kitti-small-0001.valid.plan.json"), problem).valid  # a plan exists
    plan = solve(problem, SolveOptions(encoding="direct", time_limit=30, seed=23416802)).plan
    assert plan.status != "infeasible", plan.message
    assert plan.status == "timeout" or verify_plan(plan, problem).valid
