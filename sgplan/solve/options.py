"""`SolveOptions`: what a solve may be asked to do differently (encoding, objects, limits,
search, sampling, OMPL), one frozen dataclass with the defaults the command line shows."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sgplan.choices import OBJECT_MODES

__all__ = ["OBJECT_MODES", "SolveOptions"]


@dataclass(frozen=True)
class SolveOptions:
    encoding: str = "relaxed"  # relaxed | direct | auto (sgplan.solve.auto chooses before planning)
    objects: str | tuple[str, ...] = "incremental"  # a mode or an explicit id list
    time_limit: float = 60.0
    seed: int = 0
    search: str = "cost"  # cost | fast | a Fast Downward alias or --search string (sgplan.task.search)
    planner_time_limit: float = 30.0  # per Fast Downward call, capped by what is left of time_limit
    max_skeletons: int = 5  # per compiled task, before giving up on it
    width: int = 32  # alternatives of the goal's `or`s (in all) the first task plans with, the nearest (sgplan.solve.narrow)
    distinct: str = "actions"  # how skeletons of one task differ (sgplan.task.DISTINCT)
    samples: int = 3  # per optimistic pose, first try
    max_samples: int = 12  # adaptive: doubled up to this before a skeleton's motions are given up
    motion_budget: int = 60
    ompl_time: float = 1.0
    state_space: str = "rv2"
    driver: Path | None = None  # Fast Downward driver; None: the one from up-fast-downward
