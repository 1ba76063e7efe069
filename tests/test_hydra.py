"""The Hydra / Spark-DSG loader on real scene graphs built from perception (tests/data/real)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import shapely
import spark_dsg
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from sgplan.cli import cli
from sgplan.errors import SceneError
from sgplan.problem import load_problem
from sgplan.scene.footprints import DEFAULT_OBJECT_RADIUS, MIN_CORRIDOR_HALF_WIDTH, MIN_PLACE_RADIUS, QUAD_SEGS
from sgplan.scene.hydra import load_hydra, read_dsg, scene_from_dsg
from sgplan.scene.load import load_scene

ROOT = Path(__file__).resolve().parent.parent
REAL = Path(__file__).resolve().parent / "data" / "real"

# counts from tests/data/real/README.md: places, intra-layer place edges, objects, rooms
EXPECTED = {
    "b45_mesh_places.json": (96, 236, 65, 5),
    "mp3d_x8F5xyUWy9e_places3d.json": (423, 1261, 65, 5),
    "uhumans_apartment_places3d.json": (185, 396, 7, 1),
    "uhumans2_places3d_only.json": (3319, 10227, 0, 0),
}
FILES = sorted(EXPECTED)


@pytest.fixture(scope="module")
def scenes():
    return {f: load_scene(REAL / f) for f in FILES}


def _sgplan(*args: str) -> subprocess.CompletedProcess[str]:
    # A real process: spark_dsg writes its warnings to fd 1, which CliRunner cannot see.
    return subprocess.run(
        [sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, cwd=ROOT, timeout=120
    )


def _place_layer(g):
    if g.has_layer(3, 1) and g.get_layer(3, 1).num_nodes():
        return g.get_layer(3, 1)
    return g.get_layer(3)


@pytest.mark.parametrize("name", FILES)
def test_real_file_counts(scenes, name):
    s = scenes[name]
    places, edges, objects, regions = EXPECTED[name]
    assert (len(s.places), len(s.edges), len(s.objects), len(s.regions)) == (places, edges, objects, regions)
    # the same numbers as spark_dsg itself reports for the file
    g = read_dsg(REAL / name)
    layer = _place_layer(g)
    assert (layer.num_nodes(), layer.num_edges()) == (places, edges)


@pytest.mark.parametrize("name", FILES)
def test_polygons_valid_and_edges_adjacent_in_free_space(scenes, name):
    s = scenes[name]
    assert all(p.polygon.is_valid and p.polygon.area > 0 for p in s.places)
    a = np.array([s.place(u).polygon for u, _ in s.edges], dtype=object)
    b = np.array([s.place(v).polygon for _, v in s.edges], dtype=object)
    if len(a):
        # places sharing an edge overlap (not just touch), so the edge is passable free space
        assert shapely.area(shapely.intersection(a, b)).min() > 1e-4


@pytest.mark.parametrize("name", FILES)
def test_edges_match_the_graph_without_loops_or_duplicates(scenes, name):
    s = scenes[name]
    g = read_dsg(REAL / name)
    layer = _place_layer(g)
    ids = {n.id.value: f"{n.id.category}{n.id.category_id}" for n in layer.nodes}
    want = {frozenset((ids[e.source], ids[e.target])) for e in layer.edges}
    got = [frozenset(e) for e in s.edges]
    assert len(got) == len(set(got)) and all(len(e) == 2 for e in got)
    assert set(got) == want


def test_3d_place_corridors_lie_in_their_end_places(scenes):
    s = scenes["uhumans_apartment_places3d.json"]
    g = read_dsg(REAL / "uhumans_apartment_places3d.json")
    pos = {f"{n.id.category}{n.id.category_id}": tuple(n.attributes.position[:2]) for n in g.get_layer(3).nodes}
    for u, v in s.edges:
        seg = LineString([pos[u], pos[v]]) if math.dist(pos[u], pos[v]) > 1e-9 else Point(pos[u])
        both = s.place(u).polygon.union(s.place(v).polygon)
        assert both.buffer(1e-6).covers(seg), (u, v)
    # each 3D place covers the disk of its free-space radius
    for n in g.get_layer(3).nodes:
        pid = f"{n.id.category}{n.id.category_id}"
        r = max(n.attributes.distance, 0.3) * 0.95
        assert s.place(pid).polygon.covers(Point(pos[pid]).buffer(r, 8))


def _every_half_unioned(g, ids) -> dict[str, BaseGeometry]:
    """The scalar oracle of 3D places: each place's disk unioned with the half corridor of every
    edge it ends, one shapely call per piece (none left out)."""
    nodes = {n.id.value: n for n in g.get_layer(3).nodes}
    xy = {k: tuple(round(float(c), 6) for c in n.attributes.position[:2]) for k, n in nodes.items()}  # snapped to µm
    r = {k: max(n.attributes.distance, MIN_PLACE_RADIUS) for k, n in nodes.items()}
    pieces = {k: [Point(xy[k]).buffer(r[k], quad_segs=QUAD_SEGS)] for k in nodes}
    for e in g.get_layer(3).edges:
        a, b = e.source, e.target
        w = max(min(r[a], r[b]) / 2, MIN_CORRIDOR_HALF_WIDTH)
        mid = ((xy[a][0] + xy[b][0]) / 2, (xy[a][1] + xy[b][1]) / 2)
        for k in (a, b):
            if math.dist(xy[k], mid) > 1e-9:
                pieces[k].append(LineString([xy[k], mid]).buffer(w, quad_segs=QUAD_SEGS))
    return {ids[k]: shapely.union_all(v) for k, v in pieces.items()}


@pytest.mark.parametrize("name", ["uhumans2_places3d_only.json", "mp3d_x8F5xyUWy9e_places3d.json", "uhumans_apartment_places3d.json"])
def test_3d_places_are_their_disk_and_every_half_corridor_unioned(scenes, name):
    # the conversion leaves out the halves inside their place's disk: the same regions
    g = read_dsg(REAL / name)
    ids = {n.id.value: f"{n.id.category}{n.id.category_id}" for n in g.get_layer(3).nodes}
    oracle = _every_half_unioned(g, ids)
    s = scenes[name]
    got = np.array([s.place(pid).polygon for pid in oracle], dtype=object)
    want = np.array(list(oracle.values()), dtype=object)
    assert shapely.hausdorff_distance(got, want).max() < 1e-9
    assert shapely.area(shapely.symmetric_difference(got, want)).max() < 1e-9


def test_b45_objects_labels_places_and_rooms(scenes):
    s = scenes["b45_mesh_places.json"]
    g = read_dsg(REAL / "b45_mesh_places.json")
    names = set(g.get_labelspace(2, 0).labels_to_names.values())
    assert {o.label for o in s.objects} <= names
    place_ids = {p.id for p in s.places}
    for n in g.get_layer(2).nodes:
        o = s.object(f"O{n.id.category_id}")
        parents = [spark_dsg.NodeSymbol(p) for p in n.parents()]
        place_parents = [f"{p.category}{p.category_id}" for p in parents if f"{p.category}{p.category_id}" in place_ids]
        if place_parents:
            assert o.place == place_parents[0]
        elif o.place is not None:
            assert s.place(o.place).polygon.covers(Point(o.xy))
        dx, dy = list(n.attributes.bounding_box.dimensions)[:2]
        assert o.radius == pytest.approx(0.5 * math.hypot(dx, dy))
    # some objects have no parent place in the file and are still kept
    assert sum(1 for n in g.get_layer(2).nodes if not n.has_parent()) > 0
    # a place's region is its parent room; room labels come from the rooms' labelspace
    room_of = {n.id.value: f"R{n.id.category_id}" for n in g.get_layer(4).nodes}
    for n in g.get_layer(3, 1).nodes:
        want = room_of.get(n.get_parent()) if n.has_parent() else None
        assert s.place(f"P{n.id.category_id}").region == want
    assert {r.label for r in s.regions} == {"lounge", "hallway"}


def test_unlabelled_objects_get_class_names(scenes):
    s = scenes["mp3d_x8F5xyUWy9e_places3d.json"]
    assert all(o.label.startswith("class_") for o in s.objects)
    assert all(o.place is not None and o.place in s.place_index for o in s.objects)


def test_terrain_and_configurable_traversable(scenes):
    s = scenes["b45_mesh_places.json"]
    terrains = {p.terrain for p in s.places}
    assert "floor" in terrains and terrains <= {"floor", "surface", "structure"}
    assert all(p.traversable for p in s.places)  # none is a clear obstacle
    only_floor = load_scene(REAL / "b45_mesh_places.json", traversable=["floor"])
    assert {p.id for p in only_floor.places if p.traversable} == {p.id for p in s.places if p.terrain == "floor"}
    assert any(not p.traversable for p in only_floor.places)
    # 3D places carry no labelspace: their terrain is "floor"
    assert {p.terrain for p in scenes["uhumans2_places3d_only.json"].places} == {"floor"}


@pytest.mark.parametrize("name", FILES)
def test_info_json_keeps_stdout_clean(name):
    r = _sgplan("info", "--json", str(REAL / name))
    assert r.returncode == 0, r.stderr
    counts = json.loads(r.stdout)  # the outdated-encoding warning must not reach stdout
    places, edges, objects, regions = EXPECTED[name]
    assert (counts["places"], counts["edges"], counts["objects"], counts["regions"]) == (places, edges, objects, regions)


@pytest.mark.parametrize("name", FILES)
def test_convert_to_native_round_trip(tmp_path, scenes, name):
    out = tmp_path / "scene.json"
    r = CliRunner().invoke(cli, ["convert", str(REAL / name), "-o", str(out)])
    assert r.exit_code == 0, r.output
    back = load_scene(out)
    assert json.loads(out.read_text())["format"] == "sgplan-scene/1"
    assert back.counts() == scenes[name].counts()
    assert [p.id for p in back.places] == [p.id for p in scenes[name].places]


def test_broken_hydra_document_is_exit_2_with_one_line(tmp_path):
    bad = tmp_path / "broken.json"
    bad.write_text(json.dumps({"nodes": [{"garbage": 1}], "edges": [], "layer_ids": [2, 3, 4, 5]}))
    r = _sgplan("info", "--json", str(bad))
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot read scene graph" in lines[0] and str(bad) in lines[0]
    with pytest.raises(SceneError, match="cannot read scene graph"):
        load_hydra(bad)


def test_graph_without_places_is_a_scene_error(tmp_path):
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"nodes": [], "edges": [], "layer_ids": [2, 3, 4, 5]}))
    with pytest.raises(SceneError, match="no places"):
        load_scene(empty)


# --- 2D places with boundaries, written by spark_dsg itself -----------------------------------


def _mesh_graph(places, edges=(), objects=()):
    """A real DynamicSceneGraph with MESH_PLACES; places: (index, (x, y), boundary or [])."""
    g = spark_dsg.DynamicSceneGraph()
    g.add_layer(3, 1, "MESH_PLACES")
    for i, (x, y), boundary in places:
        a = spark_dsg.Place2dNodeAttributes()
        a.position = np.array([x, y, 0.0])
        a.boundary = [np.array([bx, by, 0.3]) for bx, by in boundary]
        assert g.add_node(3, spark_dsg.NodeSymbol("P", i), a, 1)
    for i, j in edges:
        assert g.insert_edge(spark_dsg.NodeSymbol("P", i), spark_dsg.NodeSymbol("P", j))
    for k, (x, y) in enumerate(objects):
        a = spark_dsg.ObjectNodeAttributes()
        a.position = np.array([x, y, 0.5])
        assert g.add_node(2, spark_dsg.NodeSymbol("O", k), a)
    return g


@pytest.mark.parametrize("suffix", [".json", ".sparkdsg"])
def test_mesh_place_boundaries(tmp_path, suffix):
    square = [(0, 0), (2, 0), (2, 2), (0, 2)]
    bowtie = [(3, 0), (5, 2), (5, 0), (3, 2)]  # self-intersecting: repaired, largest part kept
    far = [(10, 0), (12, 0), (12, 2), (10, 2)]
    g = _mesh_graph([(1, (1, 1), square), (2, (4, 1), bowtie), (3, (11, 1), far)], edges=[(1, 3)], objects=[(1, 1), (30, 30)])
    path = tmp_path / f"g{suffix}"
    g.save(str(path), False)
    s = load_scene(path)
    assert [p.id for p in s.places] == ["P1", "P2", "P3"]
    assert all(p.polygon.is_valid for p in s.places)
    assert s.place("P1").polygon.covers(Polygon(square))
    assert s.place("P2").polygon.area == pytest.approx(1.0)  # one triangle of the bow-tie
    # P1 and P3 do not touch but share an edge: a corridor bridges the gap, halved between them
    assert s.place("P1").polygon.intersection(s.place("P3").polygon).area > 0
    assert s.traversable_union.buffer(1e-6).covers(LineString([(2, 1), (10, 1)]))
    # an object with no parent: the place containing it, else None; no bounding box -> default radius
    o0, o1 = s.objects
    assert (o0.place, o1.place) == ("P1", None)
    assert o0.radius == DEFAULT_OBJECT_RADIUS and o0.label == "unknown"  # no semantic label set


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=1, max_size=30),
    st.data(),
)
def test_derived_mesh_places_are_valid_and_adjacent(points, data):
    n = len(points)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    edges = data.draw(st.lists(st.sampled_from(pairs), unique=True, max_size=40)) if pairs else []
    g = _mesh_graph([(i, p, []) for i, p in enumerate(points)], edges=edges)
    s = scene_from_dsg(g)
    assert len(s.places) == n and len(s.edges) == len(edges)
    for p, xy in zip(s.places, points):
        assert p.polygon.is_valid and p.polygon.covers(Point(xy))
    for u, v in s.edges:
        assert s.place(u).polygon.intersection(s.place(v).polygon).area > 1e-6
    assert nx.number_connected_components(s.graph) == s.components()


# --- the b45 problem --------------------------------------------------------------------------


def test_b45_problem_is_consistent():
    prob = load_problem(ROOT / "problems" / "b45.problem.json")
    s = prob.scene
    assert len(s.places) == 96 and len(s.objects) == 65
    comp = nx.node_connected_component(s.graph, prob.start_place.id)
    for pid in ("P25698",):
        assert pid in prob.goal and pid in comp
    for oid, hz in prob.suspicious.items():
        assert s.object(oid).place in comp and hz < prob.robot.inspect_range
    start = Point(prob.robot.start_xy)
    assert all(start.distance(Point(o.xy)) > o.radius + prob.robot.radius for o in s.objects)
    r = CliRunner().invoke(cli, ["info", "--json", str(ROOT / "problems" / "b45.problem.json")])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["suspicious"] == 2
