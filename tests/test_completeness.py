"""A move the motion level gives up on really has no trajectory (issue 8).

Checked independently of the planner's piece graph: free space is built here with shapely from
the place polygons, the obstacle shapes and the forbidden places, and start and goal are
connected exactly when one connected polygon of it holds both.
"""

from __future__ import annotations

import random

import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry.base import BaseGeometry

from sgplan.motion import Draw, MotionPlanner, sample_poses_in_place
from sgplan.motion.low import LowLevel
from sgplan.space import FORBIDDEN_PAD, hazard_obstacles, scene_obstacles
from sgplan.problem import Problem, Robot
from sgplan.scene.generators import generate
from sgplan.scene.model import SceneGraph
from sgplan.solve import SolveOptions, solve
from scenes import grid_scene

XY = tuple[float, float]
CERTAIN = ("blocked", "no place path")


def free_space(scene: SceneGraph, robot: Robot, places: set[str], hazards: dict[str, float], forbidden: frozenset[str]) -> BaseGeometry:
    region = shapely.union_all([p.polygon for p in scene.places if p.traversable and p.id in places])
    cut = [scene.place(f).polygon.buffer(FORBIDDEN_PAD) for f in forbidden]
    cut += [o.polygon for o in scene_obstacles(scene, robot) + hazard_obstacles(scene, hazards)]
    return region.difference(shapely.union_all(cut)) if cut else region


def connected(free: BaseGeometry, a: XY, b: XY) -> bool:
    for g in getattr(free, "geoms", [free]):
        if shapely.intersects_xy(g, *a):
            return bool(shapely.intersects_xy(g, *b))
    return False


@st.composite
def moves(draw):  # type: ignore[no-untyped-def]
    kind = draw(st.sampled_from(["grid", "alley"]))
    scene = generate(kind, draw(st.integers(0, 20)), draw(st.integers(2, 5)) if kind == "grid" else None)
    robot = Robot(start=(0.0, 0.0, 0.0), radius=draw(st.floats(0.2, 1.3 if kind == "alley" else 0.9)))
    objs = [o.id for o in scene.objects]
    hazards = {o: draw(st.floats(1.0, 4.0)) for o in draw(st.lists(st.sampled_from(objs), max_size=3, unique=True))}
    ids = [p.id for p in scene.places]
    forbidden = frozenset(draw(st.lists(st.sampled_from(ids), max_size=6, unique=True)))
    rng = random.Random(draw(st.integers(0, 10**6)))
    ends = []
    for _ in range(2):
        pid = draw(st.sampled_from(ids))
        ends.append(sample_poses_in_place(scene, robot, pid, Draw(hazards, rng, 1, forbidden)))
    return scene, robot, hazards, forbidden, ends


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(moves())
def test_a_failed_move_has_no_trajectory_along_what_it_tried_nor_anywhere(case) -> None:  # type: ignore[no-untyped-def]
    scene, robot, hazards, forbidden, ends = case
    if not all(ends):
        return  # a place without a free pose: nothing to plan
    (a,), (b,) = ends
    res = MotionPlanner(scene, robot, ompl_time=0.3).plan(a, b, hazards=hazards, forbidden=forbidden)
    everywhere = connected(free_space(scene, robot, {p.id for p in scene.places}, hazards, forbidden), a, b)
    if res.ok:
        assert everywhere
        return
    if res.reason in CERTAIN:
        assert not everywhere, f"{res.reason}, yet free space connects {a} and {b}"
        assert res.tried or res.reason == "no place path"
        for seq in res.tried:
            assert not connected(free_space(scene, robot, set(seq), hazards, forbidden), a, b), seq


def test_an_alley_closed_by_a_plain_object_is_closed_for_both_encodings() -> None:
    # A 1.25 m robot cannot pass the barrel in the 2 m alley (no hazard: only the footprint).
    # The place graph connects the yards, so neither encoding is stopped before planning.
    for seed in (0, 1):
        scene = generate("alley", seed)
        robot = Robot(start=(1.5, 3.0, 0.0), radius=1.25)
        rng = random.Random(seed)
        far, goal_xy = next(
            (p, poses[0])
            for p in sorted(scene.places, key=lambda p: -p.centroid[0])
            if (poses := sample_poses_in_place(scene, robot, p.id, Draw({}, rng, 1)))
        )
        res = MotionPlanner(scene, robot).plan(robot.start_xy, goal_xy)
        assert not res.ok and res.reason == "blocked" and res.tried
        for seq in res.tried:
            assert not connected(free_space(scene, robot, set(seq), {}, frozenset()), robot.start_xy, goal_xy)
        problem = Problem(scene=scene, robot=robot, goal=f"(VisitedPlace {far.id})")
        for encoding in ("relaxed", "direct"):
            plan = solve(problem, SolveOptions(encoding=encoding, time_limit=60)).plan
            assert plan.status == "infeasible", (encoding, plan.message)
            assert plan.stats["planner_calls"] >= 1


def test_a_piece_the_low_level_cannot_cross_is_excluded_and_the_search_repeats(monkeypatch) -> None:
    # The box in cell P1_0 leaves the cell open above it, but every straight line between the
    # waypoints hits it: only OMPL gets past, and with no time it cannot. (The funnel's fast path
    # passes above it, so it is turned off here: this is the corridor windows' failure.)
    robot = Robot(start=(1.0, 1.0, 0.0), radius=0.3)
    a, b = (1.0, 1.0), (29.0, 1.0)
    one_row = grid_scene(3, 1, objects={"B": (15.0, 3.0, 2.5)})
    fast = MotionPlanner(one_row, robot, ompl_time=1e-9).plan(a, b)
    assert fast.ok and not fast.used_ompl and fast.places == ("P0_0", "P1_0", "P2_0")
    monkeypatch.setattr(LowLevel, "_fast", lambda self, q, chain: None)
    res = MotionPlanner(one_row, robot, ompl_time=1e-9).plan(a, b)
    assert not res.ok and res.reason == "low-level planner failed"  # uncertain: no claim of "blocked"
    assert res.tried == (("P0_0", "P1_0", "P2_0"),)
    two_rows = grid_scene(3, 2, objects={"B": (15.0, 3.0, 2.5)})
    res = MotionPlanner(two_rows, robot, ompl_time=1e-9).plan(a, b)
    assert res.ok and "P1_0" not in res.places and res.tried == (("P0_0", "P1_0", "P2_0"),)
    assert MotionPlanner(two_rows, robot).plan(a, b).places == ("P0_0", "P1_0", "P2_0")  # with time, OMPL passes
