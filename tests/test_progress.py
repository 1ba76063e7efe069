"""Progress in the problem (`"progress"`), goal semantics over the whole history, and
`sgplan progress`: through the command line, on the shipped alley and a small retrieval scene."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.cli import cli
from sgplan.plan import Plan, load_plan
from sgplan.problem import Problem, Progress, load_problem
from sgplan.progress import advance
from sgplan.solve import SolveOptions, solve
from sgplan.verify import verify_plan
from scenes import rect

ROOT = Path(__file__).resolve().parents[1]
ALLEY = ROOT / "problems" / "alley.problem.json"

# Room A (start), a corridor C to room B, a store room D above A; box M in A is movable.
CORRIDOR = {
    "format": "sgplan-scene/1", "name": "corridor",
    "places": [{"id": "A", "polygon": rect(0, 0, 4, 4)}, {"id": "C", "polygon": rect(4, 1.5, 8, 2.5)},
               {"id": "B", "polygon": rect(8, 0, 12, 4)}, {"id": "D", "polygon": rect(0, 4, 4, 8)}],
    "edges": [["A", "C"], ["C", "B"], ["A", "D"]],
    "objects": [{"id": "M", "label": "box", "position": [3, 3, 0], "radius": 0.2, "place": "A"},
                {"id": "N", "label": "box", "position": [10, 3, 0], "radius": 0.2, "place": "B"}],
}


def sgplan(*args: str) -> Any:
    r = CliRunner().invoke(cli, [str(a) for a in args])
    return r


def alley(tmp_path: Path, name: str = "p.json", **changes: Any) -> Path:
    data = json.loads(ALLEY.read_text())
    data["scene"] = str(ALLEY.parent / data["scene"])
    data.update(changes)
    out = tmp_path / name
    out.write_text(json.dumps(data))
    return out


def corridor(tmp_path: Path, goal: str, progress: dict[str, Any] | None = None, start: list[float] | None = None) -> Path:
    (tmp_path / "corridor.scene.json").write_text(json.dumps(CORRIDOR))
    data: dict[str, Any] = {"format": "sgplan-problem/1", "scene": "corridor.scene.json", "domain": "retrieval",
                            "movable": ["M", "N"], "robot": {"start": start or [1, 1, 0], "radius": 0.3, "reach": 1.0},
                            "goal": goal}
    if progress is not None:
        data["progress"] = progress
    out = tmp_path / "c.problem.json"
    out.write_text(json.dumps(data))
    return out


def solved(tmp_path: Path, problem: Path, name: str = "plan.json") -> dict[str, Any]:
    r = sgplan("solve", problem, "-o", tmp_path / name)
    assert r.exit_code == 0, r.output
    assert sgplan("validate", tmp_path / name, problem).exit_code == 0
    return json.loads((tmp_path / name).read_text())


def test_an_inspected_object_is_no_hazard_and_needs_no_inspection(tmp_path: Path) -> None:
    plan = solved(tmp_path, alley(tmp_path, progress={"inspected": ["O0"]}))
    assert [m["type"] for m in plan["motion"]] == ["FollowPath"]  # straight through the barrel's hazard
    # the same plan without the progress enters the hazard: the verifier reads the progress
    r = sgplan("validate", tmp_path / "plan.json", ALLEY)
    assert r.exit_code == 1 and "hazard of un-inspected object 'O0'" in r.output


def test_a_goal_already_met_by_the_history_needs_nothing(tmp_path: Path) -> None:
    plan = solved(tmp_path, alley(tmp_path, progress={"visited": ["P36"]}))
    assert plan["motion"] == [] and plan["stats"]["planner_calls"] == 0


def test_a_visited_place_the_goal_avoids_is_violated_for_good(tmp_path: Path) -> None:
    goal = "(or (and (VisitedPlace P36) (not (VisitedPlace P5))) (and (VisitedPlace P20) (not (VisitedPlace P6))))"
    p = alley(tmp_path, goal=goal, progress={"visited": ["P5", "P6"]})
    r = sgplan("solve", p, "-o", tmp_path / "plan.json")
    assert r.exit_code == 5, r.output
    plan = json.loads((tmp_path / "plan.json").read_text())
    violated = [e for e in plan["explanation"] if e["kind"] == "violated"]
    assert {(e["clause"], e["place"]) for e in violated} == {(0, "P5"), (1, "P6")}
    assert plan["stats"]["planner_calls"] == 0
    # one clause left: solved, and the plan avoids nothing it need not
    p = alley(tmp_path, "q.json", goal=goal, progress={"visited": ["P5"]})
    plan = solved(tmp_path, p)
    assert load_plan(tmp_path / "plan.json").status == "solved"


@pytest.mark.parametrize("progress, words", [
    ({"visited": ["P99", "P1"], "inspected": ["X"]}, ["place 'P99'", "object 'X'"]),
    ({"holding": "O1"}, ["'O1'", "not a movable object"]),
    ({"placed": {"O0": ["a", 1]}}, ["expected a number"]),
    ({"placed": {"O0": [1]}}, ["[x, y]"]),
    ({"reported": "yes"}, ["reported"]),
    ({"seen": []}, ["unknown key 'seen'"]),
    (["P1"], ["progress must be an object"]),
])
def test_bad_progress_is_one_line_exit_2(tmp_path: Path, progress: Any, words: list[str]) -> None:
    r = sgplan("solve", alley(tmp_path, progress=progress), "-o", tmp_path / "plan.json")
    assert r.exit_code == 2, r.output
    line = r.output.strip().splitlines()[-1]
    assert line.startswith("sgplan: error: ") and all(w in line for w in words), line
    assert not (tmp_path / "plan.json").exists()


def test_a_held_object_starts_in_the_hand(tmp_path: Path) -> None:
    p = corridor(tmp_path, "(ObjectAtPlace M B)", {"holding": "M"}, start=[9, 1, 0])
    plan = solved(tmp_path, p)
    steps = [m["type"] for m in plan["motion"] if m["type"] != "FollowPath"]
    assert steps == ["Place"]  # no Pick: the hand is full from the start
    # and the hand is full: a plan that picks something first is invalid
    pick_first = {**plan, "motion": [{"type": "Pick", "object": "N"}, *plan["motion"]]}
    (tmp_path / "bad.json").write_text(json.dumps(pick_first))
    r = sgplan("validate", tmp_path / "bad.json", p)
    assert r.exit_code == 1 and "already holds 'M'" in r.output


def test_a_placed_object_stands_where_it_was_put(tmp_path: Path) -> None:
    p = corridor(tmp_path, "(and (ObjectAtPlace M D) (VisitedPlace B))", {"placed": {"M": [2, 6]}, "visited": ["D"]})
    plan = solved(tmp_path, p)
    assert [m["type"] for m in plan["motion"] if m["type"] != "FollowPath"] == []  # M is in D already
    # where it stands it is an obstacle: the start cannot be on it
    q = corridor(tmp_path, "(VisitedPlace B)", {"placed": {"M": [1, 1]}})
    r = sgplan("solve", q, "-o", tmp_path / "x.json")
    assert r.exit_code == 2 and "collides with object 'M'" in r.output


def test_a_report_already_made_holds(tmp_path: Path) -> None:
    p = alley(tmp_path, goal="(and (Reported) (VisitedPlace P0))", home=["P30"], progress={"reported": True})
    plan = solved(tmp_path, p)
    assert plan["motion"] == []


def test_progress_is_written_back_by_the_problem_writer(tmp_path: Path) -> None:
    p = corridor(tmp_path, "(ObjectAtPlace M B)", {"holding": "M", "visited": ["C"]}, start=[9, 1, 0])
    r = sgplan("progress", tmp_path / "none.json", p, "--done", "0", "-o", tmp_path / "out.json")
    assert r.exit_code == 2  # a missing plan file is bad input
    (tmp_path / "empty.plan.json").write_text(json.dumps({"format": "sgplan-plan/1", "status": "solved"}))
    r = sgplan("progress", tmp_path / "empty.plan.json", p, "--done", "0", "-o", tmp_path / "out.json")
    assert r.exit_code == 0, r.output
    out = json.loads((tmp_path / "out.json").read_text())
    assert out["progress"] == {"visited": ["C", "B"], "inspected": [], "holding": "M", "placed": {}, "reported": False}
    assert load_problem(tmp_path / "out.json").progress == Progress(visited=("C", "B"), holding="M")


def test_progress_done_out_of_range_is_exit_2(tmp_path: Path) -> None:
    plan = solved(tmp_path, ALLEY)
    n = len(plan["motion"])
    for k in ("-1", str(n + 1)):
        r = sgplan("progress", tmp_path / "plan.json", ALLEY, "--done", k, "-o", tmp_path / "out.json")
        assert r.exit_code == 2 and f"from 0 to {n}" in r.output, r.output
    assert not (tmp_path / "out.json").exists()


def test_progress_then_solve_the_rest_round_trip(tmp_path: Path) -> None:
    plan = solved(tmp_path, ALLEY)
    for k in range(len(plan["motion"]) + 1):
        out = tmp_path / f"rest{k}.problem.json"
        r = sgplan("progress", tmp_path / "plan.json", ALLEY, "--done", str(k), "-o", out)
        assert r.exit_code == 0, r.output
        rest = solved(tmp_path, out, f"rest{k}.plan.json")  # each part validates
        whole = {**plan, "motion": plan["motion"][:k] + rest["motion"]}
        (tmp_path / "whole.json").write_text(json.dumps(whole))
        r = sgplan("validate", tmp_path / "whole.json", ALLEY)  # the concatenation meets the goal
        assert r.exit_code == 0, (k, r.output)


def test_progress_at_sets_the_start(tmp_path: Path) -> None:
    solved(tmp_path, ALLEY)
    r = sgplan("progress", tmp_path / "plan.json", ALLEY, "--done", "0", "--at", "1.5,1.5", "-o", tmp_path / "out.json")
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "out.json").read_text())["robot"]["start"][:2] == [1.5, 1.5]
    r = sgplan("progress", tmp_path / "plan.json", ALLEY, "--done", "0", "--at", "500,500", "-o", tmp_path / "out.json")
    assert r.exit_code == 2 and "outside every traversable place" in r.output


@pytest.fixture(scope="module")
def alley_problem() -> Problem:
    return load_problem(ALLEY)


@settings(max_examples=8)
@given(visited=st.sets(st.sampled_from([f"P{i}" for i in range(37)]), max_size=6), inspected=st.booleans(),
       k=st.integers(0, 3), at=st.sampled_from([None, (1.5, 1.0), (3.0, 1.0)]))
def test_solve_from_progress_plans_verify(alley_problem: Problem, visited: set[str], inspected: bool, k: int,
                                          at: tuple[float, float] | None) -> None:
    from dataclasses import replace

    base = replace(alley_problem, progress=Progress(visited=tuple(sorted(visited)), inspected=("O0",) if inspected else ()))
    first = solve(base, SolveOptions(time_limit=30)).plan
    assert first.status == "solved"
    k = min(k, len(first.motion))
    rest_problem = advance(base, first, k, at if k == 0 else None)
    rest = solve(rest_problem, SolveOptions(time_limit=30)).plan
    assert rest.status == "solved"
    assert verify_plan(rest, rest_problem).valid
    if k or at is None:
        whole = Plan("solved", first.actions, first.motion[:k] + rest.motion)
        assert verify_plan(whole, base).valid
