"""Scale: long routes, big scenes and their loading stay linear, and their plans still verify."""

from __future__ import annotations

import math
import random

import pytest

from sgplan.motion import Draw, MotionPlanner, sample_poses_in_place
from sgplan.motion import low as low_module
from sgplan.motion.low import LowLevel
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
        pts.extend(sample_poses_in_place(scene, ROBOT, p.id, Draw({}, rng, 1)))
    return list(zip(pts[::2], pts[1::2]))


@pytest.mark.parametrize("window", [4, 16])
def test_routes_longer_than_a_window_are_valid_and_cross_the_same_places(kitti, window, monkeypatch) -> None:
    """The low level builds a long route's trajectory over corridors of a few pieces each; the
    result must satisfy the execution semantics (an independent check with exact disks) and
    follow the same place sequence as one corridor over the whole route."""
    monkeypatch.setattr(LowLevel, "_fast", lambda self, q, chain: None)  # the windows alone
    barrels = {o.id: 1.0 for o in kitti.objects[:8]}
    long_routes = 0
    for a, b in _far_pairs(kitti, 6, seed=3):
        monkeypatch.setattr(low_module, "WINDOW", window)
        res = MotionPlanner(kitti, ROBOT).plan(a, b, hazards=barrels)
        if not res.ok:
            continue
        assert_valid(kitti, ROBOT, res, a, b, hazards=barrels)
        monkeypatch.setattr(low_module, "WINDOW", 10**9)
        whole = MotionPlanner(kitti, ROBOT).plan(a, b, hazards=barrels)
        assert whole.ok and whole.places == res.places
        long_routes += len(res.places) > window
    assert long_routes >= 3


def _length(path) -> float:
    return sum(math.dist(p, q) for p, q in zip(path, path[1:]))


def test_the_funnel_path_is_valid_and_no_longer_than_the_windows_one(kitti, monkeypatch) -> None:
    """The old code's results as the oracle: on kitti's long routes (poles by the kerbs, barrels'
    hazard disks) the funnel's path verifies (exact disks), crosses the same places, comes from
    the fast path, and is never longer than the corridor windows' path."""
    barrels = {o.id: 1.0 for o in kitti.objects[:8]}
    fast_calls = []
    real = LowLevel._fast
    monkeypatch.setattr(LowLevel, "_fast", lambda self, q, chain: fast_calls.append(real(self, q, chain)) or fast_calls[-1])
    for a, b in _far_pairs(kitti, 6, seed=3):
        res = MotionPlanner(kitti, ROBOT).plan(a, b, hazards=barrels)
        if not res.ok:
            continue
        assert_valid(kitti, ROBOT, res, a, b, hazards=barrels)
        assert fast_calls[-1] is not None and not res.used_ompl
        with monkeypatch.context() as m:
            m.setattr(LowLevel, "_fast", lambda self, q, chain: None)
            old = MotionPlanner(kitti, ROBOT).plan(a, b, hazards=barrels)
        assert old.ok and old.places == res.places
        assert _length(res.path) <= _length(old.path) + 1e-9


# --- loading -------------------------------------------------------------------------------

import copy  # noqa: E402

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from sgplan.errors import InputError, SceneError  # noqa: E402
from sgplan.io import _finite_float, _no_constant, _short_int, parse_json  # noqa: E402
from sgplan.scene import native  # noqa: E402

_coord = st.one_of(st.floats(-20, 20, allow_nan=False), st.integers(-20, 20), st.sampled_from([True, None, "1", 1e8, 1e300, 10**40]))
_vertex = st.one_of(st.lists(_coord, min_size=2, max_size=2), st.lists(_coord, min_size=1, max_size=3), st.just("x"))
_place = st.fixed_dictionaries({"id": st.text("ab", min_size=1, max_size=3), "polygon": st.lists(_vertex, min_size=2, max_size=5)})


def _outcome(read):
    try:
        return [(p.id, p.polygon.wkb) for p in read()]
    except (SceneError, TypeError, ValueError, KeyError) as e:
        return (type(e).__name__, str(e))


@settings(max_examples=300, deadline=None)
@given(st.lists(_place, max_size=4))
def test_vectorised_place_reading_equals_the_vertex_by_vertex_one(items) -> None:
    """The one-call polygon building must give the same polygons, or the same error, as
    reading each vertex with its checks (whose messages users see)."""
    one_by_one = _outcome(lambda: [native._place(p) for p in items])
    assert _outcome(lambda: native._places(items)) == one_by_one
    assert _outcome(lambda: native._places(copy.deepcopy(items), consume=True)) == one_by_one


_number = st.one_of(st.floats(allow_nan=False, allow_infinity=False).map(repr), st.integers().map(str),
                    st.sampled_from(["1e309", "-1E+400", "1e-999", "2.5e99", "1" * 31, "1" * 30, "12e0300", "NaN", "\"e000\""]))


@settings(max_examples=300, deadline=None)
@given(st.lists(_number, max_size=6))
def test_json_numbers_parse_as_with_the_range_hooks(numbers) -> None:
    text = "[" + ", ".join(numbers) + "]"

    def careful():
        try:
            import json

            return json.loads(text, parse_float=_finite_float, parse_int=_short_int, parse_constant=_no_constant)
        except ValueError as e:
            return f"x: malformed JSON: {e}"

    try:
        got = parse_json(text, "x")
    except InputError as e:
        got = str(e)
    assert got == careful()


# --- the scale-xl suite --------------------------------------------------------------------


def test_scale_xl_quick_solves_cold_and_warm_with_valid_plans_and_draws_its_figure(tmp_path) -> None:
    """`sgplan bench run scale-xl --quick` as users run it: each goal solved in a fresh process
    cold and warm, every plan valid on its map's full scene, the log-log figure written."""
    import dataclasses
    import json
    import sqlite3
    import subprocess
    import sys
    from pathlib import Path

    from sgplan.plan import plan_from_dict
    from sgplan.problem import load_problem
    from sgplan.verify import verify_plan

    root = Path(__file__).resolve().parents[1]
    db = tmp_path / "b.sqlite"
    for args in (("run", "scale-xl", "--quick", "--db", str(db), "--workers", "2"), ("report", "--db", str(db), "--plots", str(tmp_path))):
        r = subprocess.run([sys.executable, "-m", "sgplan.cli", "bench", *args], capture_output=True, text=True, cwd=root, timeout=300)
        assert r.returncode == 0, r.stderr
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    rows = [dict(x) for x in con.execute("SELECT * FROM trials WHERE suite = 'scale-xl'")]
    assert {(r["map"], r["setting"]) for r in rows} == {(m, s) for m in ("kitti10", "kitti25", "apartment") for s in ("cold", "warm")}
    for r in rows:
        assert r["status"] == "solved", r["message"]
        assert json.loads(r["metrics"])["places"] > 100
        params = json.loads(r["params"])
        prob = load_problem(tmp_path / "b-maps" / f"{r['map']}.problem.json")
        prob = dataclasses.replace(prob, robot=dataclasses.replace(prob.robot, start=(*params["start"], 0.0)), goal=r["goal"], suspicious={})
        assert verify_plan(plan_from_dict(json.loads(r["plan"])), prob).valid
    assert (tmp_path / "scale_xl.png").stat().st_size > 10_000
