"""The verifier's bulk free-space check agrees with a per-segment shapely oracle on random paths.

Segments that cross several places are decided by one union-and-covers call for all of them
(coverage unions where the places tile); the oracle measures each segment outside the overlay
union of every traversable place, one segment at a time."""

from __future__ import annotations

import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from sgplan.plan import FollowPath, Plan
from sgplan.problem import Problem, Robot
from sgplan.scene.native import scene_from_dict
from sgplan.verify import verify_plan
from scenes import rect

TOL = 1e-6
# Per cell of a 6 x 3 grid of 2 m cells: whole, split in two halves (their vertices then sit in
# the middle of the neighbours' edges: no coverage), a hole (no place), or not traversable.
kinds = st.lists(st.sampled_from(["cell", "cell", "split", "hole", "wall"]), min_size=18, max_size=18)
# Vertices 5 mm off every cell's lines: a vertex on a boundary (or a hair outside one) is a
# matter of the tolerance policy, not of how segments are cut.
coordinate = st.integers(-100, 1300).map(lambda v: v / 100 + 0.005)
points = st.tuples(coordinate, coordinate.filter(lambda v: v < 7))


def _scene(kind: list[str]):
    places = []
    for k, what in enumerate(kind):
        x, y = 2.0 * (k % 6), 2.0 * (k // 6)
        if what == "split":
            places += [{"id": f"P{k}a", "polygon": rect(x, y, x + 2, y + 1)}, {"id": f"P{k}b", "polygon": rect(x, y + 1, x + 2, y + 2)}]
        elif what != "hole":
            places.append({"id": f"P{k}", "polygon": rect(x, y, x + 2, y + 2), "traversable": what != "wall"})
    return scene_from_dict({"format": "sgplan-scene/1", "name": "bulk", "places": places, "edges": []})


def _first_outside(scene, path) -> int | None:
    free = shapely.union_all([p.polygon for p in scene.places if p.traversable])
    for k, (a, b) in enumerate(zip(path, path[1:])):
        seg = LineString([a, b]) if a != b else Point(a)
        if (seg.difference(free).length if a != b else seg.distance(free)) > TOL:
            return k
    return None


@settings(max_examples=80, deadline=None)
@given(kinds, st.lists(points, min_size=2, max_size=6))
def test_bulk_free_space_check_matches_the_per_segment_oracle(kind: list[str], path: list[tuple[float, float]]) -> None:
    scene = _scene(kind)
    start = next((p for p in scene.places if p.traversable), None)
    if start is None or not start.polygon.contains(Point(path[0])):
        path = [tuple(start.polygon.centroid.coords[0]), *path] if start is not None else path
    if start is None:
        return
    prob = Problem(scene=scene, robot=Robot(start=(*path[0], 0.0), radius=0.0, inspect_range=1.0),
                   goal=f"(VisitedPlace {start.id})")
    v = verify_plan(Plan(status="solved", actions=(), motion=(FollowPath(tuple(path)),)), prob, tolerance=TOL)
    bad = _first_outside(scene, path)
    if bad is None:
        assert v.valid, v.violation
    else:
        assert not v.valid and f"segment {bad} " in (v.violation or ""), (bad, v.violation)
