"""The low level's and the verifier's bulk geometry agree with plain shapely, one shape at a time.

The fast paths (coverage unions of tiling places, vectorised border points) are checked against
the overlay union and the scalar border point on random tilings, tilings whose shared edges do
not match vertex for vertex, and overlapping places."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from sgplan.space import union_of_places
from sgplan.motion.trajectory import PlaceUnions, border_point, border_points

# A row of cells of random widths (a tiling), some split in two across (their long edge then
# meets one neighbour's edge at a vertex that neighbour lacks: not a valid coverage), some
# replaced by a disk overlapping its neighbours.
cells = st.lists(st.tuples(st.integers(1, 4), st.sampled_from(["cell", "split", "disk"])), min_size=1, max_size=12)


def _places(spec: list[tuple[int, str]]) -> list:
    out, x = [], 0.0
    for width, kind in spec:
        if kind == "cell":
            out.append(box(x, 0, x + width, 2))
        elif kind == "split":
            out += [box(x, 0, x + width, 1), box(x, 1, x + width, 2)]
        else:
            out.append(shapely.Point(x + width / 2, 1).buffer(width / 2 + 0.5))
        x += width
    return out


@settings(max_examples=200, deadline=None)
@given(cells)
def test_union_of_places_is_the_overlay_union(spec: list[tuple[int, str]]) -> None:
    polys = np.array(_places(spec), dtype=object)
    want = shapely.union_all(polys)
    unions = PlaceUnions()  # a planner's: after one refusal it goes straight to the overlay
    for got in (union_of_places(polys), unions(polys), unions(polys[::-1])):
        assert got.is_valid
        assert got.symmetric_difference(want).area <= 1e-9 * want.area


@settings(max_examples=100, deadline=None)
@given(cells, st.lists(st.booleans(), min_size=12, max_size=12))
def test_border_points_are_the_scalar_border_points(spec: list[tuple[int, str]], cut: list[bool]) -> None:
    polys = _places(spec)
    borders = [a.intersection(b) for a, b in zip(polys, polys[1:])]
    free = box(-1, 0.5, 100, 2)  # where a border is "cut", only this part of it is free
    frees = [free if cut[k % len(cut)] else None for k in range(len(borders))]
    assert border_points(borders, frees) == [border_point(b, f) for b, f in zip(borders, frees)]


@pytest.mark.parametrize("problem", ["city", "office", "b45", "alley"])
def test_scene_obstacles_are_each_objects_obstacle_built_one_at_a_time(problem) -> None:
    """The oracle is the scalar construction: `object_obstacle` per object (footprints from
    `footprint_at`, one Polygon each) and the mesh's pieces; the bulk one must equal it."""
    from pathlib import Path

    from sgplan.space import mesh_obstacles, object_obstacle, scene_obstacles
    from sgplan.problem import load_problem

    prob = load_problem(Path(__file__).resolve().parents[1] / "problems" / f"{problem}.problem.json")
    for robot in (prob.robot, replace(prob.robot, height=0.05)):
        one_by_one = [ob for o in prob.scene.objects if (ob := object_obstacle(o, robot)) is not None]
        got = scene_obstacles(prob.scene, robot)
        assert got == one_by_one + mesh_obstacles(prob.scene, robot)
        assert all(a.footprint is None or a.footprint.wkb == b.footprint.wkb for a, b in zip(got, one_by_one))
