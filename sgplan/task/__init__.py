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
from sgplan.task.skeletons import enumerate_skeletons, forbid_plans, iter_skeletons

__all__ = [
    "GroundAction",
    "PlannerConfig",
    "PlannerResult",
    "PlannerStatus",
    "enumerate_skeletons",
    "forbid_plans",
    "iter_skeletons",
    "locate_driver",
    "parse_plan",
    "run_fast_downward",
]
