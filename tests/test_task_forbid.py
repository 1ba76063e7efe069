"""`sgplan.task.forbid`: plan forbidding compiled into PDDL; the forbidden task solved by the
real planner and checked by a strict PDDL parser and unified_planning's validator."""

from __future__ import annotations

import pytest
from task_helpers import mv, pddl, validate

from sgplan.errors import InputError
from sgplan.task import (
    GroundAction,
    PlannerStatus,
    forbid_plans,
    run_fast_downward,
)

# --- plan forbidding -------------------------------------------------------------------------


def test_forbidding_a_plan_makes_the_planner_find_another():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    first = run_fast_downward(dom, prob).plan
    assert first is not None
    fdom, fprob = forbid_plans(dom, prob, [first])
    second = run_fast_downward(fdom, fprob)
    assert second.status is PlannerStatus.SOLVED and second.plan != first
    # The compiled task parses with unified_planning, which agrees that the forbidden plan is no
    # longer a plan while the new plan is one, of the compiled and of the original task.
    assert validate(fdom, fprob, first) == "INVALID"
    assert validate(fdom, fprob, second.plan) == "VALID"
    assert validate(dom, prob, second.plan) == "VALID"


def test_forbidden_task_passes_a_strict_pddl_parser(tmp_path):
    import pddl as strict

    fdom, fprob = forbid_plans(
        pddl("inspect-domain.pddl"), pddl("inspect-line.pddl"),
        [run_fast_downward(pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")).plan],
    )
    (tmp_path / "d.pddl").write_text(fdom)
    (tmp_path / "p.pddl").write_text(fprob)
    domain = strict.parse_domain(tmp_path / "d.pddl")
    problem = strict.parse_problem(tmp_path / "p.pddl")
    # The plan's objects moved to the domain's constants; home stays a constant, o1 and the
    # places the plan names leave the problem's objects.
    names = {c.name for c in domain.constants}
    assert {"home", "p1", "p2", "p3", "o1"} <= names
    assert {o.name for o in problem.objects} == set()


def test_longer_plan_with_the_forbidden_prefix_counts_as_new():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    pi = (mv("a", "b"), mv("b", "c"))
    fdom, fprob = forbid_plans(dom, prob, [pi])
    assert validate(fdom, fprob, pi) == "INVALID"
    assert validate(fdom, fprob, (*pi, mv("c", "a"))) == "VALID"
    assert validate(fdom, fprob, pi[:1]) == "INVALID"  # not a plan of the original either
    assert validate(fdom, fprob, (mv("a", "c"), mv("c", "b"))) == "VALID"


def test_forbidding_handles_mixed_case_objects():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-upper.pddl")
    fdom, fprob = forbid_plans(dom, prob, [(mv("p0", "p2"),)])
    r = run_fast_downward(fdom, fprob)
    assert r.status is PlannerStatus.SOLVED and r.plan != (mv("p0", "p2"),)
    assert validate(dom, prob, r.plan) == "VALID"


def test_forbidding_adds_an_effect_to_actions_without_one():
    dom, prob = pddl("noeffect-domain.pddl"), pddl("visit-two.pddl")
    fdom, fprob = forbid_plans(dom, prob, [(mv("a", "b"), mv("b", "c"))])
    r = run_fast_downward(fdom, fprob)  # FD rejected the original domain (no :effect)
    assert r.status is PlannerStatus.SOLVED, r.message
    assert r.plan != (mv("a", "b"), mv("b", "c"))


def test_forbidding_the_empty_plan():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-done.pddl")
    fdom, fprob = forbid_plans(dom, prob, [()])
    r = run_fast_downward(fdom, fprob)
    assert r.status is PlannerStatus.SOLVED and r.plan is not None and len(r.plan) >= 1


def test_forbidding_nothing_leaves_the_task_unchanged():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    assert forbid_plans(dom, prob, []) == (dom, prob)


@pytest.mark.parametrize(
    "plan, match",
    [
        ((GroundAction("fly", ("a", "b")),), "no action schema"),
        ((GroundAction("move-relaxed", ("a",)),), "arguments"),
        ((mv("a", "zz"),), "no object"),
    ],
)
def test_forbidding_a_plan_the_task_cannot_have_is_an_input_error(plan, match):
    with pytest.raises(InputError, match=match):
        forbid_plans(pddl("visit-domain.pddl"), pddl("visit-two.pddl"), [plan])
