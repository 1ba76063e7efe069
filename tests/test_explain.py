"""Explanations: a crafted scene for each reason kind, where that reason is the right one. The
plan names the right ids, `sgplan solve` prints the reasons, and `sgplan show` draws them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scenes
from sgplan.explanation import Blocked, Covered, Cut, NoPose, Timeout
from sgplan.plan import Plan, load_plan, write_plan
from sgplan.problem import Problem, Robot, problem_to_dict
from sgplan.render import EXPLAIN_COLOURS, render
from sgplan.scene.native import scene_from_dict, write_scene
from sgplan.solve import SolveOptions, solve
from sgplan.solve.explain import cut_between

# A 3x3 grid of 2 m cells P{i}_{j}; a fixed crate whose footprint fills the corner cell P0_2.
CRATE = {"id": "Crate", "label": "crate", "position": [1.0, 5.0, 0.0], "radius": 0.5, "place": "P0_2",
         "footprint": scenes.rect(0.0, 4.0, 2.0, 6.0)}
WALL = "(and (not (VisitedPlace P1_0)) (not (VisitedPlace P1_1)) (not (VisitedPlace P1_2)))"
# Clause 0: reach P2_1 without crossing column 1 (cut off); clause 1: visit P0_2 (the crate fills it).
GOAL = f"(or (and (VisitedPlace P2_1) {WALL}) (VisitedPlace P0_2))"


def grid_with_crate():  # type: ignore[no-untyped-def]
    d = {"format": "sgplan-scene/1", "name": "crate-grid", "places": [], "edges": [], "objects": [CRATE]}
    base = scenes.grid_scene(3, 3, cell=2.0)
    d["places"] = [{"id": p.id, "polygon": [list(c) for c in p.polygon.exterior.coords[:-1]]} for p in base.places]
    d["edges"] = [list(e) for e in base.edges]
    return scene_from_dict(d)


def crate_problem(goal: str = GOAL) -> Problem:
    return Problem(scene=grid_with_crate(), robot=Robot(start=(1.0, 1.0, 0.0)), goal=goal)


def test_the_goal_check_names_the_separating_places_and_the_covering_crate() -> None:
    from sgplan.solve.reachability import check_goal

    p = crate_problem()
    checked = check_goal(p, _goal(p))
    assert checked.goal is None  # no clause can hold: decided before planning
    kinds = {type(r): r for r in checked.reasons}
    assert set(kinds) == {Cut, Covered}
    cut = kinds[Cut]
    assert (cut.clause, cut.place, cut.places) == (0, "P2_1", ("P1_0", "P1_1", "P1_2"))
    covered = kinds[Covered]
    assert (covered.place, covered.objects, covered.mesh) == ("P0_2", ("Crate",), False)


def test_the_goal_check_keeps_the_clause_that_can_hold_and_says_why_the_other_cannot() -> None:
    from sgplan.goals import evaluate, visited
    from sgplan.solve.reachability import check_goal

    p = crate_problem("(or (VisitedPlace P0_2) (VisitedPlace P2_2))")
    checked = check_goal(p, _goal(p))
    assert checked.goal is not None
    assert evaluate(checked.goal, {visited("P2_2")}) and not evaluate(checked.goal, {visited("P0_2")})
    assert [r.kind for r in checked.reasons] == ["covered"]


def test_an_avoided_start_place_is_the_cut_of_its_clause() -> None:
    from sgplan.solve.reachability import check_goal

    p = crate_problem("(and (VisitedPlace P2_2) (not (VisitedPlace P0_0)))")
    checked = check_goal(p, _goal(p))
    assert checked.goal is None
    assert [(r.kind, r.clause, r.place, r.places) for r in checked.reasons] == [("cut", 0, None, ("P0_0",))]


def test_a_covered_place_that_is_movable_is_no_reason() -> None:
    """A movable crate can be taken away: its place is not covered, so the plan is no longer
    decided before planning on that account."""
    from dataclasses import replace

    from sgplan.solve.explain import covered_places

    p = crate_problem("(VisitedPlace P0_2)")
    assert set(covered_places(p, _goal(p))) == {"P0_2"}
    moving = replace(p, domain="retrieval", movable=("Crate",))
    assert covered_places(moving, _goal(moving)) == {}


def _goal(p: Problem):  # type: ignore[no-untyped-def]
    from sgplan.goals import read_goal

    return read_goal(p.goal, p.scene, p.suspicious)


# --- the one place-graph reachability and its cut, against networkx ----------------------------

@settings(max_examples=60, deadline=None)
@given(skip=st.sets(st.tuples(st.integers(0, 3), st.integers(0, 3)), max_size=4),
       avoid=st.sets(st.tuples(st.integers(0, 3), st.integers(0, 3)), min_size=1, max_size=6),
       target=st.tuples(st.integers(0, 3), st.integers(0, 3)))
def test_reachable_and_cut_agree_with_networkx(skip, avoid, target) -> None:  # type: ignore[no-untyped-def]
    start = (0, 0)
    skip, avoid = skip - {start, target}, avoid - {start, target}
    scene = scenes.grid_scene(4, 4, cell=1.0, skip=skip)
    name = lambda c: f"P{c[0]}_{c[1]}"  # noqa: E731
    g = nx.Graph(list(scene.edges))
    g.add_nodes_from(p.id for p in scene.places)
    banned = {name(c) for c in avoid if c not in skip}
    free = g.subgraph(set(g) - banned)
    assert set(scene.reachable(name(start), avoid=banned)) == nx.node_connected_component(free, name(start))
    if nx.has_path(free, name(start), name(target)):
        return
    cut = set(cut_between(scene, name(start), name(target), banned))
    assert cut <= banned
    rest = g.subgraph(set(g) - cut)
    assert not nx.has_path(rest, name(start), name(target))  # the cut separates them
    if not nx.has_path(g, name(start), name(target)):
        assert cut == set()  # no way at all: nothing to blame on the avoided places


# --- the command line: printed under the message, drawn by show ---------------------------------

def _files(tmp_path: Path) -> Path:
    prob = crate_problem()
    write_scene(prob.scene, tmp_path / "s.scene.json")
    object.__setattr__(prob, "scene_path", tmp_path / "s.scene.json")
    (tmp_path / "p.json").write_text(json.dumps(problem_to_dict(prob, tmp_path)))
    return tmp_path / "p.json"


def _sgplan(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def _colour_pixels(png: Path, box: tuple[int, int, int, int], colour: str) -> int:
    from matplotlib.colors import to_rgb

    img = matplotlib.image.imread(png)[..., :3]
    x0, y0, x1, y1 = box
    region = img[y0:y1, x0:x1]
    return int((np.abs(region - np.array(to_rgb(colour))).max(axis=2) < 0.08).sum())


def test_show_draws_the_cut_places_and_the_covering_crate(tmp_path: Path) -> None:
    problem_file = _files(tmp_path)
    why = (Cut(0, "P2_1", ("P1_0", "P1_1", "P1_2"), "clause 0: the avoided P1_0, P1_1, P1_2 separate the start from P2_1"),
           Covered("P0_2", ("Crate",), False, "P0_2 is covered by Crate"))
    plan = Plan("infeasible", message="no plan", explanation=why)
    write_plan(plan, tmp_path / "plan.json")
    r = _sgplan("show", str(problem_file), "--plan", "plan.json", "-o", "why.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # The same picture through the API tells where each reason was drawn.
    drawing = render(crate_problem().scene, tmp_path / "api.png", problem=crate_problem(), plan=plan,
                     title="p: plan infeasible")
    marks = {m.kind: m for m in drawing.explained}
    assert set(marks["cut"].ids) == {"P1_0", "P1_1", "P1_2", "P2_1"}
    assert set(marks["covered"].ids) == {"P0_2", "Crate"}
    for kind in ("cut", "covered"):
        box = marks[kind].box
        assert box is not None
        assert _colour_pixels(tmp_path / "why.png", box, EXPLAIN_COLOURS[kind]) > 30
    bare = render(crate_problem().scene, tmp_path / "bare.png", problem=crate_problem(), plan=Plan("infeasible"),
                  title="p: plan infeasible")
    assert bare.explained == ()
    assert _colour_pixels(tmp_path / "bare.png", marks["cut"].box, EXPLAIN_COLOURS["cut"]) == 0


@pytest.mark.parametrize("bad", [[{"kind": "cut", "clause": 0, "place": "P2_1"}], [{"kind": "soon"}]])
def test_show_rejects_a_malformed_explanation_without_writing(tmp_path: Path, bad) -> None:  # type: ignore[no-untyped-def]
    problem_file = _files(tmp_path)
    (tmp_path / "bad.json").write_text(json.dumps({"format": "sgplan-plan/1", "status": "infeasible", "explanation": bad}))
    r = _sgplan("show", str(problem_file), "--plan", "bad.json", "-o", "x.png", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("sgplan: error:") and len(r.stderr.splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


# --- the solver gives the reasons: one crafted scene per kind --------------------------------------

def test_solve_names_the_separating_places_and_the_covering_crate() -> None:
    plan = solve(crate_problem(), SolveOptions(time_limit=30.0)).plan
    assert plan.status == "infeasible"
    assert plan.stats["planner_calls"] == 0  # decided before planning
    assert [(r.kind, getattr(r, "place", None)) for r in plan.explanation] == [("cut", "P2_1"), ("covered", "P0_2")]
    assert plan.explanation[0].places == ("P1_0", "P1_1", "P1_2")
    assert plan.explanation[1].objects == ("Crate",)


def test_a_dropped_clause_still_explains_a_later_failure() -> None:
    """Clause 1 (the covered corner) is dropped before planning; clause 0 then times out: both say why."""
    plan = solve(crate_problem("(or (VisitedPlace P2_2) (VisitedPlace P0_2))"), SolveOptions(time_limit=1e-6)).plan
    assert plan.status == "timeout"
    assert [r.kind for r in plan.explanation] == ["timeout", "covered"]


def _alley(objects: list) -> object:
    places = [{"id": "West", "polygon": scenes.rect(0, 0, 6, 6)}, {"id": "Alley", "polygon": scenes.rect(6, 2.4, 12, 3.6)},
              {"id": "East", "polygon": scenes.rect(12, 0, 18, 6)}]
    return scene_from_dict({"format": "sgplan-scene/1", "name": "alley", "places": places,
                            "edges": [["West", "Alley"], ["Alley", "East"]], "objects": objects})


# A fixed box as wide as the alley, where it meets East: nothing to move or inspect opens it.
BOX = {"id": "Box", "label": "box", "position": [11.9, 3.0, 0.0], "radius": 0.5, "footprint": scenes.rect(11.4, 2.3, 12.4, 3.7)}
CRATE_W = {"id": "Crate", "label": "crate", "position": [2.0, 2.0, 0.0], "radius": 0.2, "place": "West"}
PILE = {"id": "Pile", "label": "pile", "position": [15.0, 3.0, 0.0], "radius": 1.0, "footprint": scenes.rect(12, 0, 18, 6)}


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_blocked_names_the_move_no_trajectory_makes(encoding: str, tmp_path: Path) -> None:
    prob = Problem(scene=_alley([BOX]), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(VisitedPlace East)")
    plan = solve(prob, SolveOptions(time_limit=60.0, encoding=encoding)).plan
    assert plan.status == "infeasible"
    blocked = [r for r in plan.explanation if isinstance(r, Blocked)]
    assert blocked and blocked[-1].target == "East"
    drawn = {m.kind: m for m in render(prob.scene, tmp_path / "b.png", problem=prob, plan=plan).explained}
    assert drawn["blocked"].box is not None
    assert _colour_pixels(tmp_path / "b.png", drawn["blocked"].box, EXPLAIN_COLOURS["blocked"]) > 30


def test_no_pose_names_the_place_the_object_and_what_fills_the_place(tmp_path: Path) -> None:
    prob = Problem(scene=_alley([CRATE_W, PILE]), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(ObjectAtPlace Crate East)",
                   domain="retrieval", movable=("Crate",))
    plan = solve(prob, SolveOptions(time_limit=60.0)).plan
    assert plan.status == "infeasible"
    (why,) = [r for r in plan.explanation if isinstance(r, NoPose)]
    assert (why.place, why.object, why.objects) == ("East", "Crate", ("Pile",))
    drawn = {m.kind: m for m in render(prob.scene, tmp_path / "n.png", problem=prob, plan=plan).explained}
    assert set(drawn["no_pose"].ids) == {"East", "Pile", "Crate"}
    assert _colour_pixels(tmp_path / "n.png", drawn["no_pose"].box, EXPLAIN_COLOURS["no_pose"]) > 30


def test_unsolvable_task_lists_the_learnt_facts(tmp_path: Path) -> None:
    """The barrel's hazard closes the only road and goal-objects mode may not inspect it: the motion
    level learns that no motion reaches East, and the task planner then proves there is no plan
    (not `blocked`: inspecting the barrel would open the road)."""
    from test_solve import alley_scene

    prob = Problem(scene=alley_scene(), robot=Robot(start=(3.0, 3.0, 0.0)), goal="(VisitedPlace East)", suspicious={"Barrel": 2.0})
    plan = solve(prob, SolveOptions(objects="goal", time_limit=60.0)).plan
    assert plan.status == "infeasible"
    assert [r.kind for r in plan.explanation] == ["unsolvable_task"]
    (why,) = plan.explanation
    assert "East" in why.places and any("East" in f for f in why.facts)
    (drawn,) = render(prob.scene, tmp_path / "u.png", problem=prob, plan=plan).explained
    assert drawn.kind == "unsolvable_task" and set(why.places) <= set(drawn.ids)
    assert _colour_pixels(tmp_path / "u.png", drawn.box, EXPLAIN_COLOURS["unsolvable_task"]) > 30


def test_timeout_says_what_was_being_done_and_on_which_clause() -> None:
    plan = solve(crate_problem("(VisitedPlace P2_2)"), SolveOptions(time_limit=1e-6)).plan
    assert plan.status == "timeout"
    (why,) = plan.explanation
    assert isinstance(why, Timeout) and why.clause == 0 and why.doing.startswith("compiling task 1")



def test_solve_prints_the_reasons_under_its_message(tmp_path: Path) -> None:
    problem_file = _files(tmp_path)
    r = _sgplan("solve", str(problem_file), "-o", "plan.json", cwd=tmp_path)
    assert r.returncode == 5, r.stderr
    lines = r.stderr.splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip().startswith("cut: clause 0:"))
    assert "P1_0, P1_1, P1_2" in lines[at] and "P2_1" in lines[at]
    assert lines[at + 1].strip().startswith("covered: P0_2") and "Crate" in lines[at + 1]
    assert lines[at - 1].startswith("sgplan: error: no plan")  # right under the one-line message, said once
    assert sum("no goal clause can hold" in line for line in lines) == 1
    assert [r.kind for r in load_plan(tmp_path / "plan.json").explanation] == ["cut", "covered"]


def test_every_sampled_goal_that_is_not_solved_says_why() -> None:
    """Sampled visit/avoid goals on the crate grid, some cut off, some covered, some too slow for
    their time limit: each plan is solved and valid, or carries a reason of a kind that fits its status."""
    from sgplan.bench.sampler import sample_goal
    from sgplan.goals import format_goal
    from sgplan.verify import verify_plan

    base = crate_problem()
    statuses = set()
    for seed in range(10):
        goal = format_goal(sample_goal(base.scene, {}, "P0_0", 2, 3, seed, kinds=("visit", "avoid")))
        prob = Problem(scene=base.scene, robot=base.robot, goal=goal)
        plan = solve(prob, SolveOptions(time_limit=0.5 if seed % 3 == 2 else 30.0, seed=seed)).plan
        statuses.add(plan.status)
        if plan.status == "solved":
            assert verify_plan(plan, prob).valid
            continue
        assert plan.explanation, (goal, plan.message)
        kinds = {r.kind for r in plan.explanation}
        assert ("timeout" in kinds) == (plan.status == "timeout"), (goal, kinds)
    assert {"solved", "infeasible"} <= statuses  # the sample did reach both


def test_covered_on_the_real_apartment_names_objects_that_do_fill_the_place(tmp_path: Path) -> None:
    """Place p4187 of the uHumans2 apartment: the robot (0.2 m) fits nowhere in it. The solve says
    so before planning, and the objects it names fill the place by an independent shapely check."""
    import shapely

    from sgplan.load import load_any

    scene = load_any(Path(__file__).resolve().parent / "data" / "real" / "uhumans_apartment_places3d.json")[0]
    prob = Problem(scene=scene, robot=Robot(start=(-10.3005, -6.4634, 0.0), radius=0.2), goal="(VisitedPlace p4187)")
    plan = solve(prob, SolveOptions(time_limit=30.0)).plan
    assert plan.status == "infeasible" and plan.stats["planner_calls"] == 0
    (why,) = plan.explanation
    assert isinstance(why, Covered) and why.place == "p4187" and why.objects and not why.mesh
    fill = shapely.union_all([scene.object(o).outline_at().buffer(prob.robot.radius) for o in why.objects])
    assert scene.place("p4187").polygon.difference(fill).area < 1e-3
    (drawn,) = render(scene, tmp_path / "apt.png", problem=prob, plan=plan).explained
    assert set(drawn.ids) == {"p4187", *why.objects}
    assert _colour_pixels(tmp_path / "apt.png", drawn.box, EXPLAIN_COLOURS["covered"]) > 10
