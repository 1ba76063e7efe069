"""The verifier's bulk paths against independent oracles.

1. The free-space check agrees with a per-segment shapely oracle on random paths: segments that
   cross several places are decided in bulk (numpy clipping against convex places, coverage
   unions where the places tile); the oracle measures each segment outside the overlay union of
   every traversable place, one segment at a time.
2. Whole verdicts (validity, the violation's text and step, the places visited in order, ...)
   agree with the verifier's GEOS decisions alone (every motion step below `FEW_PAIRS`: GEOS on
   every segment-place pair, as the verifier was before the numpy clipping), on real plans (city, kitti, office, a Hydra scene),
   on mutants of them (paths moved onto place borders, by fractions of the tolerance, reversed,
   cut, with vertices far outside) and on random paths over scenes of split, overlapping,
   slanted and non-convex places, at tolerances from 0 to the largest allowed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import random
from collections.abc import Iterator
from unittest import mock

import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

import sgplan.verify as new
import sgplan.verify.geometry as bulk_geometry
from sgplan.errors import SgplanError
from sgplan.plan import MAX_TOLERANCE, FollowPath, Plan
from sgplan.problem import Problem, Robot
from sgplan.scene.native import scene_from_dict
from scenes import rect

TOL = 1e-6
TOLERANCES = (0.0, 1e-9, 1e-6, 1e-3, MAX_TOLERANCE)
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
        places += _cell(f"P{k}", what, x, y)
    return scene_from_dict({"format": "sgplan-scene/1", "name": "bulk", "places": places, "edges": []})


def _cell(pid: str, what: str, x: float, y: float) -> list[dict]:
    """The places of one 2 m cell at (x, y) of the given kind."""
    whole = {"id": pid, "polygon": rect(x, y, x + 2, y + 2), "traversable": what != "wall"}
    if what == "split":
        return [{"id": f"{pid}a", "polygon": rect(x, y, x + 2, y + 1)}, {"id": f"{pid}b", "polygon": rect(x, y + 1, x + 2, y + 2)}]
    if what == "over":  # a smaller place overlapping the whole cell
        return [whole, {"id": f"{pid}o", "polygon": rect(x + 0.5, y + 0.5, x + 1.5, y + 1.5)}]
    if what == "tri":  # two triangles: a slanted shared edge
        return [{"id": f"{pid}a", "polygon": [[x, y], [x + 2, y], [x + 2, y + 2]]},
                {"id": f"{pid}b", "polygon": [[x, y], [x + 2, y + 2], [x, y + 2]]}]
    if what == "ell":  # a non-convex L and the square it leaves
        return [{"id": f"{pid}a", "polygon": [[x, y], [x + 2, y], [x + 2, y + 1], [x + 1, y + 1], [x + 1, y + 2], [x, y + 2]]},
                {"id": f"{pid}b", "polygon": rect(x + 1, y + 1, x + 2, y + 2)}]
    if what == "diamond":  # a square turned 45 degrees, leaving the corners out
        return [{"id": pid, "polygon": [[x + 1, y], [x + 2, y + 1], [x + 1, y + 2], [x, y + 1]]}]
    return [] if what == "hole" else [whole]


def _first_outside(scene, path) -> int | None:
    free = shapely.union_all([p.polygon for p in scene.places if p.traversable])
    for k, (a, b) in enumerate(zip(path, path[1:])):
        seg = LineString([a, b]) if a != b else Point(a)
        if (seg.difference(free).length if a != b else seg.distance(free)) > TOL:
            return k
    return None


@contextlib.contextmanager
def _clipping_everywhere() -> Iterator[None]:
    """Small motion steps go to GEOS directly; these tests want the clipping on them too."""
    with mock.patch.object(bulk_geometry, "FEW_PAIRS", 0):
        yield


def _geos_verdict(plan: Plan, prob: Problem, tol: float) -> dict:
    """The oracle: every motion step decided by GEOS alone, no pair clipped."""
    with mock.patch.object(bulk_geometry, "FEW_PAIRS", math.inf):
        return new.verify_plan(plan, prob, tolerance=tol).to_dict()


def _same_verdicts(plan: Plan, prob: Problem, tol: float) -> None:
    want = _geos_verdict(plan, prob, tol)
    assert new.verify_plan(plan, prob, tolerance=tol).to_dict() == want
    with _clipping_everywhere():
        assert new.verify_plan(plan, prob, tolerance=tol).to_dict() == want


def _start_in(scene, path):
    start = next((p for p in scene.places if p.traversable), None)
    if start is not None and not start.polygon.contains(Point(path[0])):
        path = [tuple(start.polygon.centroid.coords[0]), *path]
    return start, path


@settings(max_examples=80, deadline=None)
@given(kinds, st.lists(points, min_size=2, max_size=6))
def test_bulk_free_space_check_matches_the_per_segment_oracle(kind: list[str], path: list[tuple[float, float]]) -> None:
    scene = _scene(kind)
    start, path = _start_in(scene, path)
    if start is None:
        return
    prob = Problem(scene=scene, robot=Robot(start=(*path[0], 0.0), radius=0.0, inspect_range=1.0),
                   goal=f"(VisitedPlace {start.id})")
    plan = Plan(status="solved", actions=(), motion=(FollowPath(tuple(path)),))
    bad = _first_outside(scene, path)
    for check in (contextlib.nullcontext, _clipping_everywhere):
        with check():
            v = new.verify_plan(plan, prob, tolerance=TOL)
        if bad is None:
            assert v.valid, v.violation
        else:
            assert not v.valid and f"segment {bad} " in (v.violation or ""), (bad, v.violation)


# Vertices on the cells' lines (every 1 m), or off them by a few tolerances, or anywhere.
_offsets = st.sampled_from([0.0, 0.0, 0.5, 0.99, 1.0, 1.01, 1.5, 2.0, 3.0, -0.5, -1.0, -1.01, -2.0])
_mixed = st.sampled_from(["cell", "split", "hole", "wall", "over", "tri", "ell", "diamond"])


@settings(max_examples=150, deadline=None)
@given(st.lists(_mixed, min_size=18, max_size=18), st.sampled_from(TOLERANCES), st.data())
def test_random_paths_get_the_geos_verdicts(kind: list[str], tol: float, data) -> None:
    """On grids of whole, split, overlapping, slanted, non-convex and missing places, with
    vertices on the places' lines or a few tolerances (or other small steps) off them."""
    scene = _scene(kind)
    step = data.draw(st.sampled_from([tol, 1e-6, 1e-9]))
    coord = st.builds(lambda i, k, frac: i + (k * step if frac is None else frac), st.integers(-1, 13), _offsets,
                      st.one_of(st.none(), st.none(), st.floats(0.001, 0.999)))
    start, path = _start_in(scene, data.draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=8)))
    assume(start is not None)
    try:
        prob = Problem(scene=scene, robot=Robot(start=(*path[0], 0.0), radius=0.0, inspect_range=1.0),
                       goal=f"(VisitedPlace {start.id})")
    except SgplanError:
        return
    _same_verdicts(Plan(status="solved", actions=(), motion=(FollowPath(tuple(path)),)), prob, tol)


# --- real plans -------------------------------------------------------------------------------

def _goals(scene, n: int, seed: int, start=None) -> list[dict]:
    rng = random.Random(seed)
    ids = sorted(p.id for p in scene.places if p.traversable)
    lines = []
    for k in range(n):
        a, b = rng.sample(ids, 2)
        line = {"id": f"g{k}", "goal": f"(and (VisitedPlace {a}) (VisitedPlace {b}))"}
        lines.append(line if start is None else {**line, "start": list(start)})
    return lines


def _kitti_problem() -> Problem:
    from sgplan.scene.generators import generate

    scene = generate("kitti", seed=2, size=14)
    meta = dict(scene.metadata)
    x, y = (float(v) for v in meta["start_point"].split(","))
    hz = float(meta["hazard_radius"])
    return Problem(scene=scene, robot=Robot(start=(x, y, 0.0), radius=0.3, inspect_range=3.0, reach=1.0),
                   goal="(VisitedPlace P0)", suspicious={o: hz for o in meta["suspicious"].split()})


def _hydra_problem() -> Problem:
    import math
    from pathlib import Path

    from sgplan.scene.load import load_scene

    scene = load_scene(Path(__file__).parent / "data" / "real" / "uhumans_apartment_places3d.json")
    start = next(p for p in scene.places if p.traversable and scene.place_at(*p.centroid) is p
                 and all(math.dist(o.xy, p.centroid) > o.radius + 0.5 for o in scene.objects))
    return Problem(scene=scene, robot=Robot(start=(*start.centroid, 0.0), radius=0.3), goal=f"(VisitedPlace {start.id})")


@pytest.fixture(scope="module")
def real_plans() -> list[tuple[Problem, Plan]]:
    """Plans the solver made (and verified) on real scenes: long kitti routes, city roads,
    office corridors, a perception scene's overlapping disks."""
    from pathlib import Path

    from sgplan.problem import load_problem
    from sgplan.solve import SolveOptions
    from sgplan.solve.batch import solve_many

    root = Path(__file__).resolve().parents[1] / "problems"
    made = [(_kitti_problem(), 4, 1), (load_problem(root / "city.problem.json"), 3, 2),
            (load_problem(root / "office.problem.json"), 2, 3), (_hydra_problem(), 2, 4)]
    cases = []
    for problem, n, seed in made:
        for item in solve_many(problem, _goals(problem.scene, n, seed), SolveOptions(time_limit=60)):
            if item.plan is not None and item.plan.status == "solved" and item.plan.motion:
                cases.append((item.problem, item.plan))
    assert len(cases) >= 6
    return cases


def test_real_plans_get_the_geos_verdicts(real_plans) -> None:
    from sgplan.motion import SceneContext

    for prob, plan in real_plans:
        assert new.verify_plan(plan, prob).valid
        context = SceneContext(prob.scene, prob.robot)  # as the solver verifies: the index kept
        for tol in (TOL, 0.0, 1e-3):
            want = _geos_verdict(plan, prob, tol)
            assert new.verify_plan(plan, prob, tolerance=tol, context=context).to_dict() == want
            with _clipping_everywhere():
                assert new.verify_plan(plan, prob, tolerance=tol).to_dict() == want


def _mutant(path: list[tuple[float, float]], kind: str, rng: random.Random, tol: float) -> list[tuple[float, float]]:
    """A path changed the way a planner's bugs (or a user's edits) would change it."""
    p = list(path)
    step = max(tol, 1e-7)
    if kind == "shift":  # the whole path moved by a few tolerances: borders crossed or touched
        dx, dy = (rng.choice([0, 0.5, 1, 1.01, 1.5, 2, -0.5, -1, -2]) * step for _ in range(2))
        return [(x + dx, y + dy) for x, y in p]
    if kind == "snap":  # vertices on the grid: paths along borders and through corners
        g = rng.choice([0.5, 1.0, 2.0])
        return p[:1] + [(round(x / g) * g, round(y / g) * g) for x, y in p[1:]]
    if kind == "border":  # some vertices on a line of the grid, or a few tolerances off it
        k = rng.choice([0, 0.5, 0.99, 1, 1.01, 2, -1, -0.5])
        return p[:1] + [(round(x) + k * step if rng.random() < 0.5 else x, round(y) + k * step if rng.random() < 0.5 else y)
                        for x, y in p[1:]]
    if kind == "jitter":
        s = rng.choice([1e-9, 1e-7, 1e-6, 1e-5, 1e-3, 0.1])
        return p[:1] + [(x + rng.gauss(0, s), y + rng.gauss(0, s)) for x, y in p[1:]]
    if kind == "far":  # one vertex off the road
        i = rng.randrange(1, len(p)) if len(p) > 1 else 0
        p[i] = (p[i][0] + rng.uniform(-6, 6), p[i][1] + rng.uniform(-6, 6))
        return p
    if kind == "reverse":
        return p[:1] + p[::-1]
    if kind == "repeat":  # a vertex twice: a segment of no length
        i = rng.randrange(len(p))
        return p[: i + 1] + p[i:]
    return p[: max(1, rng.randrange(len(p) + 1))]  # cut


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_mutants_of_real_plans_get_the_geos_verdicts(real_plans, data) -> None:
    prob, plan = data.draw(st.sampled_from(real_plans))
    tol = data.draw(st.sampled_from(TOLERANCES))
    kind = data.draw(st.sampled_from(["shift", "snap", "border", "jitter", "far", "reverse", "repeat", "cut"]))
    rng = random.Random(data.draw(st.integers(0, 2**31)))
    k = next(i for i, m in enumerate(plan.motion) if isinstance(m, FollowPath))
    path = _mutant(list(plan.motion[k].path), kind, rng, tol)
    motion = plan.motion[:k] + (FollowPath(tuple(path)),) + plan.motion[k + 1:]
    try:
        moved = dataclasses.replace(prob, robot=dataclasses.replace(prob.robot, start=(*path[0], 0.0))) if k == 0 else prob
    except SgplanError:
        return  # a start outside free space is bad input, not a plan to verify
    _same_verdicts(dataclasses.replace(plan, motion=motion), moved, tol)
