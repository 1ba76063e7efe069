"""`sgplan.task.model`: the PDDL task parsed once and the plan check every planner answer goes
through (an unknown action or object, a wrong arity, an argument of the wrong type)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from task_helpers import mv, pddl

from sgplan.errors import InputError
from sgplan.task import GroundAction, run_fast_downward
from sgplan.task.model import objects_only, parse_task, plan_violation

TYPED_DOMAIN = """(define (domain typed) (:requirements :typing)
  (:types room - place robot)
  (:predicates (at ?r - robot ?p - place))
  (:action go :parameters (?r - robot ?to - place) :precondition (and) :effect (at ?r ?to)))"""
TYPED_PROBLEM = """(define (problem t) (:domain typed) (:objects r1 - robot k1 - room p1 - place)
  (:init) (:goal (at r1 k1)))"""


def test_the_planner_s_plans_pass_the_check() -> None:
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    plan = run_fast_downward(dom, prob).plan
    assert plan and plan_violation(parse_task(dom, prob), plan) is None


@pytest.mark.parametrize("plan, why", [
    ([GroundAction("fly", ("a", "b"))], "no action schema 'fly'"),
    ([mv("a", "b"), GroundAction("move-relaxed", ("b",))], "step 2 (move-relaxed b): 1 arguments, move-relaxed takes 2"),
    ([mv("a", "z")], "no object 'z'"),
])
def test_a_step_the_task_cannot_have_is_named(plan: list[GroundAction], why: str) -> None:
    task = parse_task(pddl("visit-domain.pddl"), pddl("visit-two.pddl"))
    found = plan_violation(task, plan)
    assert found is not None and why in found


def test_names_are_case_insensitive_and_types_follow_their_parents() -> None:
    task = parse_task(TYPED_DOMAIN, TYPED_PROBLEM)
    assert plan_violation(task, [GroundAction("GO", ("R1", "K1"))]) is None  # a room is a place
    assert plan_violation(task, [GroundAction("go", ("r1", "p1"))]) is None
    assert "k1 cannot be the ?r of go" in (plan_violation(task, [GroundAction("go", ("k1", "p1"))]) or "")


def test_a_malformed_task_is_an_input_error() -> None:
    with pytest.raises(InputError):
        parse_task("(define (problem x))", pddl("visit-two.pddl"))


@settings(max_examples=30)
@given(st.lists(st.sampled_from(["a", "b", "c", "d", "e"]), min_size=2, max_size=6))
def test_objects_only_keeps_what_the_check_needs(route: list[str]) -> None:
    """The check gives the same verdict on the problem reduced to its objects (a problem whose
    text starts with a comment is kept whole: the comment could hide a parenthesis)."""
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl").split("\n", 1)[1]
    plan = [mv(a, b) for a, b in zip(route, route[1:])]
    full, reduced = parse_task(dom, prob), parse_task(dom, objects_only(prob))
    assert plan_violation(full, plan) == plan_violation(reduced, plan)
    assert "(:init" not in objects_only(prob) and objects_only(pddl("visit-two.pddl")) == pddl("visit-two.pddl")
