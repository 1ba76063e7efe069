"""Helpers of the task-level tests: the PDDL test data and an independent plan validator
(unified_planning's PlanValidator)."""

from __future__ import annotations

import shlex
from pathlib import Path

from sgplan.task import GroundAction, PlannerResult

DATA = Path(__file__).parent / "data" / "pddl"


def pddl(name: str) -> str:
    return (DATA / name).read_text()


def with_all_costs(up_problem):  # type: ignore[no-untyped-def]
    """The problem with 0 wherever the PDDL leaves a cost function undefined. sgplan's tasks give
    MoveCost only where a move can happen (a direct task: along its Motion facts; a cost for every
    pair of poses would be quadratic in the places); unified_planning's validators refuse any
    undefined numeric fluent, and whether a plan is valid does not depend on its costs."""
    import itertools

    defined = up_problem.explicit_initial_values
    for f in (f for f in up_problem.fluents if f.type.is_int_type() or f.type.is_real_type()):
        domains = [list(up_problem.objects(p.type)) for p in f.signature]
        for args in itertools.product(*domains):
            if f(*args) not in defined:
                up_problem.set_initial_value(f(*args), 0)
    return up_problem


def validate(domain: str, problem: str, plan) -> str:
    """unified_planning's verdict on a plan: 'VALID' or 'INVALID'."""
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import PlanValidator, get_environment

    get_environment().credits_stream = None
    reader = PDDLReader()
    task = with_all_costs(reader.parse_problem_string(domain, problem))
    parsed = reader.parse_plan_string(task, "".join(f"{a}\n" for a in plan))
    with PlanValidator(problem_kind=task.kind) as validator:
        return validator.validate(task, parsed).status.name


def work_dir(result: PlannerResult) -> Path:
    words = shlex.split(result.commands[0])
    assert words[0] == "cd"
    return Path(words[1])


def mv(a: str, b: str) -> GroundAction:
    return GroundAction("move-relaxed", (a, b))
