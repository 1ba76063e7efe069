"""Scale: long routes, big scenes and their loading stay linear, and their plans still verify."""

from __future__ import annotations

import random

import pytest

from sgplan.motion import MotionPlanner, sample_poses_in_place
from sgplan.motion import planner as planner_module
from sgplan.problem import Robot
from sgplan.scene.generators import generate
from test_motion import assert_valid

ROBOT = Robot(start=(1.0, 1.0, 0.0), radius=0.3, inspect_range=3.0, reach=1.0)


@pytest.fixture(scope="module")
def kitti():
    return generate("kitti", 0, 6)


def _far_pairs(scene, count, seed):
    rng = random.Random(seed)
    pts = []
    while len(pts) < 2 * count:
        p = rng.choice([p for p in scene.places if p.traversable])
        pts.extend(sample_poses_in_place(scene, ROBOT, p.id, hazards={}, rng=rng, n=1))
    return list(zip(pts[::2], pts[1::2]))


@pytest.mark.parametrize("window", [4, 16])
def test_routes_longer_than_a_window_are_valid_and_cross_the_same_places(kitti, window, monkeypatch) -> None:
    """The low level builds a long route's trajectory over corridors of a few pieces each; the
    result must satisfy the execution semantics (an independent check with exact disks) and
    follow the same place sequence as one corridor over the whole route."""
    barrels = {o.id: 1.0 for o in kitti.objects[:8]}
    long_routes = 0
    for a, b in _far_pairs(kitti, 6, seed=3):
        monkeypatch.setattr(planner_module, "WINDOW", window)
        res = MotionPlanner(kitti, ROBOT).plan(a, b, hazards=barrels)
        if not res.ok:
            continue
        assert_valid(kitti, ROBOT, res, a, b, hazards=barrels)
        monkeypatch.setattr(planner_module, "WINDOW", 10**9)
        whole = MotionPlanner(kitti, ROBOT).plan(a, b, hazards=barrels)
        assert whole.ok and whole.places == res.places
        long_routes += len(res.places) > window
    assert long_routes >= 3
