"""The replanning benchmark: each event generator does what its name says on real and generated
scenes (applied with the session's `apply_changes`), the map held back or grown along mp3d's real
trajectory, and a tiny `sgplan bench run replan` through the CLI whose rows the verifier backs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from sgplan.bench.replan_events import (GENERATORS, MAX_SHIFT_M, MAX_TURN_DEG, NOISE_M, Situation, door, drift, gone,
                                        moved, obstacle, suspicious)
from sgplan.bench.replan_world import (POSES_PER_EVENT, Reserve, episode_start, hop_path, reveal, subscene,
                                       trajectory)
from sgplan.problem import load_problem
from sgplan.scene.changes import apply_changes
from sgplan.scene.generators import generate
from sgplan.scene.load import load_scene
from sgplan.scene.model import SceneGraph

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / "tests" / "data" / "real"
MP3D = REAL / "mp3d_x8F5xyUWy9e_places3d.json"


@pytest.fixture(scope="module")
def office() -> SceneGraph:
    return generate("office", seed=0)


@pytest.fixture(scope="module")
def b45() -> SceneGraph:
    return load_scene(REAL / "b45_mesh_places.json")


def route_of(scene: SceneGraph, a: str, b: str) -> tuple[tuple[float, float], ...]:
    """A route through place centroids along a fewest-hops place path."""
    return tuple(scene.place_index[p].centroid for p in hop_path(scene, a, b))


def situation(scene: SceneGraph, a: str, b: str, **kw) -> Situation:  # type: ignore[no-untyped-def]
    route = route_of(scene, a, b)
    assert len(route) > 3
    return Situation(scene, route[0], 0.3, route, route, **kw)


def far_pair(scene: SceneGraph, seed: int) -> tuple[str, str]:
    ids = sorted(p.id for p in scene.places if p.traversable)
    rng = np.random.default_rng(seed)
    while True:
        a, b = (ids[i] for i in rng.choice(len(ids), 2, replace=False))
        if len(hop_path(scene, a, b)) > 6:
            return a, b


@given(seed=st.integers(0, 10_000))
def test_obstacle_lies_on_the_next_stretch_ahead_of_the_robot(office: SceneGraph, seed: int) -> None:
    sit = situation(office, *far_pair(office, seed))
    ev = obstacle(sit, np.random.default_rng(seed))
    assert ev is not None and ev.kind == "obstacle"
    new = apply_changes(office, dict(ev.changes))  # type: ignore[arg-type]
    (added,) = set(new.object_index) - set(office.object_index)
    o = new.object_index[added]
    assert LineString(sit.next_stretch).distance(Point(o.xy)) < o.radius + sit.radius  # it blocks the stretch
    assert math.dist(o.xy, sit.at) > o.radius + sit.radius  # not on the robot


@given(seed=st.integers(0, 10_000))
def test_suspicious_object_stands_beside_the_route_with_its_hazard_clear_of_it(b45: SceneGraph, seed: int) -> None:
    sit = situation(b45, *far_pair(b45, seed))
    ev = suspicious(sit, np.random.default_rng(seed))
    if ev is None:  # a narrow map may offer no spot beside this route
        return
    new = apply_changes(b45, dict(ev.changes))  # type: ignore[arg-type]
    ((oid, hazard),) = ev.suspicious.items()
    o = new.object_index[oid]
    gap = LineString(sit.route).distance(Point(o.xy))
    assert hazard + sit.radius < gap < hazard + sit.radius + 1.5  # beside the route, off it
    assert new.place_at(*o.xy) is not None


def test_door_closes_a_place_the_route_crosses(office: SceneGraph) -> None:
    for seed in range(20):
        a, b = far_pair(office, seed)
        sit = situation(office, a, b, keep=frozenset({a, b}))
        ev = door(sit, np.random.default_rng(seed))
        assert ev is not None
        new = apply_changes(office, dict(ev.changes))  # type: ignore[arg-type]
        (closed,) = [p for p in new.places if not p.traversable and office.place_index[p.id].traversable]
        assert closed.polygon.intersection(LineString(sit.route)).length > 0
        assert closed.id not in (a, b) and closed.polygon.distance(Point(sit.at)) > sit.radius
    doors = [office.place_index[p] for p in hop_path(office, *far_pair(office, 3))]
    if any(p.terrain == "door" for p in doors):  # a door on the way is the one that closes
        sit = situation(office, *far_pair(office, 3))
        ev = door(sit, np.random.default_rng(0))
        assert ev is not None and office.place_index[ev.note].terrain == "door"


def test_a_person_moves_the_object_the_robot_put_down_first(office: SceneGraph) -> None:
    a, b = far_pair(office, 1)
    o1, o2 = office.objects[0].id, office.objects[1].id
    sit = situation(office, a, b, movable=(o1, o2), placed=(o2,))
    for seed in range(10):
        ev = moved(sit, np.random.default_rng(seed))
        assert ev is not None and set(ev.moved) == {o2}
        new = apply_changes(office, dict(ev.changes))  # type: ignore[arg-type]
        d = math.dist(new.object_index[o2].xy, office.object_index[o2].xy)
        assert 0.6 <= d <= 2.5 and new.object_index[o2].xy == pytest.approx(ev.moved[o2])
        spot = new.place_at(*ev.moved[o2])
        assert spot is not None and spot.traversable and new.object_index[o2].place == spot.id
    keep = Situation(office, sit.at, 0.3, sit.next_stretch, sit.route, keep=frozenset({o2}), movable=(o1, o2), placed=(o2,))
    ev = moved(keep, np.random.default_rng(0))
    assert ev is not None and set(ev.moved) == {o1}  # an object the goal names stays put


def test_an_object_near_the_route_disappears(office: SceneGraph) -> None:
    sit = situation(office, *far_pair(office, 2))
    ev = gone(sit, np.random.default_rng(0))
    assert ev is not None
    new = apply_changes(office, dict(ev.changes))  # type: ignore[arg-type]
    assert set(office.object_index) - set(new.object_index) == set(ev.removed) and len(ev.removed) == 1
    assert office.object_index[ev.removed[0]].shape_at().distance(LineString(sit.route)) <= 5.0


@given(seed=st.integers(0, 10_000))
def test_drift_is_one_rigid_transform_plus_small_noise(b45: SceneGraph, seed: int) -> None:
    sit = situation(b45, *far_pair(b45, 0))
    ev = drift(sit, np.random.default_rng(seed))
    assert ev is not None and ev.scene is not None and ev.transform is not None
    t = ev.transform
    assert math.hypot(*t.shift) <= MAX_SHIFT_M + 1e-9 and abs(math.degrees(t.theta)) <= MAX_TURN_DEG + 1e-9
    for old, new in zip(b45.places, ev.scene.places):  # places: the rigid transform exactly
        assert new.centroid == pytest.approx(t.apply(old.centroid), abs=1e-6)
        assert new.polygon.area == pytest.approx(old.polygon.area, rel=1e-4)
    for old, new in zip(b45.objects, ev.scene.objects):
        assert math.dist(new.xy, t.apply(old.xy)) <= NOISE_M + 1e-9
    assert ev.scene.edges == b45.edges


def test_drift_keeps_a_tiled_map_in_one_piece(office: SceneGraph) -> None:
    """A rotation must not open slits between places that share a border (the office tiles its
    floor with rectangles): the traversable area stays one polygon."""
    import shapely

    sit = situation(office, *far_pair(office, 0))
    ev = drift(sit, np.random.default_rng(5))
    assert ev is not None and ev.scene is not None and abs(ev.transform.theta) > math.radians(0.5)  # type: ignore[union-attr]
    before = shapely.union_all([p.polygon for p in office.places if p.traversable])
    after = shapely.union_all([p.polygon for p in ev.scene.places if p.traversable])
    assert before.geom_type == after.geom_type == "Polygon"
    assert after.area == pytest.approx(before.area, rel=1e-5)


def test_new_places_open_a_shorter_way(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The city holds back a stretch of the fewest-hops path; revealing it shortens the way."""
    from sgplan.bench.maps import prepare

    base = load_problem(prepare("city", tmp_path_factory.mktemp("maps"), REAL))
    starts = [s for s in (episode_start("city", base, seed) for seed in range(8)) if s is not None and s.reserve.withheld]
    assert len(starts) >= 2  # most city episodes hold a stretch back
    start = starts[0]
    scene, full = start.problem.scene, start.reserve.full
    here = scene.place_at(*start.problem.robot.start_xy)
    targets = [a for a in start.problem.goal.replace("(", " ").replace(")", " ").split() if a.startswith("P")]
    made = reveal(start.reserve, scene)
    assert made is not None
    ev, after = made
    new = apply_changes(scene, dict(ev.changes))  # type: ignore[arg-type]
    assert set(new.place_index) == set(full.place_index) and after.next_places() == ()
    last = targets[-1]  # the stretch held back lies on the way to the goal's last place
    assert len(hop_path(new, here.id, last)) + 2 <= len(hop_path(scene, here.id, last))


def test_mp3d_grows_along_its_real_trajectory() -> None:
    poses = trajectory(MP3D)
    assert len(poses) == 1445
    full = load_scene(MP3D)
    res = Reserve(full, frozenset(), poses=poses, pose_index=0)
    scene = subscene(full, ())
    seen = 0
    for _ in range(3):
        made = reveal(res, scene)
        assert made is not None
        ev, res = made
        scene = apply_changes(scene, dict(ev.changes))  # type: ignore[arg-type]
        for p in scene.places:  # every known place is within sensor range of a pose so far
            assert min(math.dist(p.centroid, q) for q in poses[:res.pose_index]) <= 2.0 + 1e-9
        assert len(scene.places) > seen
        seen = len(scene.places)
    assert res.pose_index == 3 * POSES_PER_EVENT


def test_mp3d_episodes_start_on_the_trajectory(tmp_path: Path) -> None:
    """Every drawn mp3d episode starts near a pose of the trajectory, in the part already seen."""
    from sgplan.bench.maps import prepare

    poses = trajectory(MP3D)
    base = load_problem(prepare("mp3d", tmp_path, REAL))
    starts = [episode_start("mp3d", base, seed, poses) for seed in range(12)]
    assert sum(s is not None for s in starts) >= 11
    for s in starts:
        if s is not None:
            seen = poses[: s.reserve.pose_index]
            assert min(math.dist(s.problem.robot.start_xy, q) for q in seen) < 3.0
            assert s.reserve.known == frozenset(p.id for p in s.problem.scene.places) and len(s.reserve.known) < len(base.scene.places)


def test_every_generator_gives_nothing_without_a_route(office: SceneGraph) -> None:
    sit = Situation(office, office.places[0].centroid, 0.3, (), ())
    for kind in ("obstacle", "suspicious", "door"):
        assert GENERATORS[kind](sit, np.random.default_rng(0)) is None



# --- the suite through the CLI ---------------------------------------------------------------
def bench(*args: str) -> "subprocess.CompletedProcess[str]":
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "sgplan.cli", "bench", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=900)


def test_bench_run_replan_quick_writes_event_and_episode_rows_and_resumes(tmp_path: Path) -> None:
    import json
    import sqlite3

    db = tmp_path / "replan.sqlite"
    r = bench("run", "replan", "--quick", "--db", str(db), "--episodes", "3", "--maps", "office,b45")
    assert r.returncode == 0, r.stderr
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    rows = [dict(x) for x in con.execute("SELECT * FROM trials WHERE suite = 'replan'")]
    episodes = [x for x in rows if x["setting"] == "episode"]
    events = [x for x in rows if x["setting"] != "episode"]
    assert sorted((e["map"], e["seed"]) for e in episodes) == [(m, s) for m in ("b45", "office") for s in range(3)]
    assert events, "no event in six episodes"
    for e in episodes:
        m = json.loads(e["metrics"] or "{}")
        if e["status"] in ("goal-met", "goal-missed", "stopped"):
            assert m["invalid_steps"] == 0 and m["invalid_plans"] == 0, e["message"]
            assert m["events"] == sum(1 for x in events if (x["map"], x["seed"]) == (e["map"], e["seed"]))
            if m["fresh_solved_every_event"]:
                assert e["status"] == "goal-met", e["message"]
    for x in events:
        m = json.loads(x["metrics"])
        assert x["setting"] in ("obstacle", "suspicious", "door", "moved", "drift", "gone", "new-places")
        assert m["repair_s"] > 0 and m["fresh_s"] > 0 and m["repair_status"] == x["status"]
        assert (m["repair_status"] == "solved") == m["repair_valid"] and (m["fresh_status"] == "solved") == m["fresh_valid"]
        if m["repair_status"] == "solved":
            assert (m["kept"] or 0) + (m["refined"] or 0) <= m["remaining_actions"]
    again = bench("run", "replan", "--quick", "--db", str(db), "--episodes", "3", "--maps", "office,b45")
    assert again.returncode == 0 and "0 batches" in again.stderr, again.stderr
    assert con.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == len(rows)
    rep = bench("report", "--db", str(db), "--plots", str(tmp_path / "fig"), "--format", "markdown")
    assert rep.returncode == 0, rep.stderr
    assert "### replan: episodes" in rep.stdout and "### replan: events" in rep.stdout
    assert "replan: goal met in" in rep.stdout
    assert (tmp_path / "fig" / "replan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_run_replan_rejects_an_unknown_map_and_a_cluster(tmp_path: Path) -> None:
    r = bench("run", "replan", "--db", str(tmp_path / "x.sqlite"), "--maps", "office,atlantis")
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith("sgplan: error: --maps: unknown map 'atlantis'")
    r = bench("run", "replan", "--db", str(tmp_path / "x.sqlite"), "--scheduler", "tcp://127.0.0.1:1")
    assert r.returncode == 2 and "runs on this machine only" in r.stderr.strip().splitlines()[-1]


def test_report_counts_kept_plans_stability_and_lost_repairs() -> None:
    """The acceptance lines from rows as the runner writes them (two events, one episode)."""
    from sgplan.bench.replan_report import acceptance, event_table, split

    def event(kind: str, rep: str, fresh: str, kept: int, refined: int, remaining: int, rs: float, fs: float) -> dict:
        m = {"repair_s": rs, "fresh_s": fs, "repair_status": rep, "fresh_status": fresh, "kept": kept, "refined": refined,
             "replanned": False, "remaining_actions": remaining, "update_s": 0.01, "fresh_calls": 1}
        return {"suite": "replan", "map": "city", "setting": kind, "status": rep, "planner_calls": 0, "metrics": m}

    rows = [event("gone", "solved", "solved", 3, 0, 3, 0.010, 0.200), event("drift", "solved", "solved", 1, 2, 4, 0.050, 0.300),
            event("door", "infeasible", "solved", 0, 0, 2, 0.400, 0.100),
            {"suite": "replan", "map": "city", "setting": "episode", "status": "goal-met",
             "metrics": {"events": 3, "steps": 5, "invalid_steps": 0, "invalid_plans": 0, "fresh_solved_every_event": True}}]
    events, episodes = split(rows)
    lines = acceptance(events, episodes)
    assert "goal met in 1 of the 1 episodes" in lines[1]
    assert "repair not solved where the fresh solve solved: 1 of 3 events" in lines[2]
    assert "median repair 50.0 ms against fresh 200.0 ms" in lines[3] and "ratio 0.250" in lines[3]
    assert "city: repair that keeps the plan (no planner call), median 10.0 ms over 1 events" in lines[4]
    assert lines[-1].endswith("kept or refined 75.0% over 1 events")  # drift: 3 of 4 remaining actions
    (gone,) = [t for t in event_table(events) if t["event"] == "gone"]
    assert gone["kept_plan"] == 1 and gone["repair/fresh"] == pytest.approx(0.05)
