"""Goals in the scene's own words: quantifiers over labels, expanded over the scene before
anything else, on the real b45 graph (a lounge, four hallways, 4 trash cans) and on generated
scenes; the expansion is checked against one written out by hand here."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sgplan.compile import compile_problem
from sgplan.errors import GoalError
from sgplan.goals import (
    MAX_EXPANSION,
    And,
    Atom,
    Or,
    expand_quantifiers,
    parse_goal,
    read_goal,
)
from sgplan.load import load_any
from sgplan.problem import Problem, Robot
from sgplan.scene.generators import generate

ROOT = Path(__file__).resolve().parents[1]
B45 = ROOT / "tests" / "data" / "real" / "b45_mesh_places.json"


@pytest.fixture(scope="module")
def b45():  # type: ignore[no-untyped-def]
    return load_any(B45)[0]


def sgplan(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, timeout=300, check=False)


def test_lounge_and_trash_cans_by_label(b45) -> None:  # type: ignore[no-untyped-def]
    lounge = [r.id for r in b45.regions if r.label == "lounge"]
    trash = [o.id for o in b45.objects if o.label == "trash"]
    assert len(lounge) == 1 and len(trash) == 4
    assert expand_quantifiers(parse_goal("(exists (?r - lounge) (VisitedRegion ?r))"), b45) == Atom("VisitedRegion", (lounge[0],))
    got = expand_quantifiers(parse_goal("(forall (?o - TRASH) (Safe ?o))"), b45)  # labels match case-insensitively
    assert got == And(tuple(Atom("Safe", (o,)) for o in trash))


def test_nested_and_multi_variable_quantifiers(b45) -> None:  # type: ignore[no-untyped-def]
    boxes = [o.id for o in b45.objects if o.label == "box"]
    halls = [r.id for r in b45.regions if r.label == "hallway"]
    nested = expand_quantifiers(parse_goal("(exists (?o - box) (exists (?r - hallway) (ObjectInRegion ?o ?r)))"), b45)
    assert nested == Or(tuple(Or(tuple(Atom("ObjectInRegion", (o, r)) for r in halls)) for o in boxes))
    flat = expand_quantifiers(parse_goal("(exists (?o - box ?r - hallway) (ObjectInRegion ?o ?r))"), b45)
    assert flat == Or(tuple(Atom("ObjectInRegion", (o, r)) for o in boxes for r in halls))


def test_kinds_name_every_node_of_a_layer(b45) -> None:  # type: ignore[no-untyped-def]
    f = expand_quantifiers(parse_goal("(forall (?r - region) (exists (?p - place) (and (VisitedRegion ?r) (VisitedPlace ?p))))"), b45)
    assert isinstance(f, And) and len(f.args) == len(b45.regions)
    assert all(isinstance(g, Or) and len(g.args) == len(b45.places) for g in f.args)


def test_a_variable_rebound_inside_is_another_variable(b45) -> None:  # type: ignore[no-untyped-def]
    f = expand_quantifiers(parse_goal("(exists (?x - lounge) (and (VisitedRegion ?x) (forall (?x - trash) (Safe ?x))))"), b45)
    trash = tuple(Atom("Safe", (o.id,)) for o in b45.objects if o.label == "trash")
    assert f == And((Atom("VisitedRegion", ("R1",)), And(trash)))


def test_labels_with_spaces_are_quoted() -> None:
    office = generate("office", 0)
    rooms = [r.id for r in office.regions if r.label == "room 0"]
    assert rooms
    f = expand_quantifiers(parse_goal('(exists (?r - "Room 0") (VisitedRegion ?r))'), office)
    assert f == (Atom("VisitedRegion", (rooms[0],)) if len(rooms) == 1 else Or(tuple(Atom("VisitedRegion", (r,)) for r in rooms)))


@pytest.mark.parametrize("goal, message", [
    ("(exists (?r - lunge) (VisitedRegion ?r))", "unknown region label 'lunge' in (exists (?r - lunge) ...) (region labels: hallway, lounge)"),
    ("(exists (?r - trash) (VisitedRegion ?r))", "unknown region label 'trash' in (exists (?r - trash) ...) (it labels objects)"),
    ("(and (VisitedPlace P754) (Safe ?o))", "goal: variable ?o at position 32 is not bound by an enclosing exists/forall"),
    ("(and (forall (?o - trash) (Safe ?o)) (VisitedRegion ?o))", "goal: variable ?o at position 53 is not bound"),
    ("(exists (?o - trash) (Reported))", "goal: variable ?o of the quantifier at position 1 is never used"),
    ("(exists (?o - trash) (ObjectAtPlace ?o ?o))", "stands for an object and a place"),
    ("(exists (?o - region) (Safe ?o))", "has type region but stands for an object"),
    ("(exists (?o) (Safe ?o))", "goal: variable ?o at position 12 needs a type"),
    ("(forall (?a - place ?b - place ?c - place) (or (VisitedPlace ?a) (VisitedPlace ?b) (VisitedPlace ?c)))",
     f"goal expands to 2,654,208 atoms over the scene (at most {MAX_EXPANSION:,})"),
])
def test_bad_quantified_goals_are_one_line_goal_errors(b45, goal: str, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(GoalError) as e:
        read_goal(goal, b45, {o.id: 1.0 for o in b45.objects})
    assert message in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("goal, fragment", [
    ("(exists (?r - lunge) (VisitedRegion ?r))", "unknown region label 'lunge'"),
    ("(VisitedRegion ?r)", "variable ?r at position 16 is not bound"),
    ("(forall (?a - place) (forall (?b - place) (forall (?c - place) (or (VisitedPlace ?a) (VisitedPlace ?b) (VisitedPlace ?c)))))",
     "expands to 2,654,208 atoms"),
])
def test_cli_bad_quantified_goal_is_exit_2_with_one_line(goal: str, fragment: str, tmp_path: Path) -> None:
    r = sgplan("solve", str(B45), "--start", "-12.32,-4.66", "--goal", goal, "-o", str(tmp_path / "plan.json"))
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("sgplan: error: ") and fragment in r.stderr
    assert not (tmp_path / "plan.json").exists()


def test_compile_records_the_goal_as_written_and_its_expansion(tmp_path: Path) -> None:
    problem = {"format": "sgplan-problem/1", "name": "b45-trash", "scene": str(B45), "robot": {"start": [-12.32, -4.66, 0.0]},
               "suspicious": {"O19": {"hazard_radius": 0.5}, "O30": {"hazard_radius": 0.5}, "O64": {"hazard_radius": 0.5},
                              "O79": {"hazard_radius": 0.5}},
               "goal": "(forall (?o - trash) (Safe ?o))"}
    (tmp_path / "p.json").write_text(json.dumps(problem))
    r = sgplan("compile", str(tmp_path / "p.json"), "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    symbols = json.loads((tmp_path / "out" / "symbols.json").read_text())
    assert symbols["goal_source"] == "(forall (?o - trash) (Safe ?o))"
    assert symbols["goal"] == "(and (Safe O19) (Safe O30) (Safe O64) (Safe O79))"


# --- the property: a quantified goal compiles to the same task as its expansion by hand ------
def _by_hand(quant: str, ids: list[str], body: str, var: str = "?v") -> str:
    """The expansion written out: one binding is the body, several an (or ...) / (and ...)."""
    parts = [body.replace(var, i) for i in ids]
    return parts[0] if len(parts) == 1 else f"({'or' if quant == 'exists' else 'and'} {' '.join(parts)})"


def _nodes(scene, layer: str) -> list[tuple[str, str]]:  # type: ignore[no-untyped-def]
    return {"region": [(r.id, r.label) for r in scene.regions], "object": [(o.id, o.label) for o in scene.objects],
            "place": [(p.id, p.terrain) for p in scene.places]}[layer]


def _typed(draw, scene, layer: str) -> tuple[str, list[str]]:  # type: ignore[no-untyped-def]
    """A type for the layer as a user would write it (a label in upper case, quoted if it has a
    space, or the layer's kind) and the ids it names, found here by reading the nodes."""
    nodes = _nodes(scene, layer)
    label = draw(st.sampled_from(sorted({lb for _, lb in nodes}) + [layer]))
    ids = [i for i, lb in nodes if lb.casefold() == label.casefold()] if label != layer else [i for i, _ in nodes]
    return (f'"{label.upper()}"' if " " in label else label.upper()), ids


@st.composite
def quantified_goals(draw):  # type: ignore[no-untyped-def]
    scene = generate(draw(st.sampled_from(["grid", "office"])), draw(st.integers(0, 30)), draw(st.integers(3, 7)))
    layers = ["region", "object", "place"] if scene.objects else ["region", "place"]
    pieces = []
    for layer in draw(st.lists(st.sampled_from(layers), min_size=1, max_size=2)):
        typ, ids = _typed(draw, scene, layer)
        body = {"region": "(VisitedRegion ?v)", "object": "(Safe ?v)", "place": "(not (VisitedPlace ?v))"}[layer]
        quant = draw(st.sampled_from(["exists", "forall"]))
        pieces.append((f"({quant} (?v - {typ}) {body})", _by_hand(quant, ids, body)))
    if scene.objects and draw(st.booleans()):  # two variables, nested: some object of a label in some region
        (otyp, oids), (rtyp, rids) = _typed(draw, scene, "object"), _typed(draw, scene, "region")
        inner = "(exists (?r - " + rtyp + ") (ObjectInRegion ?o ?r))"
        pieces.append((f"(exists (?o - {otyp}) {inner})",
                       _by_hand("exists", oids, _by_hand("exists", rids, "(ObjectInRegion ?o ?r)", "?r"), "?o")))
    text, hand = pieces[0] if len(pieces) == 1 else ("(and " + " ".join(t for t, _ in pieces) + ")", "(and " + " ".join(h for _, h in pieces) + ")")
    suspicious = {o.id: 0.5 for o in scene.objects} if "Safe" in text else {}
    return scene, text, hand, suspicious


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(quantified_goals(), st.sampled_from(["relaxed", "direct"]))
def test_quantified_goal_and_its_expansion_by_hand_compile_to_the_same_pddl(case, encoding: str) -> None:  # type: ignore[no-untyped-def]
    _same_pddl(case, encoding)  # the slow run draws 100 more


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(quantified_goals(), st.sampled_from(["relaxed", "direct"]))
def test_quantified_goals_compile_as_their_expansion_many_examples(case, encoding: str) -> None:  # type: ignore[no-untyped-def]
    _same_pddl(case, encoding)


def _same_pddl(case, encoding: str) -> None:  # type: ignore[no-untyped-def]
    scene, text, hand, suspicious = case
    start = scene.places[0].centroid
    robot = Robot(start=(start[0], start[1], 0.0), radius=0.1)

    def task(goal: str):  # type: ignore[no-untyped-def]
        p = Problem(scene=scene, robot=robot, goal=goal, suspicious=suspicious, name="labels")
        try:
            return compile_problem(p, encoding, objects="goal")
        except GoalError as e:  # e.g. a goal that cannot hold: both must say the same
            return str(e)

    a, b = task(text), task(hand)
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return
    assert a.domain_pddl == b.domain_pddl and a.problem_pddl == b.problem_pddl
    assert a.symbols_json() == {**b.symbols_json(), "goal_source": text}


# --- listing, starts named by a node, and solving in the scene's words (real b45 graph) -------
def listed(*args: str) -> list[dict]:  # type: ignore[type-arg]
    r = sgplan("info", str(B45), "--list", *args, "--json")
    assert r.returncode == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines()]


def test_info_lists_the_lounge_by_label() -> None:
    (row,) = listed("regions", "--label", "LOUNGE")
    assert row["id"] == "R1" and row["label"] == "lounge" and row["places"] == 22
    assert {r["label"] for r in listed("regions")} == {"lounge", "hallway"}


def test_info_lists_objects_with_their_place_and_problem_flags(b45) -> None:  # type: ignore[no-untyped-def]
    trash = listed("objects", "--label", "trash")
    assert [r["id"] for r in trash] == [o.id for o in b45.objects if o.label == "trash"]
    for r in trash:
        assert b45.place_index[r["place"]].region == r["region"] and "suspicious" not in r
    r = sgplan("info", str(ROOT / "problems" / "b45-retrieval.problem.json"), "--list", "objects", "--json")
    rows = {d["id"]: d for d in map(json.loads, r.stdout.splitlines())}
    assert rows["O27"]["movable"] and not rows["O27"]["suspicious"] and rows["O43"]["suspicious"] and not rows["O43"]["movable"]


def test_info_near_sorts_by_distance_and_within_cuts(b45) -> None:  # type: ignore[no-untyped-def]
    from shapely.geometry import Point

    rows = listed("places", "--near", "-12.3,-4.7", "--within", "4")
    want = sorted((p.polygon.distance(Point(-12.3, -4.7)), p.id) for p in b45.places if p.polygon.distance(Point(-12.3, -4.7)) <= 4)
    assert [r["id"] for r in rows] == [i for _, i in want] and rows[0]["distance"] == 0.0
    assert all(r["traversable"] == b45.place(r["id"]).traversable and r["region"] == b45.place(r["id"]).region for r in rows)


@pytest.mark.parametrize("args, fragment", [
    (["--list", "places", "--label", "lounge"], "--label: no place is labelled 'lounge' (it labels regions)"),
    (["--list", "regions", "--label", "kitchen"], "(region labels: hallway, lounge)"),
    (["--near", "1,2"], "--label and --near need --list"),
    (["--list", "objects", "--within", "3"], "--within needs --near"),
    (["--list", "objects", "--near", "1,nan"], "expected X,Y"),
])
def test_info_list_bad_input_is_exit_2_with_one_line(args: list[str], fragment: str) -> None:
    r = sgplan("info", str(B45), *args)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and fragment in r.stderr, r.stderr


def _solve_from_listed_place(tmp_path: Path, goal: str, suspicious: list[str]) -> tuple[dict, Path, str]:  # type: ignore[type-arg]
    """Solve on the bare scene from the first floor place of a hallway far from the lounge,
    named by id; then validate the plan against a problem file with the start it used."""
    start = next(r for r in listed("places", "--label", "floor") if r["region"] == "R5")["id"]
    plan_path = tmp_path / "plan.json"
    extra = ["--suspicious", ",".join(suspicious), "--hazard-radius", "0.5"] if suspicious else []
    r = sgplan("solve", str(B45), "--start", start, "--goal", goal, *extra, "-o", str(plan_path))
    assert r.returncode == 0, r.stderr
    plan = json.loads(plan_path.read_text())
    x, y = plan["motion"][0]["path"][0]
    problem = {"format": "sgplan-problem/1", "name": "b45-labels", "scene": str(B45), "robot": {"start": [x, y, 0.0]},
               "suspicious": {o: {"hazard_radius": 0.5} for o in suspicious}, "goal": goal}
    (tmp_path / "problem.json").write_text(json.dumps(problem))
    v = sgplan("validate", str(plan_path), str(tmp_path / "problem.json"))
    assert v.returncode == 0, v.stdout + v.stderr
    return plan, tmp_path / "problem.json", start


def test_visit_the_lounge_from_a_listed_start(b45, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from shapely.geometry import LineString, Point

    (lounge,) = listed("regions", "--label", "lounge")
    plan, _, start = _solve_from_listed_place(tmp_path, "(exists (?r - lounge) (VisitedRegion ?r))", [])
    assert plan["status"] == "solved"
    path = [xy for m in plan["motion"] if m["type"] == "FollowPath" for xy in m["path"]]
    assert b45.place(start).polygon.covers(Point(path[0]))  # the start is a point of the named place
    rooms = [p for p in b45.places if p.region == lounge["id"]]
    assert not any(p.polygon.covers(Point(path[0])) for p in rooms)
    line = LineString(path)  # independently of the verifier: the drive enters a lounge place
    assert any(line.intersects(p.polygon.buffer(-1e-3)) for p in rooms)


def test_inspect_every_trash_can_from_a_listed_start(tmp_path: Path) -> None:
    trash = [r["id"] for r in listed("objects", "--label", "trash")]
    plan, _, _ = _solve_from_listed_place(tmp_path, "(forall (?o - trash) (Safe ?o))", trash)
    assert plan["status"] == "solved"
    assert sorted(m["object"] for m in plan["motion"] if m["type"] == "InspectObject") == sorted(trash)


def test_start_beside_an_object_is_clear_and_close(b45, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from shapely.geometry import Point

    r = sgplan("solve", str(B45), "--start", "O19", "--goal", "(VisitedRegion R1)", "-o", str(tmp_path / "plan.json"))
    assert r.returncode == 0, r.stderr
    x, y = json.loads((tmp_path / "plan.json").read_text())["motion"][0]["path"][0]
    o19 = b45.object("O19")
    gap = o19.shape_at().distance(Point(x, y)) - o19.clearance(0.3)
    assert 0 < gap < 0.01  # as close as the robot may stand, plus the inset


@pytest.mark.parametrize("start, fragment", [
    ("R1", "--start: expected X,Y or a place or object id, got 'R1'"),
    ("P99", "got 'P99'"),
])
def test_start_that_names_no_place_or_object_is_exit_2(start: str, fragment: str, tmp_path: Path) -> None:
    r = sgplan("solve", str(B45), "--start", start, "--goal", "(VisitedRegion R2)", "-o", str(tmp_path / "plan.json"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and fragment in r.stderr, r.stderr


def test_batch_lines_take_quantified_goals_and_start_ids() -> None:
    lines = [{"id": "lounge", "goal": "(exists (?r - lounge) (VisitedRegion ?r))", "start": "P3095"},
             {"id": "bad", "goal": "(exists (?r - lunge) (VisitedRegion ?r))", "start": "P3095"}]
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", "solve", str(B45), "--goals", "-", "-o", "-"], check=False, capture_output=True,
                       text=True, timeout=300, input="".join(json.dumps(d) + "\n" for d in lines))
    out = {d["id"]: d for d in map(json.loads, r.stdout.splitlines())}
    assert out["lounge"]["status"] == "solved" and r.returncode == 2
    assert out["bad"]["exit_code"] == 2 and "unknown region label 'lunge'" in out["bad"]["message"]
