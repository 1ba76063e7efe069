"""Task level: run Fast Downward on PDDL text and enumerate plan skeletons."""

from sgplan.task.fd import (
    GroundAction,
    PlannerConfig,
    PlannerResult,
    PlannerStatus,
    locate_driver,
    parse_plan,
    run_fast_downward,
)
from sgplan.task.runner import TaskPlanner
from sgplan.task.skeletons import DISTINCT, enumerate_skeletons, forbid_plans, iter_skeletons

__all__ = [
    "DISTINCT",
    "GroundAction",
    "PlannerConfig",
    "PlannerResult",
    "PlannerStatus",
    "TaskPlanner",
    "enumerate_skeletons",
    "forbid_plans",
    "iter_skeletons",
    "locate_driver",
    "parse_plan",
    "run_fast_downward",
]
