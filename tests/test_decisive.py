"""When no plan exists the solver says so fast and says why: classes learnt from each failure,
no all-objects fallback, and an explanation on every plan that is not solved. Real Fast Downward,
real scenes (tests/data/real), plans checked by the verifier."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
import scenes

from sgplan.bench.realcases import (
    clear_start,
    retrieval_cases,
    retrieval_problem,
    standing_objects,
)
from sgplan.load import load_any
from sgplan.motion import Draw, SceneContext
from sgplan.problem import Problem, Robot
from sgplan.solve import SolveOptions, solve
from sgplan.task import TaskPlanner
from sgplan.verify import verify_plan
from shapely.geometry import Point

REAL = Path(__file__).resolve().parent / "data" / "real"
SCENES = {"b45": "b45_mesh_places.json", "mp3d": "mp3d_x8F5xyUWy9e_places3d.json", "apartment": "uhumans_apartment_places3d.json"}


def _scene(name: str):  # type: ignore[no-untyped-def]
    return load_any(REAL / SCENES[name])[0]


def test_an_unreachable_object_is_infeasible_fast_with_a_blocked_move_and_no_object_added() -> None:
    # The case: every standing object movable; O252 stands where the start's free space
    # does not reach. The old solver put all 41 movable objects into the task and timed out.
    scene = _scene("mp3d")
    xy = clear_start(scene, Robot(start=(0.0, 0.0, 0.0), radius=0.2), random.Random(0))
    p = Problem(scene=scene, robot=Robot(start=(xy[0], xy[1], 0.0), radius=0.2), goal="(ObjectAtPlace O252 p8899)",
                domain="retrieval", movable=standing_objects(scene))
    plan = solve(p, SolveOptions(time_limit=30)).plan
    assert plan.status == "infeasible"
    assert plan.stats["time_total"] < 20 and plan.stats["objects_added"] == []
    kinds = {r.kind: r for r in plan.explanation}
    assert "unsolvable_task" in kinds and "blocked" in kinds
    assert kinds["blocked"].source == p.start_place.id and kinds["blocked"].target == scene.place_at(*scene.object("O252").xy).id
    # independent check: with every object out of the way, no place path joins the two places
    assert kinds["blocked"].target not in scene.reachable(p.start_place.id)


def test_a_hazard_that_closes_a_road_blocks_every_pose_pair_it_separates_at_once() -> None:
    # C0 C1 C2 C3 in a row, the barrel's hazard closes C1: one failure teaches that the barrel
    # blocks every move from the start side to C2 and to C3 (learning one pair at a time took
    # 7 skeletons here).
    scene = scenes.grid_scene(4, 1, cell=2.0, pid=lambda i, j: f"C{i}_{j}", objects={"Barrel": (3.0, 1.0, 0.2)})
    p = Problem(scene=scene, robot=Robot(start=(1.0, 1.0, 0.0)), goal="(and (VisitedPlace C2_0) (VisitedPlace C3_0))",
                suspicious={"Barrel": 1.5})
    plan = solve(p, SolveOptions(time_limit=60)).plan
    assert plan.status == "solved" and verify_plan(plan, p).valid
    assert plan.stats["facts_learnt"]["blocks"] >= 4  # start -> C2, C3 and back, at least
    assert plan.stats["skeletons_tried"] <= 4


def test_a_put_pose_that_a_fixed_object_fills_is_dead_for_every_move_into_it() -> None:
    # C0 C1 C2 in a row; the fixed pillar leaves no spot in C2 for the box (1.3 m + 0.2 m from
    # its centre reaches every corner of the 2 m cell): one failure, then the proof.
    scene = scenes.grid_scene(3, 1, cell=2.0, pid=lambda i, j: f"C{i}_{j}", objects={"Box": (1.0, 1.5, 0.2), "Pillar": (5.0, 1.0, 1.3)})
    p = Problem(scene=scene, robot=Robot(start=(1.0, 0.6, 0.0), radius=0.2), goal="(ObjectAtPlace Box C2_0)",
                domain="retrieval", movable=("Box",))
    plan = solve(p, SolveOptions(time_limit=60)).plan
    assert plan.status == "infeasible" and plan.stats["skeletons_tried"] == 1
    no_pose = [r for r in plan.explanation if r.kind == "no_pose"]
    assert [(r.place, r.object, r.objects) for r in no_pose] == [("C2_0", "Box", ("Pillar",))]
    assert plan.stats["facts_learnt"] == {"no_pose": 1}


def _decided(name: str, n: int, direct_limit: float = 0.0) -> None:
    scene = _scene(name)
    cases = retrieval_cases(scene, n, 0)
    context = SceneContext(scene, retrieval_problem(scene, cases[0]).robot)
    statuses = []
    with TaskPlanner() as planner:
        for case in cases:
            p = retrieval_problem(scene, case)
            plan = solve(p, SolveOptions(time_limit=30), task_planner=planner, context=context).plan
            statuses.append(plan.status)
            if plan.status == "solved":
                v = verify_plan(plan, p)
                assert v.valid, f"{p.name}: {v.violation}"
            else:
                assert plan.explanation, p.name
            if plan.status == "infeasible" and direct_limit:
                direct = solve(p, SolveOptions(encoding="direct", time_limit=direct_limit, planner_time_limit=direct_limit),
                               task_planner=planner, context=context).plan
                assert direct.status != "solved", f"{p.name}: infeasible, but the direct encoding solved it"
    undecided = sum(s not in ("solved", "infeasible") for s in statuses)
    assert undecided <= len(statuses) // 30, statuses  # at least 29 of 30 (97% of the three scenes' 90)


@pytest.mark.parametrize("name", ["b45", "mp3d", "apartment"])
def test_sampled_real_retrieval_goals_are_decided_explained_and_valid(name: str) -> None:
    _decided(name, 3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["b45", "mp3d", "apartment"])
def test_thirty_real_retrieval_goals_are_decided_and_no_infeasible_one_has_a_direct_plan(name: str) -> None:
    _decided(name, 30, direct_limit=120.0)


def test_a_pose_without_candidates_for_a_reason_the_geometry_does_not_show_is_retried_not_learnt() -> None:
    # The target place is forbidden to this skeleton: its stream gives nothing, but nothing covers
    # it, so the failure is uncertain (more samples, another skeleton) and no class is learnt.
    from sgplan.compile import compile_problem
    from sgplan.motion import MotionPlanner
    from sgplan.solve.refine import RefineOptions, refine
    from sgplan.task import GroundAction

    scene = scenes.grid_scene(2, 1, cell=2.0, pid=lambda i, j: f"C{i}_{j}")
    p = Problem(scene=scene, robot=Robot(start=(1.0, 1.0, 0.0)), goal="(VisitedPlace C1_0)")
    task = compile_problem(p, "relaxed")
    skeleton = (GroundAction("moveRelaxed", ("q0", task.pose_of_place("C1_0"), task.symbols.name("place", "C1_0"))),)
    out = refine(skeleton, task, p, MotionPlanner(scene, p.robot), frozenset({"C1_0"}), RefineOptions())
    assert out.motion is None and out.uncertain and "no free pose" in out.reason
    assert not out.no_pose and not out.dead_poses


def _row(name: str, rooms: dict[str, tuple[float, float, float, float]], objects: list) -> object:
    """Rectangular places (x0, y0, x1, y1), each joined to the next one."""
    from sgplan.scene.native import scene_from_dict

    places = [{"id": pid, "polygon": scenes.rect(*box)} for pid, box in rooms.items()]
    edges = [[a, b] for a, b in zip(list(rooms), list(rooms)[1:])]
    return scene_from_dict({"format": "sgplan-scene/1", "name": name, "places": places, "edges": edges, "objects": objects})


def _nook(objects: list) -> object:
    """West, a 6 m room, with a 1 m dead-end Nook off its east wall."""
    return _row("nook", {"West": (0, 0, 6, 6), "Nook": (6, 2.5, 7, 3.5)}, objects)


def test_a_plank_longer_than_the_nook_has_no_spot_there_and_that_is_a_proof() -> None:
    # The plank's inscribed disk (0.2 m) fits the nook, but its 2.6 m length sticks out of it
    # wherever its centre is: the region of its boundary points is empty, so the put pose is dead
    # at the first failure (the disk alone left a 'maybe' the sampler spent every retry on, then
    # a guess that proved nothing: a timeout).
    plank = {"id": "Plank", "position": [2.0, 3.0, 0.0], "radius": 0.2, "footprint": scenes.rect(1.8, 1.7, 2.2, 4.3)}
    p = Problem(scene=_nook([plank]), robot=Robot(start=(4.0, 4.0, 0.0), radius=0.2), goal="(ObjectAtPlace Plank Nook)",
                domain="retrieval", movable=("Plank",))
    plan = solve(p, SolveOptions(time_limit=30)).plan
    assert plan.status == "infeasible" and plan.stats["skeletons_tried"] == 1
    (why,) = [r for r in plan.explanation if r.kind == "no_pose"]
    assert (why.place, why.object) == ("Nook", "Plank") and "fixed obstacles" in why.message
    # a square of the plank's width fits, so the region test is what decides
    from sgplan.motion.streams import put_region_of

    square = {"id": "Plank", "position": [2.0, 3.0, 0.0], "radius": 0.2, "footprint": scenes.rect(1.8, 2.8, 2.2, 3.2)}
    region = lambda scene: put_region_of(scene, p.robot, "Plank", "Nook", hazards={}, held=frozenset({"Plank"}), placed={})  # noqa: E731
    assert not region(_nook([square])).region.is_empty and region(p.scene).spots.is_empty


def test_pose_streams_leave_out_objects_no_longer_where_the_scene_has_them() -> None:
    # A box fills the nook: no place pose there, and no inspection pose beside a barrel inside it,
    # until the robot holds the box, and none again where the box is put back.
    from sgplan.motion import inspection_poses, sample_poses_in_place

    box = {"id": "Box", "position": [6.5, 3.0, 0.0], "radius": 0.5, "footprint": scenes.rect(6, 2.5, 7, 3.5)}
    scene, robot = _nook([box, {"id": "Barrel", "position": [6.9, 3.0, 0.0], "radius": 0.05}]), Robot(start=(4.0, 4.0, 0.0), radius=0.2)
    got = lambda **kw: sample_poses_in_place(scene, robot, "Nook", Draw({}, random.Random(0), 3), **kw)  # noqa: E731
    assert got() == [] and got(placed={"Box": (6.5, 3.0)}) == []
    assert got(held=frozenset({"Box"})) and all(scene.place("Nook").polygon.covers(Point(xy)) for xy in got(held=frozenset({"Box"})))
    inspect = lambda **kw: inspection_poses(scene, robot, "Barrel", 0.1, Draw({}, random.Random(0), 8), from_xy=(4.0, 4.0), **kw)  # noqa: E731
    near = [xy for xy in inspect(held=frozenset({"Box"})) if xy[0] > 6.0]
    assert near and not [xy for xy in inspect() if xy[0] > 6.0]


def _alley_closed_twice(movable: bool) -> Problem:
    """West - a 1.2 m alley - East. A box fills the alley at x = 8, the hazard disk of a barrel at
    x = 10.5 fills it again: each closes the way alone, so neither is what opens it alone."""
    objects = [{"id": "Box", "position": [8.0, 3.0, 0.0], "radius": 0.3, "footprint": scenes.rect(7.7, 2.4, 8.3, 3.6)},
               {"id": "Barrel", "position": [10.5, 3.0, 0.0], "radius": 0.1}]
    scene = _row("alley2", {"West": (0, 0, 6, 6), "Alley": (6, 2.4, 12, 3.6), "East": (12, 0, 18, 6)}, objects)
    return Problem(scene=scene, robot=Robot(start=(3.0, 3.0, 0.0), radius=0.2), goal="(VisitedPlace East)", domain="retrieval",
                   movable=("Box",) if movable else (), suspicious={"Barrel": 1.0} if movable else {})


def test_a_way_that_a_box_and_a_barrel_close_together_brings_both_into_the_task() -> None:
    # Neither object alone opens the way, so neither was blamed: the move failed with nothing to
    # blame, proved nothing, and the solver timed out. Planned with every movable object moved and
    # every suspicious one inspected, the trajectory passes both: both join, with Blocks facts.
    p = _alley_closed_twice(movable=True)
    plan = solve(p, SolveOptions(time_limit=30)).plan
    assert plan.status == "solved" and verify_plan(plan, p).valid
    assert sorted(plan.stats["objects_added"]) == ["Barrel", "Box"] and plan.stats["facts_learnt"]["blocks"] > 0
    steps = {type(m).__name__ for m in plan.motion}
    assert {"Pick", "InspectObject"} <= steps  # the box is picked up (carried on, or put aside), the barrel inspected


def test_the_same_way_closed_by_objects_that_cannot_be_moved_or_inspected_is_infeasible_and_says_where() -> None:
    p = _alley_closed_twice(movable=False)
    plan = solve(p, SolveOptions(time_limit=30)).plan
    assert plan.status == "infeasible" and plan.stats["objects_added"] == []
    kinds = {r.kind: r for r in plan.explanation}
    assert "unsolvable_task" in kinds and (kinds["blocked"].source, kinds["blocked"].target) == ("West", "East")


def test_a_box_set_aside_where_the_goal_object_must_go_is_learnt_as_a_guess_from_the_clash() -> None:
    # West - a 0.3 m neck - a 1.2 m bay that only the 1 m crate fits, centred. The skeleton sets
    # the box aside in the bay, then carries the crate there. The spots of both are chosen
    # together at the box's put (the crate's first): the box finds no room left, so the clash is
    # learnt there, before any drive into the bay (39 motion calls once, then 21 by backjumping):
    # the box's put pose in the bay is dead for the next tasks, as a guess (`sampled`: planned
    # again with it should it prove the task unsolvable), and the reason says why.
    from sgplan.compile import compile_problem
    from sgplan.motion import MotionPlanner
    from sgplan.solve.learn import no_pose_reasons
    from sgplan.solve.refine import RefineOptions, refine
    from sgplan.task import GroundAction

    objects = [{"id": "Crate", "position": [10.0, 1.0, 0.0], "radius": 0.5, "footprint": scenes.rect(9.5, 0.5, 10.5, 1.5)},
               {"id": "Box", "position": [13.1, 3.0, 0.0], "radius": 0.2}]
    scene = _row("bay", {"West": (0, 0, 12, 6), "Neck": (12, 2.85, 12.5, 3.15), "Bay": (12.5, 2.4, 13.7, 3.6)}, objects)
    p = Problem(scene=scene, robot=Robot(start=(10.0, 4.0, 0.0), radius=0.2), goal="(ObjectAtPlace Crate Bay)",
                domain="retrieval", movable=("Crate", "Box"))
    task = compile_problem(p, "relaxed", objects="all")
    pose = lambda kind, obj, place=None: next(n for n, s in task.poses.items() if (s.kind, s.object, s.place) == (kind, obj, place))  # noqa: E731
    box, crate, bay, west = (task.symbols.name(k, i) for k, i in (("object", "Box"), ("object", "Crate"), ("place", "Bay"), ("place", "West")))
    gb, pb, gc, pc = pose("grasp", "Box"), pose("put", "Box", "Bay"), pose("grasp", "Crate"), pose("put", "Crate", "Bay")
    skeleton = (GroundAction("moveRelaxedToGrasp", ("q0", gb, box)), GroundAction("pick", (box, gb, bay)),
                GroundAction("moveRelaxedToPlace", (gb, pb, box, bay)), GroundAction("putDown", (box, pb, bay)),
                GroundAction("moveRelaxedToGrasp", (pb, gc, crate)), GroundAction("pick", (crate, gc, west)),
                GroundAction("moveRelaxedToPlace", (gc, pc, crate, bay)), GroundAction("putDown", (crate, pc, bay)))
    out = refine(skeleton, task, p, MotionPlanner(scene, p.robot), frozenset(), RefineOptions())
    assert out.motion is None and out.crowded and "do not all fit in Bay" in out.reason
    (name, cover), = out.no_pose
    assert name == pb and cover.dead and cover.sampled and cover.objects == ("Box",)
    assert out.motion_calls == 1  # the drive to the box's grasp pose only
    (why,) = no_pose_reasons(p, task, dict(out.no_pose))
    assert (why.place, why.object, why.proved) == ("Bay", "Box", False)
    assert "Box, Crate do not all fit in Bay: it would take the room Crate needs" in why.message


@pytest.mark.parametrize("index", [17, 21, 22])
def test_apartment_retrieval_goals_that_timed_out_are_solved(index: int) -> None:
    # 17: a visit to a place the held box had covered (the place-pose stream saw the box where it
    # had stood); 22: a put region the inscribed disk fitted and the outline did not, its blockers
    # beside the place (both timed out at 30 s at the session's start); 21: the goal object put
    # down over the start, which the skeleton drives back to: what is guessed dead there is the
    # move back, not the goal's put (guessing the put dead looped until the limit).
    scene = _scene("apartment")
    p = retrieval_problem(scene, retrieval_cases(scene, index + 1, 0)[index])
    plan = solve(p, SolveOptions(time_limit=30)).plan
    assert plan.status == "solved", (plan.message, plan.stats["failures"])
    assert verify_plan(plan, p).valid
