"""`sgplan show` pictures a person can read: formats by extension, the goal's ids labelled, one
legend entry per mark with the count of what is drawn, one colour per terrain, and an inset per
reason of a plan that is not solved in which the reason's ids are drawn and labelled.

The CLI writes the files as a user runs it; the same picture built through `sgplan.render.figure`
gives the figure's artists (texts, legend) to check."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from sgplan.cli import cli
from sgplan.load import load_any
from sgplan.plan import Plan, load_plan, write_plan
from sgplan.problem import Problem, Robot, problem_to_dict
from sgplan.render.figure import figure, subject
from sgplan.solve import SolveOptions, solve

from test_explain import BOX, CRATE_W, PILE, _alley, crate_problem

REPO = Path(__file__).resolve().parents[1]
CITY = REPO / "problems" / "city.problem.json"


def _show(*args: str):  # type: ignore[no-untyped-def]
    return CliRunner().invoke(cli, ["show", *map(str, args)])


def _artists(problem: Problem | None, plan: Plan | None, scene=None):  # type: ignore[no-untyped-def]
    """(overview texts, legend labels, [(inset title, inset texts)]) of the picture."""
    fig, main, _windows = figure(subject(scene or problem.scene, problem, plan), None, None, 80)
    insets = [(ax.get_title(), {t.get_text() for t in ax.texts}) for ax in fig.axes if ax is not main]
    return {t.get_text() for t in main.texts}, [t.get_text() for t in main.get_legend().get_texts()], insets


def _files(tmp_path: Path, prob: Problem, plan: Plan | None = None) -> Path:
    from sgplan.scene.native import write_scene

    write_scene(prob.scene, tmp_path / "s.scene.json")
    object.__setattr__(prob, "scene_path", tmp_path / "s.scene.json")
    (tmp_path / "p.json").write_text(json.dumps(problem_to_dict(prob, tmp_path)))
    if plan is not None:
        write_plan(plan, tmp_path / "plan.json")
    return tmp_path / "p.json"


def _count(legend: list[str], start: str) -> int:
    (entry,) = [e for e in legend if e.startswith(start)]
    return int(entry.rsplit("(", 1)[1].rstrip(")").replace(",", ""))


# --- formats -----------------------------------------------------------------------------------
@pytest.mark.parametrize("ext, magic", [("svg", b"<?xml"), ("pdf", b"%PDF-"), ("png", b"\x89PNG")])
def test_the_extension_chooses_the_format(tmp_path: Path, ext: str, magic: bytes) -> None:
    out = tmp_path / f"office.{ext}"
    r = _show(REPO / "problems" / "office.problem.json", "-o", out)
    assert r.exit_code == 0, r.output
    data = out.read_bytes()
    assert data.startswith(magic)
    if ext == "pdf":
        assert b"/FontFile2" in data  # the TrueType font is in the file, not only named
    if ext == "svg":
        assert b"<svg" in data and b"<text" not in data  # glyphs as paths: reads the same without the font


@pytest.mark.parametrize("name", ["x.txt", "x", "x.jpeg"])
def test_an_unknown_extension_is_exit_2_and_nothing_is_written(tmp_path: Path, name: str) -> None:
    out = tmp_path / name
    r = _show(REPO / "problems" / "office.problem.json", "-o", out)
    assert r.exit_code == 2
    assert r.output.startswith("sgplan: error: -o ") and "use .png, .svg, .pdf, .html" in r.output
    assert len(r.output.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_solve_checks_the_picture_format_before_solving(tmp_path: Path) -> None:
    r = CliRunner().invoke(cli, ["solve", str(REPO / "problems" / "alley.problem.json"), "-o", str(tmp_path / "p.json"),
                                 "--png", str(tmp_path / "p.txt")])
    assert r.exit_code == 2 and "--png" in r.output
    assert list(tmp_path.iterdir()) == []


def test_solve_draws_a_vector_picture(tmp_path: Path) -> None:
    r = CliRunner().invoke(cli, ["solve", str(REPO / "problems" / "alley.problem.json"), "-o", str(tmp_path / "p.json"),
                                 "--png", str(tmp_path / "p.svg")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "p.svg").read_bytes().startswith(b"<?xml")


# --- legible at a glance -------------------------------------------------------------------------
@pytest.mark.parametrize("name, ids", [("office", {"P559", "O6", "O2"}), ("b45", {"P25698", "O43"})])
def test_a_problem_shows_its_goal_ids_and_every_legend_entry_is_distinct(tmp_path: Path, name: str, ids: set[str]) -> None:
    r = _show(REPO / "problems" / f"{name}.problem.json", "-o", tmp_path / "p.png")
    assert r.exit_code == 0, r.output
    scene, prob = load_any(REPO / "problems" / f"{name}.problem.json")
    texts, legend, insets = _artists(prob, None)
    assert ids <= texts and insets == []
    assert len(legend) == len(set(legend))
    assert _count(legend, "goal: visit") == 1 and _count(legend, "goal objects") == len(ids) - 1
    assert _count(legend, "hazards") == len(prob.suspicious)


def test_every_terrain_has_its_own_colour() -> None:
    from sgplan.render.layers import scene_colours

    scene, _ = load_any(REPO / "problems" / "b45.problem.json")
    colours = scene_colours(scene)
    assert {t for t, _ in colours} == {"floor", "surface", "structure"}
    assert len(set(colours.values())) == len(colours)


@given(st.lists(st.tuples(st.text(min_size=1, max_size=12), st.booleans()), min_size=1, max_size=14, unique=True))
def test_any_set_of_terrains_gets_distinct_colours(kinds: list[tuple[str, bool]]) -> None:
    from sgplan.render.style import TERRAIN_COLOURS, terrain_colours

    colours = terrain_colours(kinds)
    assert set(colours) == set(kinds)
    assert len(set(colours.values())) == len(kinds)
    # a known terrain keeps its own colour unless another known terrain took it first
    for (t, _), c in colours.items():
        if t.lower() in TERRAIN_COLOURS and sum(1 for k, _ in kinds if TERRAIN_COLOURS.get(k.lower()) == TERRAIN_COLOURS[t.lower()]) == 1:
            assert c == TERRAIN_COLOURS[t.lower()]


def test_a_plan_labels_what_it_inspects(tmp_path: Path) -> None:
    prob = load_any(REPO / "problems" / "office.problem.json")[1]
    plan = solve(prob, SolveOptions(time_limit=60.0)).plan
    assert plan.status == "solved"
    texts, legend, _ = _artists(prob, plan)
    assert {"O6", "O2", "P559"} <= texts
    assert _count(legend, "inspected") == len({m.object for m in plan.motion if m.type == "InspectObject"})


# --- an inset per reason -------------------------------------------------------------------------
def _inset_with(insets: list, kind: str, ids: set[str]) -> None:
    (texts,) = [t for title, t in insets if kind in title]
    assert ids <= texts, (kind, ids, texts)


def test_a_city_goal_cut_off_by_avoided_places_gets_an_inset_around_the_start(tmp_path: Path) -> None:
    _, prob = load_any(CITY)
    start = prob.start_place.id
    cut = sorted(prob.scene.neighbors(start))
    goal = "(and (VisitedPlace P8301) " + " ".join(f"(not (VisitedPlace {p}))" for p in cut) + ")"
    r = CliRunner().invoke(cli, ["solve", str(CITY), "--goal", goal, "-o", str(tmp_path / "plan.json")])
    assert r.exit_code == 5, r.output
    plan = load_plan(tmp_path / "plan.json")
    assert [x.kind for x in plan.explanation] == ["cut"] and sorted(plan.explanation[0].places) == cut
    data = json.loads(CITY.read_text())
    data.update(goal=goal, scene=str(REPO / "problems" / data["scene"]))
    (tmp_path / "cut.json").write_text(json.dumps(data))
    r = _show(tmp_path / "cut.json", "--plan", tmp_path / "plan.json", "-o", tmp_path / "cut.png")
    assert r.exit_code == 0, r.output
    _, cut_prob = load_any(tmp_path / "cut.json")
    texts, legend, insets = _artists(cut_prob, plan)
    _inset_with(insets, "cut", set(cut))
    assert _count(legend, "cut: avoided places") == len(cut) and _count(legend, "cut: goal place") == 1
    assert "P8301" in texts  # the goal place is labelled on the overview


def test_a_covered_place_gets_an_inset_with_the_place_and_what_covers_it(tmp_path: Path) -> None:
    prob = crate_problem()
    plan = solve(prob, SolveOptions(time_limit=30.0)).plan
    assert _show(_files(tmp_path, prob, plan), "--plan", tmp_path / "plan.json", "-o", tmp_path / "c.png").exit_code == 0
    _, legend, insets = _artists(prob, plan)
    _inset_with(insets, "covered", {"P0_2", "Crate"})
    _inset_with(insets, "cut", {"P1_0", "P1_1", "P1_2"})
    assert _count(legend, "covered goal place") == 1 and _count(legend, "covered: by objects") == 1
    assert not any(e.startswith("covered: the place") for e in legend)  # one entry: the place is filled and outlined


def test_a_blocked_move_gets_an_inset_with_its_end_places(tmp_path: Path) -> None:
    prob = Problem(scene=_alley([BOX]), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(VisitedPlace East)")
    plan = solve(prob, SolveOptions(time_limit=60.0)).plan
    assert plan.status == "infeasible"
    assert _show(_files(tmp_path, prob, plan), "--plan", tmp_path / "plan.json", "-o", tmp_path / "b.png").exit_code == 0
    _, legend, insets = _artists(prob, plan)
    blocked = [r for r in plan.explanation if r.kind == "blocked"][-1]
    _inset_with(insets, "blocked", {blocked.source, blocked.target})
    assert _count(legend, "blocked move") == len({r.kind for r in plan.explanation if r.kind == "blocked"})


def test_a_put_with_no_pose_gets_an_inset_with_the_place_and_the_objects(tmp_path: Path) -> None:
    prob = Problem(scene=_alley([CRATE_W, PILE]), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(ObjectAtPlace Crate East)",
                   domain="retrieval", movable=("Crate",))
    plan = solve(prob, SolveOptions(time_limit=60.0)).plan
    assert _show(_files(tmp_path, prob, plan), "--plan", tmp_path / "plan.json", "-o", tmp_path / "n.png").exit_code == 0
    _, legend, insets = _artists(prob, plan)
    _inset_with(insets, "no_pose", {"East", "Pile", "Crate"})
    assert _count(legend, "no pose: objects") == 2


def test_a_solved_city_plan_gets_an_inset_around_its_pick_and_put(tmp_path: Path) -> None:
    problem = REPO / "problems" / "city-retrieval.problem.json"
    r = CliRunner().invoke(cli, ["solve", str(problem), "-o", str(tmp_path / "plan.json"), "--png", str(tmp_path / "p.png")])
    assert r.exit_code == 0, r.output
    plan = load_plan(tmp_path / "plan.json")
    _, prob = load_any(problem)
    texts, legend, insets = _artists(prob, plan)
    ((title, inset),) = insets  # the pick and the put are a few metres apart: one inset
    assert title == "1: pick O419, put O419"
    assert {"O419", "P14804"} <= inset and {"O419", "P14804", "P15526", "P15580"} <= texts
    assert _count(legend, "picked from") == 1 and _count(legend, "put down") == 1


# --- framing -----------------------------------------------------------------------------------
def test_focus_frames_the_ids_and_an_unknown_id_is_exit_2(tmp_path: Path) -> None:
    office = REPO / "problems" / "office.problem.json"
    r = _show(office, "--focus", "P559,O6", "-o", tmp_path / "f.png")
    assert r.exit_code == 0, r.output
    from sgplan.render.focus import focus_box

    _, prob = load_any(office)
    s = subject(prob.scene, prob, None)
    for ids in (("P559", "O6"), ("P559",)):
        _fig, main, _ = figure(s, focus_box(prob.scene, s.pos, ids), None, 80)
        (x0, x1), (y0, y1) = main.get_xlim(), main.get_ylim()
        for i in ids:
            x, y = prob.scene.place(i).centroid if i.startswith("P") else prob.scene.object(i).xy
            assert x0 < x < x1 and y0 < y < y1
        assert set(ids) <= {t.get_text() for t in main.texts}
    assert x1 - x0 < 10  # one place: a few metres around it, not the 50 m office
    r = _show(office, "--focus", "P559,nope", "-o", tmp_path / "g.png")
    assert r.exit_code == 2 and "'nope'" in r.output and not (tmp_path / "g.png").exists()


@pytest.mark.parametrize("bbox, ok", [("10,10,20,25", True), ("10,10,5,25", False), ("1,2,3", False), ("a,b,c,d", False)])
def test_bbox_frames_a_box(tmp_path: Path, bbox: str, ok: bool) -> None:
    r = _show(REPO / "problems" / "office.problem.json", "--bbox", bbox, "-o", tmp_path / "b.png")
    assert (r.exit_code == 0) == ok, r.output
    assert (tmp_path / "b.png").exists() == ok
    if not ok:
        assert r.exit_code == 2 and r.output.startswith("sgplan: error: --bbox")


# --- a repair drawn ------------------------------------------------------------------------------
def test_a_repair_shows_the_old_route_what_changed_and_the_new_route(tmp_path: Path) -> None:
    """The alley after the robot inspected the barrel (two steps): a crate appears on the route
    and a person moved O2; `sgplan repair` refines the rest, and the picture shows both."""
    from sgplan.render.change import change_of

    alley = REPO / "problems" / "alley.problem.json"
    old_scene = REPO / "problems" / "scenes" / "alley.scene.json"
    assert CliRunner().invoke(cli, ["solve", str(alley), "-o", str(tmp_path / "plan.json")]).exit_code == 0
    s = json.loads(old_scene.read_text())
    s["objects"].append({"id": "O9", "label": "crate", "position": [21.5, 5.9, 0.0], "radius": 0.4})
    next(o for o in s["objects"] if o["id"] == "O2")["position"] = [23.0, 2.0, 0.0]
    (tmp_path / "new.scene.json").write_text(json.dumps(s))
    r = CliRunner().invoke(cli, ["repair", str(tmp_path / "plan.json"), str(alley), "--done", "2", "--scene",
                                 str(tmp_path / "new.scene.json"), "-o", str(tmp_path / "new.plan.json"),
                                 "--problem-out", str(tmp_path / "new.problem.json")])
    assert r.exit_code == 0, r.output
    new_plan = load_plan(tmp_path / "new.plan.json")
    assert new_plan.repair["refined"] == 1
    show = ["show", tmp_path / "new.problem.json", "--plan", tmp_path / "new.plan.json", "-o", tmp_path / "r.png"]
    assert _show(*show[1:], "--old-plan", tmp_path / "plan.json", "--old-scene", old_scene).exit_code == 0
    _, prob = load_any(tmp_path / "new.problem.json")
    change = change_of(load_any(old_scene)[0], prob.scene, load_plan(tmp_path / "plan.json"), new_plan)
    fig, main, _ = figure(subject(prob.scene, prob, new_plan, change=change), None, None, 80)
    legend = [t.get_text() for t in main.get_legend().get_texts()]
    assert _count(legend, "objects added") == 1 and _count(legend, "objects moved") == 1
    assert any(e.startswith("old route, from step 2") for e in legend) and any(e.startswith("trajectory") for e in legend)
    assert {"O9", "O2"} <= {t.get_text() for t in main.texts}
    view = tmp_path / "r.html"  # the interactive view has the change as a layer of its own
    assert _show(*show[1:-1], view, "--old-plan", tmp_path / "plan.json", "--old-scene", old_scene).exit_code == 0
    html = view.read_text()
    assert '"change"' in html and "objects added (1)" in html and "objects moved (1)" in html
    r = _show(*show[1:], "--old-plan", tmp_path / "plan.json")  # the old scene missing
    assert r.exit_code == 2 and "--old-scene" in r.output and not (tmp_path / "r2.png").exists()


# --- a problem with progress -------------------------------------------------------------------
@pytest.mark.parametrize("done, held", [(2, True), (4, False)], ids=["holding", "placed"])
def test_a_problem_with_progress_is_drawn_as_the_robot_left_it(tmp_path: Path, done: int, held: bool) -> None:
    # The city retrieval's pick then put, cut after the pick (O419 in the hand) or after the
    # put (O419 where it was put): the picture draws it there, not where the scene file has it,
    # and the places visited before the cut apart from those the rest of the plan visits.
    base = REPO / "problems" / "city-retrieval.problem.json"
    runner = CliRunner()
    assert runner.invoke(cli, ["solve", str(base), "-o", str(tmp_path / "plan.json")]).exit_code == 0
    rest = tmp_path / "rest.problem.json"
    cut = runner.invoke(cli, ["progress", str(tmp_path / "plan.json"), str(base), "--done", str(done), "-o", str(rest)])
    assert cut.exit_code == 0, cut.output
    assert _show(rest, "-o", tmp_path / "rest.png").exit_code == 0
    prob = load_any(rest)[1]
    drawn = subject(prob.scene, prob, None)
    o419 = drawn.scene.object_index["O419"].xy
    assert o419 == (prob.robot.start_xy if held else prob.progress.placed["O419"])
    assert o419 != prob.scene.object_index["O419"].xy
    _texts, legend, _ = _artists(prob, None)
    assert _count(legend, "visited before") == len(prob.progress.visited) > 0


def test_reasons_far_apart_get_an_inset_within_the_scene_and_a_legend_that_fits(tmp_path: Path) -> None:
    # mp3d's O264 into p7: reasons about places across the scene merge into one window, which
    # outgrew the scene (its outline crossed the overview as a stray line); and the legend's
    # longest entries ran past the picture's right edge.
    from sgplan.bench.realcases import retrieval_cases, retrieval_problem
    from sgplan.render.figure import LEGEND_WIDTH, windows

    scene = load_any(REPO / "tests" / "data" / "real" / "mp3d_x8F5xyUWy9e_places3d.json")[0]
    prob = retrieval_problem(scene, retrieval_cases(scene, 30, 1, crowded=True)[29])
    plan = solve(prob, SolveOptions(time_limit=30.0)).plan
    assert plan.status == "infeasible"
    x0, y0, x1, y1 = scene.bounds
    found = windows(subject(scene, prob, plan))
    assert found and all(x0 <= w.box[0] < w.box[2] <= x1 and y0 <= w.box[1] < w.box[3] <= y1 for w in found)
    _texts, legend, _ = _artists(prob, plan)
    assert any("unsolvable task" in e for e in legend)
    assert all(len(line) <= LEGEND_WIDTH for e in legend for line in e.splitlines())


def test_a_box_picked_and_put_is_drawn_as_its_footprint_where_it_is_put() -> None:
    # mp3d's O23 is a 1.8 m² box whose bounding disk has a 1 m radius: drawn as that disk, the
    # object put down hid the place it was put in.
    from matplotlib.patches import Polygon as MplPolygon
    from shapely.geometry import Polygon

    from sgplan.bench.realcases import retrieval_cases, retrieval_problem

    scene = load_any(REPO / "tests" / "data" / "real" / "mp3d_x8F5xyUWy9e_places3d.json")[0]
    prob = retrieval_problem(scene, retrieval_cases(scene, 30, 0)[1])
    assert prob.goal == "(and (ObjectAtPlace O23 p2250) (VisitedPlace p6105))"
    plan = solve(prob, SolveOptions(time_limit=30.0)).plan
    assert plan.status == "solved"
    (put,) = [m.position for m in plan.motion if m.type == "Place"]
    fig, main, _ = figure(subject(scene, prob, plan), None, None, 80)
    drawn = [Polygon(p.get_xy()) for p in main.patches if isinstance(p, MplPolygon) and p.get_facecolor()[2] > 0.8]
    box = scene.object("O23").outline_at(put)
    assert any(d.symmetric_difference(box).area < 1e-6 for d in drawn), [d.area for d in drawn]
