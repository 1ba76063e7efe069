"""`sgplan diff` and `apply_changes`: what changed between two scene graphs, by node id, on the
shipped and real scenes, through the CLI as a user runs it; properties by hypothesis."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, MultiLineString

from sgplan.cli import cli
from sgplan.errors import InputError, SceneError
from sgplan.scene.changes import apply_changes
from sgplan.scene.diff import diff_scenes
from sgplan.scene.load import load_scene
from sgplan.scene.native import scene_to_dict, write_scene

ROOT = Path(__file__).resolve().parent.parent
OFFICE = ROOT / "problems" / "scenes" / "office.scene.json"
REAL = ROOT / "tests" / "data" / "real"
EMPTY = {"format": "sgplan-diff/1", "places": {"added": [], "removed": [], "changed": []}, "edges": {"added": [], "removed": []},
         "objects": {"added": [], "removed": [], "moved": [], "changed": []}, "regions": {"added": [], "removed": [], "changed": []}}


@pytest.fixture(scope="module")
def office():
    return load_scene(OFFICE)


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def diff_json(*args: str) -> dict:
    r = run("diff", *args, "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.output)


@pytest.mark.parametrize("name", ["b45_mesh_places.json", "uhumans_apartment_places3d.json"])
def test_a_real_scene_against_itself_and_its_conversion_is_empty(name, tmp_path):
    src = REAL / name
    out = tmp_path / "native.json"
    assert run("convert", str(src), "-o", str(out)).exit_code == 0
    assert diff_json(str(src), str(src)) == EMPTY
    assert diff_json(str(src), str(out)) == EMPTY  # Hydra JSON against its sgplan-scene/1: the same nodes


def test_crafted_changes_on_a_real_scene_are_reported_by_id(tmp_path):
    old = load_scene(REAL / "b45_mesh_places.json")
    data = scene_to_dict(old)
    obj = next(o for o in data["objects"] if o["place"] is not None)
    moved = {**obj, "position": [obj["position"][0] + 2.0, obj["position"][1], obj["position"][2]]}
    place = data["places"][3]
    changes = {"objects": {"change": [moved], "remove": [data["objects"][-1]["id"]]},
               "places": {"change": [{**place, "traversable": not place["traversable"], "terrain": "mud"}]},
               "edges": {"remove": [data["edges"][0]]}}
    new = apply_changes(old, changes)
    write_scene(old, tmp_path / "old.json")
    write_scene(new, tmp_path / "new.json")
    got = diff_json(str(tmp_path / "old.json"), str(tmp_path / "new.json"))
    assert got["objects"]["moved"] == [{"id": obj["id"], "from": obj["position"][:2], "to": moved["position"][:2], "distance": 2.0}]
    assert got["objects"]["removed"] == [data["objects"][-1]["id"]]
    assert got["places"]["changed"] == [{"id": place["id"], "what": ["traversable", "terrain"]}]
    assert got["edges"]["removed"] == [sorted(data["edges"][0])]
    table = run("diff", str(tmp_path / "old.json"), str(tmp_path / "new.json"))
    assert table.exit_code == 0 and obj["id"] in table.output and "moved" in table.output


def test_a_small_move_counts_only_past_the_threshold(office, tmp_path):
    data = scene_to_dict(office)
    o = data["objects"][0]
    o["position"][0] += 0.3
    (tmp_path / "new.json").write_text(json.dumps(data))
    assert diff_json(str(OFFICE), str(tmp_path / "new.json"))["objects"]["moved"] == []
    moved = diff_json(str(OFFICE), str(tmp_path / "new.json"), "--move-threshold", "0.2")["objects"]["moved"]
    assert [m["id"] for m in moved] == [o["id"]] and moved[0]["distance"] == pytest.approx(0.3)


def test_plan_affects_says_whether_the_plan_still_verifies(tmp_path):
    plan = tmp_path / "plan.json"
    assert run("solve", str(ROOT / "problems" / "office.problem.json"), "-o", str(plan)).exit_code == 0
    office = load_scene(OFFICE)
    steps = json.loads(plan.read_text())["motion"]
    x, y = steps[0]["path"][len(steps[0]["path"]) // 2]
    blocker = {"id": "NEW1", "label": "pallet", "position": [x, y, 0.0], "radius": 0.6, "place": None}
    write_scene(apply_changes(office, {"objects": {"add": [blocker]}}), tmp_path / "blocked.json")
    far = {**blocker, "id": "NEW2", "position": [-500.0, -500.0, 0.0]}
    write_scene(apply_changes(office, {"objects": {"add": [far]}}), tmp_path / "far.json")
    args = ("--plan", str(plan), "--problem", str(ROOT / "problems" / "office.problem.json"))
    ok = diff_json(str(OFFICE), str(tmp_path / "far.json"), *args)
    assert ok["objects"]["added"] == ["NEW2"] and ok["affects"]["valid"] is True
    broken = diff_json(str(OFFICE), str(tmp_path / "blocked.json"), *args)["affects"]
    assert broken["valid"] is False and broken["first_broken"] == 0 and "NEW1" in broken["reason"]
    paths = [k for k, s in enumerate(steps) if s["type"] == "FollowPath"]
    for k, name in ((paths[0], "first.json"), (paths[-1], "last.json")):  # a blocker on one path only, far from the others
        others = MultiLineString([steps[j]["path"] for j in paths if j != k])
        line = LineString(steps[k]["path"])
        spot = max((line.interpolate(t, normalized=True) for t in np.linspace(0.05, 0.95, 40)), key=others.distance)
        assert others.distance(spot) > 1.6
        write_scene(apply_changes(office, {"objects": {"add": [dict(blocker, id="NEW3", position=[spot.x, spot.y, 0.0])]}}), tmp_path / name)
    done = diff_json(str(OFFICE), str(tmp_path / "first.json"), *args, "--done", str(paths[0] + 1))["affects"]
    assert done["valid"] is True  # the blocker stands on the first path, already driven
    got = diff_json(str(OFFICE), str(tmp_path / "last.json"), *args, "--done", str(paths[0] + 1))["affects"]
    assert got["valid"] is False and got["first_broken"] == paths[-1] and "NEW3" in got["reason"]  # counted in the whole plan
    r = run("diff", str(OFFICE), str(OFFICE), "--done", "1")
    assert r.exit_code == 2 and "--plan" in r.output


def test_diff_errors_are_one_line(tmp_path):
    r = run("diff", str(OFFICE), str(tmp_path / "missing.json"))
    assert r.exit_code == 2 and "missing.json" in r.output and "Traceback" not in r.output
    r = run("diff", str(OFFICE), str(OFFICE), "--plan", str(OFFICE))
    assert r.exit_code == 2 and "--problem" in r.output


@pytest.mark.parametrize("changes, needle", [
    ({"objects": {"remove": ["NOPE"]}}, "'NOPE'"),
    ({"objects": {"remove": ["O0", "O0"]}}, "'O0'"),
    ({"places": {"change": [{"id": "GHOST", "polygon": [[0, 0], [1, 0], [1, 1]]}]}}, "'GHOST'"),
    ({"objects": {"add": [{"id": "O0", "label": "box", "position": [1, 1], "radius": 0.2}]}}, "'O0'"),
    ({"objects": {"add": [{"id": "X9", "label": "box", "radius": 0.2}]}}, "'X9'"),
    ({"objects": {"add": [{"id": "X9", "position": [1, 1], "radius": "big"}]}}, "'X9'"),
    ({"objects": {"add": [{"id": "X9", "position": [1, 1], "place": "P_nowhere"}]}}, "'P_nowhere'"),
    ({"edges": {"add": [["P0", "Q_none"]]}}, "'Q_none'"),
    ({"edges": {"remove": [["P0", "P999999"]]}}, "'P999999'"),
    ({"doors": {}}, "'doors'"),
    ([1, 2], "changes"),
])
def test_bad_changes_are_input_errors_naming_the_id(office, changes, needle):
    with pytest.raises(InputError) as e:
        apply_changes(office, changes)
    assert needle in str(e.value)


def test_a_removed_place_takes_its_edges_and_a_kept_object_must_not_name_it(office):
    free = next(p for p in office.places if not any(o.place == p.id for o in office.objects) and office.adjacency[p.id])
    new = apply_changes(office, {"places": {"remove": [free.id]}})
    d = diff_scenes(office, new)
    assert d.places.removed == (free.id,) and {x for e in d.edges_removed for x in e} >= {free.id}
    held = next(o for o in office.objects if o.place is not None)
    with pytest.raises(SceneError, match=repr(held.place)):
        apply_changes(office, {"places": {"remove": [held.place]}})


@st.composite
def change_sets(draw, data: dict):
    """A random `changes` body on the scene `data` and the diff it must give, as JSON."""
    objs, places = data["objects"], data["places"]
    held = {o["place"] for o in objs}
    k = draw(st.lists(st.sampled_from(range(len(objs))), unique=True, max_size=6))
    removed, moved_ids = [objs[i]["id"] for i in k[:2]], k[2:4]
    relabelled = k[4:]
    change = []
    moved = []
    for i in moved_ids + relabelled:
        o = copy.deepcopy(objs[i])
        if i in moved_ids:
            dx = draw(st.floats(0.6, 5.0)) * draw(st.sampled_from([-1, 1]))
            o["position"][0] = round(o["position"][0] + dx, 6)
            moved.append({"id": o["id"], "from": objs[i]["position"][:2], "to": o["position"][:2]})
        else:
            o["label"] = o["label"] + "-x"
        change.append(o)
    free = [p["id"] for p in places if p["id"] not in held]
    gone = draw(st.lists(st.sampled_from(free), unique=True, max_size=2))
    flip = draw(st.lists(st.sampled_from([p["id"] for p in places if p["id"] not in gone]), unique=True, max_size=3))
    flipped = [{**p, "traversable": not p["traversable"]} for p in places if p["id"] in flip]
    added = [{"id": f"NEW{i}", "label": "crate", "position": [1.0 + i, 2.0, 0.0], "radius": 0.25, "place": None}
             for i in range(draw(st.integers(0, 3)))]
    body = {"objects": {"remove": removed, "change": change, "add": added}, "places": {"remove": gone, "change": flipped}}
    return body, {"removed_objects": removed, "moved": moved, "relabelled": [objs[i]["id"] for i in relabelled],
                  "added": [a["id"] for a in added], "gone": gone, "flip": flip}


OFFICE_DATA = scene_to_dict(load_scene(OFFICE))


@settings(max_examples=25, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_diff_after_apply_changes_reports_exactly_those_changes(office, data):
    body, want = data.draw(change_sets(OFFICE_DATA))
    new = apply_changes(office, body)
    d = diff_scenes(office, new)
    assert set(d.objects.removed) == set(want["removed_objects"]) and list(d.objects.added) == want["added"]
    assert sorted((m.id, m.from_xy, m.to_xy) for m in d.moved) == sorted(
        (m["id"], tuple(m["from"]), tuple(m["to"])) for m in want["moved"])
    assert {c.id: c.what for c in d.objects.changed} == {i: ("label",) for i in want["relabelled"]}
    assert set(d.places.removed) == set(want["gone"]) and not d.places.added
    assert {c.id: c.what for c in d.places.changed} == {i: ("traversable",) for i in want["flip"]}
    gone = set(want["gone"])
    assert set(d.edges_removed) == {tuple(sorted(e)) for e in office.edges if gone & set(e)} and not d.edges_added
    assert not d.regions.added and not d.regions.removed and not d.regions.changed
    assert diff_scenes(new, new).empty


@settings(max_examples=10, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_diff_of_a_scene_with_itself_is_empty(office, data):
    scene = apply_changes(office, data.draw(change_sets(OFFICE_DATA))[0])
    d = diff_scenes(scene, scene)
    assert d.empty and d.to_json() == EMPTY
    again = apply_changes(scene, {})
    assert diff_scenes(scene, again, move_threshold=0.0, tolerance=0.0).empty
