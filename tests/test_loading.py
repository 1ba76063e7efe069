"""Loading in bulk: the batched checks and conversions of the native reader, the scene model and
the writer give what the one-by-one code gives (the same values, the same first error named),
and the collector is left as it was found."""

from __future__ import annotations

import contextlib
import gc
import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.collector import kept_build, long_lived, paused
from sgplan.errors import SceneError
from sgplan.motion.context import SceneContext
from sgplan.problem import load_problem
from sgplan.scene.load import load_scene
from sgplan.scene.model import Place, SceneGraph, _check_edges
from sgplan.scene.native import _place, _r, _rounded, scene_from_dict
from sgplan.space import Robot


def _places(n: int) -> tuple[Place, ...]:
    return tuple(Place(f"P{i}", shapely.box(i, 0, i + 1, 1)) for i in range(n))


def _error(fn) -> str | None:  # type: ignore[no-untyped-def]
    try:
        fn()
    except SceneError as e:
        return str(e)
    return None


@settings(max_examples=300, deadline=None)
@given(n=st.integers(1, 6), data=st.data())
def test_edges_checked_at_once_report_the_first_bad_edge_as_one_by_one(n: int, data: st.DataObject) -> None:
    """End n is a missing place (rare, so that the other errors come first too); self loops and
    repeated pairs (either way round) occur."""
    end = st.integers(0, n - 1) | st.just(n) if n > 1 else st.integers(0, 1)
    edges = data.draw(st.lists(st.tuples(end, end), max_size=10))
    named = tuple((f"P{a}", f"P{b}") for a, b in edges)
    places = _places(n)
    expected = _error(lambda: _check_edges(named, {p.id: i for i, p in enumerate(places)}))
    assert _error(lambda: SceneGraph("e", places=places, edges=named)) == expected


def test_duplicate_ids_name_the_first_repeated_id_in_file_order() -> None:
    doc = {"format": "sgplan-scene/1", "places": [{"id": f"P{i}", "polygon": [[i, 0], [i + 1, 0], [i + 1, 1], [i, 1]]} for i in range(4)],
           "edges": [], "objects": [{"id": "R1", "label": "x", "position": [0.5, 0.5], "radius": 0.1}],
           "regions": [{"id": "R1"}, {"id": "P2"}]}
    # ids in the order places, objects, regions: the region R1 repeats an earlier id before P2 does
    with pytest.raises(SceneError, match="duplicate id 'R1'"):
        scene_from_dict(doc)


@settings(max_examples=60, deadline=None)
@given(flags=st.lists(st.sampled_from([True, False, None, "yes", 1]), min_size=1, max_size=8),
       drop_id=st.integers(0, 9), terrain=st.sampled_from([None, "road", 7]), region=st.sampled_from([None, "R0", 3]))
def test_places_read_in_bulk_equal_places_read_one_by_one(flags: list, drop_id: int, terrain, region) -> None:  # type: ignore[no-untyped-def]
    """A missing id or a flag that is not a boolean falls back to the place-by-place reading,
    so the error names the first bad place; otherwise the places are the same."""
    items = []
    for i, t in enumerate(flags):
        p: dict = {"id": f"P{i}", "polygon": [[i, 0], [i + 1, 0], [i + 1, 1], [i, 1]], "region": region}
        if t is not None:
            p["traversable"] = t
        if terrain is not None:
            p["terrain"] = terrain
        if i == drop_id:
            del p["id"]
        items.append(p)
    doc = {"format": "sgplan-scene/1", "places": items, "edges": [], "regions": [{"id": "R0"}, {"id": "3"}]}

    def one_by_one() -> list[Place]:
        try:
            return [_place(p) for p in items]
        except KeyError as e:
            raise SceneError(f"missing field {e.args[0]!r}") from None

    expected = _error(one_by_one)
    got = _error(lambda: scene_from_dict(doc))
    assert got == expected
    if expected is None:
        assert scene_from_dict(doc).places == tuple(one_by_one())


_FLOATS = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False)
# multiples of 1e-6 plus a half step: where rounding by scaling could go the other way
_HALVES = st.integers(-10**13, 10**13).map(lambda k: (k + 0.5) / 1e6)


@settings(max_examples=60, deadline=None)
@given(values=st.lists(st.one_of(_FLOATS, _HALVES, st.sampled_from([0.0, -0.0, -1e-9, 5e-7, -5e-7, 2.5e-6])), max_size=40))
def test_rounding_all_coordinates_at_once_is_round_bit_for_bit(values: list[float]) -> None:
    got = _rounded(np.array(values, dtype=float).reshape(-1, 1)).ravel().tolist()
    assert [v.hex() for v in got] == [_r(v).hex() for v in values]  # hex tells -0.0 from 0.0


@contextlib.contextmanager
def _host_collector(enabled: bool) -> Iterator[int]:
    """A program that imports sgplan with its own collector state: some objects frozen, the
    collector on or off; yields its frozen count, and puts the test process back after."""
    host = [[i] for i in range(100)]
    gc.freeze()
    (gc.enable if enabled else gc.disable)()
    try:
        yield gc.get_freeze_count()
    finally:
        gc.unfreeze()
        gc.enable()
        del host


def _as_found(enabled: bool, frozen: int) -> bool:
    """The collector on or off as it was, and what was frozen still frozen and nothing more: a
    frozen object that dies (a temporary of the test's own frames) leaves the count by one, a
    freeze would add every new object and an unfreeze leave none."""
    return gc.isenabled() == enabled and frozen - 50 <= gc.get_freeze_count() <= frozen


@pytest.mark.parametrize("enabled", [True, False])
def test_load_scene_and_scene_context_leave_the_collector_as_they_found_it(enabled: bool) -> None:
    """Library calls change no process-wide state: a host's collector stays on or off, and
    what it froze stays frozen, no more (the collector policy is the command line's)."""
    path = Path(__file__).resolve().parent.parent / "problems" / "scenes" / "city.scene.json"
    with _host_collector(enabled) as frozen:
        scene = load_scene(path)
        assert _as_found(enabled, frozen)
        context = SceneContext(scene, Robot(start=(0.0, 0.0, 0.0)))
        assert len(context.pieces.index.ids) == len(scene.places)
        assert _as_found(enabled, frozen)
        problem = load_problem(Path(__file__).resolve().parent.parent / "problems" / "alley.problem.json")
        assert problem.scene.places and _as_found(enabled, frozen)


def test_the_command_lines_policy_restores_exactly_the_state_it_found(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    places = [{"id": f"P{i}", "polygon": [[i, 0], [i + 1, 0], [i + 1, 1], [i, 1]]} for i in range(3)]
    path.write_text(json.dumps({"format": "sgplan-scene/1", "places": places, "edges": [["P0", "P1"]]}))
    assert gc.isenabled() and gc.get_freeze_count() == 0
    with paused():
        with paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # a pause inside a pause does not switch it back on
    assert gc.isenabled()
    with long_lived(lambda: load_scene(path)) as scene:
        assert gc.get_freeze_count() > 0 and gc.isenabled() and math.isclose(scene.traversable_area(), 3.0)
        frozen = gc.get_freeze_count()
        context = SceneContext(scene, Robot(start=(0.5, 0.5, 0.0)), around=kept_build)
        assert context.pieces is not None  # built paused, then frozen with the scene
        assert gc.get_freeze_count() > frozen and gc.isenabled()
    assert gc.get_freeze_count() == 0  # unfrozen: what the command leaves behind is collected
    with _host_collector(True) as frozen:
        with long_lived(lambda: load_scene(path)):
            assert _as_found(True, frozen)  # a host's frozen objects: nothing more frozen
        assert _as_found(True, frozen)  # nor thawed after
    assert gc.isenabled()


def test_a_scene_loaded_from_its_parsed_file_consumes_only_the_vertex_lists() -> None:
    path = Path(__file__).resolve().parent.parent / "problems" / "scenes" / "city.scene.json"
    kept = scene_from_dict(json.loads(path.read_text()))
    data = json.loads(path.read_text())
    scene = load_scene(path, data=data)
    assert [p.id for p in scene.places] == [p.id for p in kept.places] and scene.edges == kept.edges
    assert bool(shapely.equals_exact(scene.polygons, kept.polygons, 0.0).all())
    assert [(p.terrain, p.traversable, p.region) for p in scene.places] == [(p.terrain, p.traversable, p.region) for p in kept.places]
    assert not any("polygon" in p for p in data["places"]) and {"id", "terrain"} <= set(data["places"][0])


_DISKS = st.lists(st.tuples(st.integers(0, 12), st.integers(0, 12), st.integers(2, 9), st.integers(0, 3)), min_size=2, max_size=9)


@settings(max_examples=150, deadline=None)
@given(disks=_DISKS)
def test_which_places_meet_is_the_overlay_definition(disks: list[tuple[int, int, int, int]]) -> None:
    """The piece graph's cheap tests (inner disks, a vertex inside the other polygon) before the
    GEOS predicates: crossable exactly when the common part is an area or a line (`crossable`'s
    definition), on disks with a corridor stub (as converted 3D places), squares and spikes."""
    from sgplan.motion.crossable import MIN_LENGTH, crossable
    from sgplan.motion.places import PlaceIndex

    polys = []
    for x, y, r, stub in disks:
        disk = shapely.Point(x, y).buffer(r / 4, quad_segs=8)
        if stub == 3:  # a spike whose tip may touch a square's side: a point, no crossing
            polys.append(shapely.Polygon([(x, y), (x + r / 4, y - 1), (x + r / 4, y + 1)]))
        elif stub:
            polys.append(disk.union(shapely.LineString([(x, y), (x + stub, y + 1)]).buffer(0.3)))
        else:
            polys.append(shapely.box(x, y, x + r / 4, y + r / 4))
    scene = SceneGraph("m", places=tuple(Place(f"P{i}", g) for i, g in enumerate(polys)), edges=())
    index = PlaceIndex(scene)
    got = [{j for j, _w in nb} for nb in crossable(index, scene.polygons)]
    want = [{j for j in range(len(polys)) if j != i and ((g := polys[i].intersection(polys[j])).area > 0 or g.length > MIN_LENGTH)}
            for i in range(len(polys))]
    assert got == want
