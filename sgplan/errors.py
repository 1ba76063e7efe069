"""The one exception hierarchy of sgplan.

Library code raises these; only the CLI turns them into exit codes. Exit codes are grouped:
1 means "the answer is no" (an invalid plan, an infeasible problem), 2 is bad input,
3 an external tool that is missing or failed, 4 a time limit.
"""

from __future__ import annotations


class SgplanError(Exception):
    """Base of every error sgplan reports to a user."""

    exit_code = 1


class InputError(SgplanError):
    """A file, id, option or formula the user gave is malformed or inconsistent."""

    exit_code = 2


class SceneError(InputError):
    """A scene graph file cannot be read or violates the scene model."""


class ProblemError(InputError):
    """A problem file cannot be read or is inconsistent with its scene."""


class GoalError(InputError):
    """A goal formula does not parse or names ids the scene does not have."""


class NormalFormTooLarge(GoalError):
    """A goal's CNF/DNF would exceed the caller's size limit (callers fall back, users never see it)."""


class PlannerError(SgplanError):
    """An external planner is missing, crashed, or produced unreadable output."""

    exit_code = 3


class PlannerTimeout(SgplanError):
    """A time limit was reached."""

    exit_code = 4


class Infeasible(SgplanError):
    """The problem has no plan within the search budget."""

    exit_code = 5


class InvalidPlan(SgplanError):
    """A plan violates the execution semantics."""

    exit_code = 1


EXIT_CODES = {
    0: "success (solved / valid)",
    1: "plan invalid (validate) or unexpected internal error",
    2: "bad input: missing or malformed file, unknown id, invalid goal or option",
    3: "external planner missing, crashed, or its output unreadable",
    4: "time limit reached",
    5: "problem infeasible: no plan exists within the search budget",
}
