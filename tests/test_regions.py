"""Region goals on a Hydra graph with rooms: (VisitedRegion R) and (ObjectInRegion O R) expand
over the room's places before compiling, and Remark 1 prunes the expansion."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from sgplan.compile import compile_problem
from sgplan.errors import GoalError
from sgplan.goals import Atom, Or, expand_regions, parse_goal, read_goal
from sgplan.problem import load_problem
from sgplan.solve import SolveOptions, solve
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def b45():  # type: ignore[no-untyped-def]
    return load_problem(ROOT / "problems" / "b45.problem.json")


def room(problem, rid: str) -> list[str]:  # type: ignore[no-untyped-def]
    return [p.id for p in problem.scene.places if p.region == rid]


def test_region_atoms_expand_over_the_rooms_places(b45) -> None:  # type: ignore[no-untyped-def]
    r3 = room(b45, "R3")
    assert len(r3) > 1
    assert expand_regions(parse_goal("(VisitedRegion R3)"), b45.scene) == Or(tuple(Atom("VisitedPlace", (p,)) for p in r3))
    got = expand_regions(parse_goal("(ObjectInRegion O27 R3)"), b45.scene)
    assert got == Or(tuple(Atom("ObjectAtPlace", ("O27", p)) for p in r3))


def test_unknown_region_is_a_goal_error(b45) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(GoalError, match="unknown region id 'R99'"):
        read_goal("(VisitedRegion R99)", b45.scene)


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_visited_region_on_a_hydra_graph_with_rooms(b45, encoding: str) -> None:  # type: ignore[no-untyped-def]
    p = replace(b45, goal="(VisitedRegion R3)")
    r = solve(p, SolveOptions(encoding=encoding, time_limit=60))
    assert r.plan.status == "solved", r.plan.message
    v = verify_plan(r.plan, p)
    assert v.valid and set(v.visited) & set(room(b45, "R3"))


def test_avoided_region_is_pruned_by_remark_1_and_never_entered(b45) -> None:  # type: ignore[no-untyped-def]
    p = replace(b45, goal="(and (VisitedRegion R4) (not (VisitedRegion R3)))")
    task = compile_problem(p)
    assert set(task.dropped_places) == set(room(b45, "R3"))
    assert set(room(b45, "R4")) <= set(task.places)
    r = solve(p, SolveOptions(time_limit=60))
    assert r.plan.status == "solved", r.plan.message
    v = verify_plan(r.plan, p)
    assert v.valid and not set(v.visited) & set(room(b45, "R3"))


def test_object_in_region_moves_the_object_into_the_room(b45) -> None:  # type: ignore[no-untyped-def]
    p = load_problem(ROOT / "problems" / "b45-retrieval.problem.json")
    p = replace(p, goal="(and (ObjectInRegion O27 R1) (not (VisitedRegion R3)))")
    r = solve(p, SolveOptions(time_limit=60))
    assert r.plan.status == "solved", r.plan.message
    v = verify_plan(r.plan, p)
    assert v.valid and not set(v.visited) & set(room(b45, "R3"))
    placed = [m for m in r.plan.motion if getattr(m, "type", "") == "Place"]
    assert placed and placed[-1].object == "O27"
    assert p.scene.place_at(*placed[-1].position).region == "R1"  # type: ignore[union-attr]
