"""Map generators: determinism, scene invariants, and the obstruction the alley and city lanes
are built for. Real shapely geometry and networkx graphs throughout."""

from __future__ import annotations

import json
import re
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import shapely
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from sgplan.cli import cli
from sgplan.problem import load_problem
from sgplan.scene.generators import generate
from sgplan.scene.load import load_scene
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import scene_to_dict

ROBOT_RADIUS = 0.3
PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SMALL = [("alley", None), ("grid", 10), ("grid", 3), ("office", None)]


@pytest.fixture(scope="module")
def city() -> SceneGraph:
    return generate("city", seed=0)


def _bytes(scene: SceneGraph) -> bytes:
    return json.dumps(scene_to_dict(scene), separators=(",", ":")).encode()


def free_space(scene: SceneGraph, hazards: dict[str, float] | None = None, places=None):  # type: ignore[no-untyped-def]
    """The execution semantics' free space: traversable polygons minus inflated objects and hazards."""
    polys = [p.polygon for p in (places if places is not None else scene.places) if p.traversable]
    free = shapely.union_all(polys)
    disks = [Point(o.xy).buffer(o.radius + ROBOT_RADIUS, 32) for o in scene.objects]
    disks += [Point(scene.object(o).xy).buffer(r, 64) for o, r in (hazards or {}).items()]
    return free.difference(shapely.union_all(disks)) if disks else free


def component_of(free, xy):  # type: ignore[no-untyped-def]
    parts = list(getattr(free, "geoms", [free]))
    hit = [g for g in parts if g.intersects(Point(xy))]
    assert len(hit) == 1, f"point {xy} is not in free space"
    return hit[0]


def check_invariants(scene: SceneGraph) -> None:
    places = scene.places
    polys = np.array([p.polygon for p in places])
    assert all(shapely.is_valid(polys))
    # one connected place graph
    assert nx.is_connected(scene.graph)
    # no two places overlap in area
    tree = shapely.STRtree(polys)
    i, j = tree.query(polys, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    areas = shapely.area(shapely.intersection(polys[i], polys[j]))
    assert float(areas.max(initial=0.0)) < 1e-9
    # edges exactly between places whose borders share a segment of positive length
    shared = shapely.length(shapely.intersection(shapely.boundary(polys[i]), shapely.boundary(polys[j])))
    touching = {(places[a].id, places[b].id) for a, b, s in zip(i, j, shared) if s > 1e-9}
    edges = {tuple(sorted(e, key=lambda pid: int(pid[1:]))) for e in scene.edges}
    touching = {tuple(sorted(e, key=lambda pid: int(pid[1:]))) for e in touching}
    assert edges == touching
    # objects inside the traversable place they name, ids unique
    ids = [o.id for o in scene.objects]
    assert len(set(ids)) == len(ids)
    for o in scene.objects:
        place = scene.place(o.place)
        assert place.traversable and place.polygon.contains(Point(o.xy)), o


@pytest.mark.parametrize("kind,size", SMALL)
def test_small_kinds_are_deterministic_by_seed(kind: str, size: int | None) -> None:
    a, b = generate(kind, seed=5, size=size), generate(kind, seed=5, size=size)
    assert _bytes(a) == _bytes(b)
    if kind != "grid":  # the grid's layout is fixed; only its objects move with the seed
        assert _bytes(a) != _bytes(generate(kind, seed=6, size=size))
    else:
        assert [o.position for o in a.objects] != [o.position for o in generate(kind, seed=6, size=size).objects]


def test_cli_writes_identical_bytes_for_the_same_seed(tmp_path: Path) -> None:
    runner = CliRunner()
    outs = []
    for name in ("a.json", "b.json"):
        r = runner.invoke(cli, ["generate", "office", "--seed", "11", "-o", str(tmp_path / name)])
        assert r.exit_code == 0, r.output
        outs.append((tmp_path / name).read_bytes())
    assert outs[0] == outs[1]
    assert load_scene(tmp_path / "a.json").counts()["places"] == len(generate("office", 11).places)


def test_an_office_with_no_room_for_its_objects_is_a_scene_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The generator's failure is reported as the lattice generators' are: a SceneError, exit 2
    with one line, and no file."""
    from sgplan.scene.generators import office

    monkeypatch.setattr(office, "N_OBJECTS", 10_000)  # more than the rooms hold
    r = CliRunner().invoke(cli, ["generate", "office", "-o", str(tmp_path / "o.json")])
    assert r.exit_code == 2, r.output
    assert r.output.strip().splitlines() == ["sgplan: error: office generator could not place its objects"]
    assert not (tmp_path / "o.json").exists()


def test_city_is_deterministic_and_matches_the_shipped_scene(city: SceneGraph) -> None:
    data = _bytes(city)
    assert data == _bytes(generate("city", seed=0))
    shipped = (PROBLEMS / "scenes" / "city.scene.json").read_bytes()
    assert shipped == data + b"\n"


@pytest.mark.parametrize("kind,size,name", [("alley", None, "alley"), ("grid", 10, "grid10"), ("office", None, "office")])
def test_shipped_scenes_are_the_generator_output(kind: str, size: int | None, name: str) -> None:
    assert (PROBLEMS / "scenes" / f"{name}.scene.json").read_bytes() == _bytes(generate(kind, 0, size)) + b"\n"


@pytest.mark.parametrize("kind,size", SMALL)
def test_small_kind_invariants(kind: str, size: int | None) -> None:
    scene = generate(kind, seed=2, size=size)
    check_invariants(scene)
    # objects leave room to pass: free space without hazards is one piece
    assert free_space(scene).geom_type == "Polygon"


def test_counts_are_in_range() -> None:
    alley = generate("alley", 1)
    assert 10 <= len(alley.places) <= 40
    grid = generate("grid", 1, size=7)
    assert len(grid.places) == 49 and len(grid.edges) == 2 * 7 * 6 and len(grid.objects) >= 1
    assert len(generate("grid", 1).places) == 100
    office = generate("office", 1)
    assert 530 <= len(office.places) <= 590 and len(office.objects) == 28
    assert sum(p.terrain == "door" for p in office.places) >= 20
    # every door is narrow (1 m) and joins exactly a room and a corridor
    for d in (p for p in office.places if p.terrain == "door"):
        x0, y0, x1, y1 = d.polygon.bounds
        assert min(x1 - x0, y1 - y0) <= 0.5 + 1e-9 and max(x1 - x0, y1 - y0) <= 1.0 + 1e-9
        assert len(office.neighbors(d.id)) >= 2


def test_city_counts_and_invariants(city: SceneGraph) -> None:
    assert 17_000 <= len(city.places) <= 18_500
    assert 1_250 <= len(city.objects) <= 1_400
    assert {p.terrain for p in city.places} == {"road", "sidewalk"}
    assert all(p.traversable for p in city.places)
    check_invariants(city)
    assert free_space(city).geom_type == "Polygon"


@pytest.mark.parametrize("seed", [1, 2])
def test_city_counts_hold_for_other_seeds(seed: int) -> None:
    scene = generate("city", seed=seed)
    assert 17_000 <= len(scene.places) <= 18_500 and 1_250 <= len(scene.objects) <= 1_400
    assert scene.components() == 1
    if seed == 1:  # the seed the acceptance names: every invariant, and the same bytes again
        check_invariants(scene)
        assert _bytes(scene) == _bytes(generate("city", seed=1))


def test_alley_hazard_closes_the_only_road() -> None:
    for seed in range(4):
        scene = generate("alley", seed)
        meta = dict(scene.metadata)
        west = tuple(float(v) for v in meta["west_point"].split(","))
        east = tuple(float(v) for v in meta["east_point"].split(","))
        blocker = meta["blocker"]
        # the alley is the only road: removing its places disconnects the yards
        g = nx.Graph(scene.graph)
        g.remove_nodes_from([p.id for p in scene.places if scene.region_index[p.region].label == "alley"])
        assert not nx.has_path(g, meta["west_place"], meta["east_place"])
        # plain footprints leave the alley passable ...
        open_ = free_space(scene)
        assert component_of(open_, west).intersects(Point(east))
        # ... the suspicious barrel's hazard disk closes it
        closed = free_space(scene, {blocker: float(meta["hazard_radius"])})
        assert not component_of(closed, west).intersects(Point(east))
        # and the barrel is inspectable from the start side (hazard below the 3 m inspect range)
        assert component_of(closed, west).distance(Point(scene.object(blocker).xy)) <= 3.0


def test_city_lane_hazards_close_their_lanes(city: SceneGraph) -> None:
    meta = dict(city.metadata)
    hz = float(meta["lane_hazard_radius"])
    lanes = [e.split(":") for e in meta["narrow_lanes"].split()]
    assert len(lanes) >= 10
    for oid, rid in lanes:
        lane = [p for p in city.places if p.region == rid]
        ends = sorted(lane, key=lambda p: p.centroid)
        a, b = ends[0].centroid, ends[-1].centroid
        obj = city.object(oid)
        assert obj.place in {p.id for p in lane}
        walk = shapely.union_all([p.polygon for p in lane]).difference(Point(obj.xy).buffer(obj.radius + ROBOT_RADIUS, 32))
        assert component_of(walk, a).intersects(Point(b)), f"lane {rid} blocked by a plain footprint"
        closed = walk.difference(Point(obj.xy).buffer(hz, 64))
        assert not component_of(closed, a).intersects(Point(b)), f"lane {rid} not closed by {oid}'s hazard"


def _goal_ids(goal: str) -> tuple[list[str], list[str]]:
    return re.findall(r"\(VisitedPlace (\S+?)\)", goal), re.findall(r"\(Safe (\S+?)\)", goal)


@pytest.mark.parametrize("name", ["alley", "grid10", "office", "city"])
def test_shipped_problems_load_and_name_existing_ids(name: str) -> None:
    prob = load_problem(PROBLEMS / f"{name}.problem.json")
    places, safes = _goal_ids(prob.goal)
    assert places
    for p in places:
        prob.scene.place(p)
    for o in safes:
        assert o in prob.suspicious
    assert all(h < prob.robot.inspect_range for h in prob.suspicious.values())
    assert prob.robot.radius == ROBOT_RADIUS and prob.robot.inspect_range == 3.0
    # the start is not inside any object footprint
    assert not prob.scene.objects_intersecting(Point(prob.robot.start_xy), ROBOT_RADIUS)


def test_shipped_problem_goals_fit_their_purpose() -> None:
    alley = load_problem(PROBLEMS / "alley.problem.json")
    places, _ = _goal_ids(alley.goal)
    blocker = dict(alley.scene.metadata)["blocker"]
    assert blocker in alley.suspicious and blocker not in alley.goal
    target = alley.scene.place(places[0]).polygon
    assert not component_of(free_space(alley.scene, dict(alley.suspicious)), alley.robot.start_xy).intersects(target)

    grid = load_problem(PROBLEMS / "grid10.problem.json")
    m = re.fullmatch(r"\(and \(VisitedPlace (\S+)\) \(not \(VisitedPlace (\S+)\)\)\)", grid.goal)
    assert m
    avoid = m.group(2)
    assert avoid not in set(nx.articulation_points(grid.scene.graph)) and avoid != grid.start_place.id

    office = load_problem(PROBLEMS / "office.problem.json")
    places, safes = _goal_ids(office.goal)
    assert len(safes) >= 1 and len(office.suspicious) >= 3
    # sufficient for feasibility: with every hazard present, the goal place is reachable and each
    # goal object is within inspect range of the reachable free space
    reach = component_of(free_space(office.scene, dict(office.suspicious)), office.robot.start_xy)
    assert reach.intersects(office.scene.place(places[0]).polygon)
    for o in safes:
        assert reach.distance(Point(office.scene.object(o).xy)) < office.robot.inspect_range


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 9), seed=st.integers(0, 2**32 - 1))
def test_grid_shape_for_any_size_and_seed(n: int, seed: int) -> None:
    scene = generate("grid", seed=seed, size=n)
    assert len(scene.places) == n * n and len(scene.edges) == 2 * n * (n - 1)
    assert scene.components() == 1
    for p in scene.places:
        x0, y0, x1, y1 = p.polygon.bounds
        assert (x1 - x0, y1 - y0) == (2.0, 2.0)
    for o in scene.objects:
        assert scene.place(o.place).polygon.contains(Point(o.xy))


def test_cli_rejects_bad_options(tmp_path: Path) -> None:
    runner = CliRunner()
    r = runner.invoke(cli, ["generate", "castle", "-o", str(tmp_path / "x.json")])
    assert r.exit_code == 2
    r = runner.invoke(cli, ["generate", "city", "--size", "4", "-o", str(tmp_path / "x.json")])
    assert r.exit_code == 2 and "--size" in r.output
    r = runner.invoke(cli, ["generate", "grid", "--size", "0", "-o", str(tmp_path / "x.json")])
    assert r.exit_code == 2
    assert not (tmp_path / "x.json").exists()
    r = runner.invoke(cli, ["generate", "grid", "--size", "4", "--seed", "9", "-o", str(tmp_path / "g.json")])
    assert r.exit_code == 0 and load_scene(tmp_path / "g.json").counts()["places"] == 16
