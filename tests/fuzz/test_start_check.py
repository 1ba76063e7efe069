"""The problem's start check and the motion level agree (issue 21): a start the check accepts is
one the motion level plans from, and a start it refuses is bad input naming what is in the way.

Starts are drawn around the edge of the alley's hazard disk (O0, 1.75 m) and of an object's
clearance (O1: its radius + the robot's), from a hair inside to 2 cm outside, in every direction
(the grown polygons reach farthest out at their vertices). An accepted start must have a short
plan out, checked independently with exact circles (not the planner's polygons).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from sgplan.errors import ProblemError
from sgplan.motion import MotionPlanner
from sgplan.problem import Problem, Robot
from sgplan.scene.load import load_scene

ROOT = Path(__file__).resolve().parents[2]
SCENE = load_scene(ROOT / "problems/scenes/alley.scene.json")
HAZARDS = {"O0": 1.75}
RADIUS = 0.3
EDGES = {"O0": HAZARDS["O0"], "O1": SCENE.object("O1").radius + RADIUS}  # object -> the boundary's radius


def _robot(xy: tuple[float, float]) -> Robot:
    return Robot(start=(xy[0], xy[1], 0.0), radius=RADIUS, inspect_range=3.0, reach=1.0)


def _exactly_valid(path: tuple[tuple[float, float], ...]) -> None:
    trav = SCENE.traversable_union
    for a, b in itertools.pairwise(path):
        seg = LineString([a, b]) if a != b else Point(a)
        assert trav.covers(seg), f"{a}->{b} leaves the traversable places"
        assert seg.distance(Point(SCENE.object("O0").xy)) >= HAZARDS["O0"], f"{a}->{b} enters O0's hazard"
        for o in SCENE.objects:
            assert seg.distance(Point(o.xy)) >= o.radius + RADIUS, f"{a}->{b} hits {o.id}"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(which=st.sampled_from(sorted(EDGES)), angle=st.floats(0.0, 2 * math.pi),
       offset=st.one_of(st.sampled_from([0.0, 1e-6, 2e-6, 3e-6]), st.floats(-1e-5, 2e-2)))
def test_an_accepted_start_can_be_left_and_a_refused_one_names_the_obstacle(which: str, angle: float, offset: float) -> None:
    cx, cy = SCENE.object(which).xy
    r = EDGES[which] + offset
    start = (cx + r * math.cos(angle), cy + r * math.sin(angle))
    goal = (cx + (r + 0.2) * math.cos(angle), cy + (r + 0.2) * math.sin(angle))  # 20 cm straight out
    planner = MotionPlanner(SCENE, _robot(start))
    assume(planner.free_at(goal, hazards=HAZARDS) and SCENE.place_at(*start) is not None)
    try:
        Problem(scene=SCENE, robot=_robot(start), goal="(VisitedPlace P36)", suspicious=HAZARDS)
    except ProblemError as e:
        event("refused")
        assert offset < 0.01, f"a start {offset} m beyond the boundary was refused: {e}"
        assert f"'{which}'" in str(e) or "outside every traversable place" in str(e), str(e)
        return
    event("accepted")
    assert offset > 0, "a start on or inside the boundary was accepted"
    res = planner.plan(start, goal, hazards=HAZARDS)
    assert res.ok, f"accepted start {start} ({offset} m beyond {which}'s boundary): {res.reason}"
    _exactly_valid(res.path)
