"""The one exception hierarchy of sgplan.

Library code raises these; only the CLI turns them into exit codes (`EXIT_CODES`): 1 an invalid
plan, 2 bad input, 3 an external tool that is missing or failed, 4 a time limit, 5 an infeasible
problem, 6 an internal error (a bug in sgplan: any exception that is not one of these).
"""

from __future__ import annotations

EXIT_INTERNAL = 6  # an exception outside this hierarchy: a bug, never the user's input


class SgplanError(Exception):
    """Base of every error sgplan reports to a user (raise a subclass: the base is no category).
    `details` are lines the CLI prints under the one-line message (an infeasible plan's reasons)."""

    exit_code = EXIT_INTERNAL

    def __init__(self, message: str = "", *, details: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.details = details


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


class InternalError(SgplanError):
    """A bug in sgplan that another process met (a batch worker): reported here, exit 6."""

    exit_code = EXIT_INTERNAL


class BatchUnsolved(SgplanError):
    """Some goals of a batch were not solved: the exit code is the largest their lines gave."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


EXIT_CODES = {
    0: "success (solved / valid)",
    1: "plan invalid (validate)",
    2: "bad input: missing or malformed file, unknown id, invalid goal or option",
    3: "external planner missing, crashed, or its output unreadable",
    4: "time limit reached",
    5: "problem infeasible: no plan exists within the search budget",
    EXIT_INTERNAL: "internal error (a bug in sgplan; -vv shows the traceback)",
}

#: The exit code of each plan status, as `sgplan solve` exits on it: a batch line's and a bench
#: trial's code come from here.
STATUS_EXIT_CODES = {"solved": 0, "timeout": PlannerTimeout.exit_code, "infeasible": Infeasible.exit_code}


def status_exit_code(status: str) -> int:
    """The exit code of a plan status; a status outside the table (a solve makes none) is a bug."""
    return STATUS_EXIT_CODES.get(status, EXIT_INTERNAL)
