"""`sgplan.task.skeletons`: skeleton enumeration with real planner calls, each skeleton valid on
the ORIGINAL task (unified_planning's PlanValidator)."""

from __future__ import annotations

import logging

import pytest
from task_helpers import mv, pddl, validate

from sgplan.errors import InputError, PlannerError
from sgplan.task import (
    GroundAction,
    PlannerConfig,
    PlannerStatus,
    enumerate_skeletons,
    forbid_plans,
    iter_skeletons,
)

# --- skeleton enumeration --------------------------------------------------------------------


def test_enumerate_k_distinct_skeletons_valid_on_the_original_task():
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    skeletons = enumerate_skeletons(dom, prob, 4)
    assert len(skeletons) == 4 and len(set(skeletons)) == 4
    for plan in skeletons:
        assert validate(dom, prob, plan) == "VALID"


def test_optimal_enumeration_gives_the_cheapest_skeletons_first():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    skeletons = enumerate_skeletons(dom, prob, 3, PlannerConfig(search="astar(blind())"))
    assert set(skeletons[:2]) == {(mv("a", "b"), mv("b", "c")), (mv("a", "c"), mv("c", "b"))}
    assert len(skeletons[2]) == 3
    for plan in skeletons:
        assert validate(dom, prob, plan) == "VALID"


def test_iteration_is_lazy_and_ends_when_no_plan_is_left(caplog):
    dom, prob = pddl("once-domain.pddl"), pddl("once-three.pddl")
    with caplog.at_level(logging.INFO, logger="sgplan.task.fd"):
        it = iter_skeletons(dom, prob, max_skeletons=10)
        assert not caplog.records  # nothing runs before the first next()
        first = next(it)
        assert len(caplog.records) == 1
        rest = list(it)
    results = [first, *rest]
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 3 + [PlannerStatus.UNSOLVABLE]
    assert {r.plan for r in results[:3]} == {
        (GroundAction("go", ("a", "c")),),
        (GroundAction("go", ("a", "b")), GroundAction("go", ("b", "c"))),
        (GroundAction("go", ("a", "c")), GroundAction("go", ("c", "b"))),
    }
    assert enumerate_skeletons(dom, prob, 10) == [r.plan for r in results[:3]]


def test_untyped_parameters_cannot_take_the_compilation_s_constants():
    dom, prob = pddl("mark-domain.pddl"), pddl("mark-two.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=10))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 3 + [PlannerStatus.UNSOLVABLE]
    assert {r.plan for r in results[:3]} == {
        (GroundAction("mark", ("a",)),),
        (GroundAction("mark", ("a",)), GroundAction("mark", ("b",))),
        (GroundAction("mark", ("b",)), GroundAction("mark", ("a",))),
    }


def test_many_forbidden_plans_stay_fast():
    # Regression: one nullary fact per step made FD's invariant synthesis explode (15 s for
    # two forbidden plans here); one marker predicate per plan keeps it linear.
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=8))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 8
    assert max(r.wall_time for r in results) < 5.0
    assert len({r.plan for r in results}) == 8


def test_iteration_stops_at_max_skeletons():
    results = list(iter_skeletons(pddl("visit-domain.pddl"), pddl("visit-or.pddl"), max_skeletons=2))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 2


def test_enumeration_raises_when_the_planner_fails():
    with pytest.raises(PlannerError, match="unsupported"):
        enumerate_skeletons(
            pddl("visit-domain.pddl"), pddl("visit-or.pddl"), 2, PlannerConfig(search="astar(lmcut())")
        )


def test_enumeration_returns_what_it_found_when_time_runs_out():
    plans = enumerate_skeletons(pddl("counter-domain.pddl"), pddl("counter-40.pddl"), 3, PlannerConfig(time_limit=1))
    assert plans == []


# --- skeletons distinct as action sets ---------------------------------------------------------


def test_action_set_skeletons_are_valid_and_never_repeat_an_earlier_one_with_a_detour():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=10, distinct="actions"))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 4 + [PlannerStatus.UNSOLVABLE]
    skeletons = [r.plan for r in results[:4]]
    assert {frozenset(s) for s in skeletons} == {
        frozenset({mv("a", "c")}), frozenset({mv("a", "d")}),
        frozenset({mv("a", "b"), mv("b", "c")}), frozenset({mv("a", "b"), mv("b", "d")}),
    }
    for i, plan in enumerate(skeletons):
        assert validate(dom, prob, plan) == "VALID"
        assert not any(set(earlier) <= set(plan) for earlier in skeletons[:i])


def test_on_a_line_every_other_plan_is_the_first_plus_detours():
    # Plan forbidding alone returns the first tour plus back-and-forth loops; as action sets
    # there is exactly one skeleton, and the planner proves there is no other.
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    by_plan = enumerate_skeletons(dom, prob, 3)
    assert all(set(by_plan[0]) <= set(p) for p in by_plan[1:])
    results = list(iter_skeletons(dom, prob, max_skeletons=3, distinct="actions"))
    assert [r.status for r in results] == [PlannerStatus.SOLVED, PlannerStatus.UNSOLVABLE]
    assert results[0].plan == by_plan[0]


def test_forbidden_action_sets_pass_a_strict_pddl_parser(tmp_path):
    import pddl as strict

    # A problem that states its requirements (as sgplan's do) gets the disjunctive goal's too.
    dom = pddl("visit-domain.pddl")
    prob = pddl("visit-two.pddl").replace("(:domain visit)", "(:domain visit) (:requirements :strips :typing)")
    fdom, fprob = forbid_plans(dom, prob, [(mv("a", "c"),), (mv("a", "b"), mv("b", "d"))], distinct="actions")
    (tmp_path / "d.pddl").write_text(fdom)
    (tmp_path / "p.pddl").write_text(fprob)
    strict.parse_domain(tmp_path / "d.pddl")
    strict.parse_problem(tmp_path / "p.pddl")
    assert validate(fdom, fprob, (mv("a", "b"), mv("b", "c"))) == "VALID"
    assert validate(fdom, fprob, (mv("a", "b"), mv("b", "a"), mv("a", "c"), mv("c", "b"))) == "INVALID"  # all of plan 0
    assert validate(fdom, fprob, (mv("a", "b"), mv("b", "d"), mv("d", "c"))) == "INVALID"  # all of plan 1
    assert validate(fdom, fprob, (mv("a", "d"), mv("d", "b"), mv("b", "c"))) == "VALID"


def test_unknown_distinct_mode_is_an_input_error():
    with pytest.raises(InputError, match="distinct"):
        forbid_plans(pddl("visit-domain.pddl"), pddl("visit-or.pddl"), [(mv("a", "c"),)], distinct="places")
