"""The native scene format and the scene model: round trips, and every kind of bad input
reported by the CLI as exit code 2 with one line naming the file and the problem."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import shapely
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from sgplan.cli import cli
from sgplan.errors import SceneError
from sgplan.scene.generators import generate
from sgplan.scene.load import load_scene
from sgplan.scene.model import Place, SceneGraph
from sgplan.scene.native import scene_from_dict, scene_to_dict, write_scene


def _same(a: SceneGraph, b: SceneGraph) -> None:
    assert a.counts() == b.counts()
    assert [p.id for p in a.places] == [p.id for p in b.places]
    for p, q in zip(a.places, b.places):
        assert shapely.equals_exact(p.polygon, q.polygon, 1e-6), p.id
        assert (p.terrain, p.traversable, p.region) == (q.terrain, q.traversable, q.region)
    assert set(map(frozenset, a.edges)) == set(map(frozenset, b.edges))
    for o, r in zip(a.objects, b.objects):
        assert (o.id, o.label, o.place) == (r.id, r.label, r.place)
        assert o.position == pytest.approx(r.position, abs=1e-6) and o.radius == pytest.approx(r.radius, abs=1e-6)
    assert a.regions == b.regions and a.metadata == b.metadata


@pytest.mark.parametrize("kind", ["alley", "grid", "office"])
def test_native_round_trip(tmp_path: Path, kind: str) -> None:
    scene = generate(kind, seed=4)
    path = tmp_path / f"{kind}.scene.json"
    write_scene(scene, path)
    loaded = load_scene(path)
    _same(scene, loaded)
    # writing what was read gives the same bytes: the format is a fixed point
    write_scene(loaded, tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_round_trip_keeps_holes(tmp_path: Path) -> None:
    ring = Polygon([(0, 0), (6, 0), (6, 6), (0, 6)], [[(2, 2), (4, 2), (4, 4), (2, 4)]])
    scene = SceneGraph("donut", places=(Place("P0", ring), Place("P1", shapely.box(6, 0, 8, 6))), edges=(("P0", "P1"),))
    write_scene(scene, tmp_path / "d.json")
    back = load_scene(tmp_path / "d.json")
    _same(scene, back)
    assert back.place("P0").polygon.area == pytest.approx(32.0)


@settings(max_examples=25, deadline=None)
@given(
    boxes=st.lists(
        st.tuples(st.integers(-50, 50), st.integers(-50, 50), st.integers(1, 9), st.integers(1, 9)), min_size=1, max_size=8
    ),
    scale=st.sampled_from([0.1, 0.25, 1.0, 1.7]),
)
def test_dict_round_trip_property(boxes: list[tuple[int, int, int, int]], scale: float) -> None:
    places = tuple(
        Place(f"P{i}", shapely.box(x * scale, y * scale, (x + w) * scale, (y + h) * scale), terrain="t", region=None)
        for i, (x, y, w, h) in enumerate(boxes)
    )
    scene = SceneGraph("prop", places=places, edges=tuple((f"P{i}", f"P{i + 1}") for i in range(len(places) - 1)))
    data = json.loads(json.dumps(scene_to_dict(scene)))
    _same(scene, scene_from_dict(data))



@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 12), pairs=st.lists(st.tuples(st.integers(0, 11), st.integers(0, 11)), max_size=30))
def test_adjacency_is_the_networkx_graphs_in_the_same_order(n: int, pairs: list[tuple[int, int]]) -> None:
    """The searches that skip networkx (goal sampling, reachability, start moves) visit
    neighbours in the order the networkx graph gives them, so their results do not change."""
    places = tuple(Place(f"P{i}", shapely.box(i, 0, i + 1, 1)) for i in range(n))
    edges: dict[frozenset[str], tuple[str, str]] = {}
    for a, b in pairs:
        if a < n and b < n and a != b:
            edges.setdefault(frozenset((f"P{a}", f"P{b}")), (f"P{a}", f"P{b}"))
    scene = SceneGraph("adj", places=places, edges=tuple(edges.values()))
    assert scene.adjacency == {p: tuple(scene.graph.adj[p]) for p in scene.graph.nodes}
    assert all(scene.neighbors(p.id) == list(scene.graph.neighbors(p.id)) for p in places)

# --- bad inputs through the CLI -------------------------------------------------------------

def _scene_doc(**over: object) -> dict:
    doc = {
        "format": "sgplan-scene/1",
        "name": "t",
        "places": [
            {"id": "P0", "polygon": [[0, 0], [2, 0], [2, 2], [0, 2]], "terrain": "floor", "traversable": True, "region": "R0"},
            {"id": "P1", "polygon": [[2, 0], [4, 0], [4, 2], [2, 2]], "terrain": "floor", "traversable": True, "region": "R0"},
            {"id": "P2", "polygon": [[4, 0], [6, 0], [6, 2], [4, 2]], "terrain": "wall", "traversable": False, "region": "R0"},
        ],
        "edges": [["P0", "P1"]],
        "objects": [{"id": "O0", "label": "box", "position": [1.0, 1.0, 0.0], "radius": 0.2, "place": "P0"}],
        "regions": [{"id": "R0", "label": "room"}],
    }
    doc.update(over)
    return doc


def _write(path: Path, content: object) -> Path:
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def _bad_cases(tmp: Path) -> dict[str, tuple[Path, str]]:
    """name -> (file given to `sgplan info`, fragment the error line must contain)."""
    base = _scene_doc()
    bowtie = json.loads(json.dumps(base))
    bowtie["places"][1]["polygon"] = [[2, 0], [4, 2], [4, 0], [2, 2]]
    dangling = _scene_doc(edges=[["P0", "P1"], ["P1", "P9"]])
    dup = json.loads(json.dumps(base))
    dup["places"][1]["id"] = "P0"
    dup["edges"] = []
    _write(tmp / "ok.scene.json", base)
    problem = {
        "format": "sgplan-problem/1",
        "scene": "ok.scene.json",
        "robot": {"start": [5.0, 1.0, 0.0], "radius": 0.3, "inspect_range": 3.0},  # inside the wall only
        "goal": "(VisitedPlace P1)",
    }
    return {
        "missing": (tmp / "nope.json", "no such file"),
        "neither": (_write(tmp / "neither.json", {"hello": [1, 2, 3]}), "neither"),
        "malformed": (_write(tmp / "malformed.json", '{"format": "sgplan-scene/1", "places": [}'), "malformed JSON"),
        "self_intersecting": (_write(tmp / "bowtie.json", bowtie), "invalid polygon"),
        "missing_place": (_write(tmp / "dangling.json", dangling), "missing place 'P9'"),
        "duplicate_ids": (_write(tmp / "dup.json", dup), "duplicate id 'P0'"),
        "start_outside": (_write(tmp / "outside.problem.json", problem), "outside every traversable place"),
    }


CASES = ["missing", "neither", "malformed", "self_intersecting", "missing_place", "duplicate_ids", "start_outside"]


@pytest.mark.parametrize("case", CASES)
def test_bad_input_exits_2_with_one_line(tmp_path: Path, case: str) -> None:
    path, fragment = _bad_cases(tmp_path)[case]
    r = CliRunner().invoke(cli, ["info", str(path)])
    assert r.exit_code == 2, (r.output, r.exception)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(path) in lines[0] and fragment in lines[0], lines[0]
    assert "Traceback" not in r.output
    assert isinstance(r.exception, SystemExit)  # a clean exit, not an escaped exception


def test_bad_input_through_the_real_executable(tmp_path: Path) -> None:
    """The installed `sgplan` entry point behaves the same (exit code, one line, no traceback)."""
    import subprocess
    import sys

    path, fragment = _bad_cases(tmp_path)["self_intersecting"]
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", "info", str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and fragment in r.stderr and "Traceback" not in r.stderr


def test_good_scene_and_problem_are_accepted(tmp_path: Path) -> None:
    _bad_cases(tmp_path)
    r = CliRunner().invoke(cli, ["info", "--json", str(tmp_path / "ok.scene.json")])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout) == {"places": 3, "edges": 1, "objects": 1, "regions": 1, "components": 2, "area": 8.0}


def test_model_rejects_inconsistent_objects() -> None:
    with pytest.raises(SceneError, match="missing place"):
        scene_from_dict(_scene_doc(objects=[{"id": "O0", "label": "box", "position": [1, 1], "radius": 0.2, "place": "P7"}]))
    with pytest.raises(SceneError, match="radius"):
        scene_from_dict(_scene_doc(objects=[{"id": "O0", "label": "box", "position": [1, 1], "radius": -1.0}]))
