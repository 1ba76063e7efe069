"""Skeleton enumeration: a planner call per skeleton, each later one forbidding the earlier ones.

With ``distinct="actions"`` and the worker's own search, ``iter_skeletons`` translates a task
once and forbids the earlier skeletons' action sets on the SAS task (``sgplan.task.sas``), so a
further skeleton costs a search, not a translation. The other cases (``distinct="plans"``, a
driver given with ``--planner``) forbid in the PDDL text (``sgplan.task.forbid``), with the same
meaning of "different".
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace

from sgplan.errors import InputError, PlannerError
from sgplan.task.fd import (
    GroundAction,
    PlannerConfig,
    PlannerResult,
    PlannerStatus,
    run_fast_downward,
    run_search,
)
from sgplan.task.forbid import DISTINCT, forbid, forbid_plans
from sgplan.task.model import PddlTask, objects_only, parse_task, plan_violation
from sgplan.task.runner import TaskPlanner
from sgplan.task.sas import SasTask, leave_out, parse_sas, write_sas
from sgplan.task.sascmd import leave_out_argv

Budget = Callable[[], float]  # seconds left of the caller's overall limit

__all__ = ["DISTINCT", "enumerate_skeletons", "forbid_plans", "iter_skeletons"]


def _capped(config: PlannerConfig, budget: Budget | None) -> PlannerConfig | None:
    """``config`` with its limits capped by what is left of ``budget``; None when nothing is."""
    if budget is None:
        return config
    left = budget()
    if left <= 0:
        return None
    # CPU as the driver counts it, and the wall clock: the overall limit holds either way.
    wall = left if config.wall_limit is None else min(config.wall_limit, left)
    return replace(config, time_limit=min(config.time_limit, left), wall_limit=wall)


_NO_TIME = PlannerResult(PlannerStatus.TIMEOUT, None, None, 0.0, (), None, "no time left for another planner call")


def _checked(task: PddlTask, result: PlannerResult) -> PlannerResult:
    """A plan the task cannot have (an unknown action or object, a missing argument) is an error
    result, not a skeleton."""
    if result.status is PlannerStatus.SOLVED:
        assert result.plan is not None
        why = plan_violation(task, result.plan)
        if why is not None:
            return replace(result, status=PlannerStatus.ERROR, plan=None, message=f"Fast Downward returned a plan the task cannot have: {why}")
    return result


def _staged(run: Callable[[PlannerConfig], PlannerResult], config: PlannerConfig) -> PlannerResult:
    """``config.search``, then ``config.fallback`` if that ran out of its ``cap`` (CPU seconds);
    a plan an optimal search found is marked optimal."""
    if config.fallback is None or config.cap is None:
        result = run(config)
        return replace(result, optimal=config.optimal and result.status is PlannerStatus.SOLVED)
    wall = min(config.wall_limit if config.wall_limit is not None else math.inf, 2 * config.cap + 1)
    first = run(replace(config, time_limit=min(config.time_limit, config.cap), wall_limit=wall))
    if first.status not in (PlannerStatus.TIMEOUT, PlannerStatus.OUT_OF_MEMORY):
        return replace(first, optimal=config.optimal and first.status is PlannerStatus.SOLVED)
    t1 = time.monotonic()
    second = run(replace(config, search=config.fallback, optimal=False, cap=None, fallback=None))
    return replace(second, wall_time=first.wall_time + time.monotonic() - t1, commands=first.commands + second.commands,
                   cpu_time=first.cpu_time + second.cpu_time, time_search=first.time_search + second.time_search,
                   time_translate=first.time_translate + second.time_translate)


def _call(task: PddlTask, domain: str, problem: str, config: PlannerConfig, planner: TaskPlanner, budget: Budget | None,
          keep_sas: bool = False) -> PlannerResult:
    """One planner call on PDDL within what is left of ``budget``."""
    capped = _capped(config, budget)
    if capped is None:
        return _NO_TIME
    return _checked(task, run_fast_downward(domain, problem, capped, planner, keep_sas=keep_sas))


def _call_sas(task: PddlTask, base: SasTask, found: Sequence[tuple[GroundAction, ...]], config: PlannerConfig,
              planner: TaskPlanner, budget: Budget | None, start: float) -> PlannerResult:
    """One search on the translated task ``base`` with ``found``'s action sets left out; the plan
    comes back without the helper steps, and its cost without theirs. ``start``: when the call's
    preparation began (its wall time counts from there)."""
    capped = _capped(config, budget)
    if capped is None:
        return _NO_TIME
    left = leave_out(base, found)
    text = write_sas(left.task)
    edit = time.monotonic() - start
    result = run_search(text, leave_out_argv(found), capped, planner)
    result = replace(result, wall_time=result.wall_time + edit)
    if result.status is not PlannerStatus.SOLVED:
        return result
    assert result.plan is not None
    plan = left.strip(result.plan)
    cost = None if result.cost is None else result.cost - left.helper_cost()
    message = f"plan of {len(plan)} steps" + (f", cost {cost:g}" if cost is not None else "")
    return _checked(task, replace(result, plan=plan, cost=cost, message=message))


def _repeats(plan: tuple[GroundAction, ...], found: Sequence[tuple[GroundAction, ...]], distinct: str) -> str | None:
    """How ``plan`` fails to differ from an earlier skeleton, or None (checked on the plans
    themselves, whatever the compilation that should have excluded them)."""
    used = set(plan)
    for j, earlier in enumerate(found):
        if plan == earlier:
            return f"plan {j} returned again"
        if distinct == "actions" and set(earlier) <= used:
            return f"the plan uses every action of plan {j}"
    return None


def iter_skeletons(
    domain_pddl: str,
    problem_pddl: str,
    config: PlannerConfig = PlannerConfig(),
    max_skeletons: int = 10,
    *,
    planner: TaskPlanner | None = None,
    budget: Budget | None = None,
    distinct: str = "plans",
    on_sas: bool = True,
) -> Iterator[PlannerResult]:
    """Yield planner results lazily, each plan different from all earlier ones.

    Each ``next()`` is one planner call on the task with all earlier plans forbidden (``distinct``:
    see ``forbid_plans``), with ``config.time_limit`` capped by ``budget()`` (seconds left overall).
    With ``distinct="actions"``, the worker's search (no driver) and ``on_sas``, the task is
    translated once and later calls search the translation with the plans forbidden on it
    (``sgplan.task.sas.leave_out``); otherwise every call translates the forbidding PDDL.
    Yields up to ``max_skeletons`` SOLVED results; a result of any other status (unsolvable: no
    further skeleton exists; timeout; error) is yielded last and ends the iteration.
    """
    if distinct not in DISTINCT:
        raise InputError(f"distinct must be one of {', '.join(DISTINCT)}, got {distinct!r}")
    if planner is None:
        with TaskPlanner() as own:
            yield from iter_skeletons(domain_pddl, problem_pddl, config, max_skeletons, planner=own, budget=budget,
                                      distinct=distinct, on_sas=on_sas)
        return
    calls = _Calls(domain_pddl, problem_pddl, config, planner, budget, distinct,
                   on_sas and distinct == "actions" and config.driver is None and max_skeletons > 1)
    found: list[tuple[GroundAction, ...]] = []
    while len(found) < max_skeletons:
        result = calls.next(found)
        if result.status is PlannerStatus.SOLVED:
            assert result.plan is not None
            why = _repeats(result.plan, found, distinct)
            if why is not None:  # the compilation must exclude it: a bug, not bad input
                raise PlannerError(f"plan forbidding failed: {why}")
            found.append(result.plan)
        yield result
        if result.status is not PlannerStatus.SOLVED:
            return


class _Calls:
    """The planner calls of one enumeration: the first on the PDDL task; each later one on the
    first call's translation with the earlier skeletons left out (``on_sas``), else on PDDL with
    them compiled in."""

    def __init__(self, domain: str, problem: str, config: PlannerConfig, planner: TaskPlanner, budget: Budget | None,
                 distinct: str, on_sas: bool) -> None:
        self.domain, self.problem, self.distinct, self.on_sas = domain, problem, distinct, on_sas
        self.config, self.planner, self.budget = config, planner, budget
        self.checker = parse_task(domain, objects_only(problem))  # checks every plan
        self.task: PddlTask | None = None  # the whole task, parsed once there is a plan to forbid in PDDL
        self.sas: str | None = None  # the first call's translation
        self.base: SasTask | None = None  # ... parsed once there is a plan to forbid on it

    def next(self, found: Sequence[tuple[GroundAction, ...]]) -> PlannerResult:
        if found and self.sas is not None:
            start = time.monotonic()  # parsing once and editing count as the call's time
            self.base = base = self.base if self.base is not None else parse_sas(self.sas)
            return _staged(lambda c: _call_sas(self.checker, base, found, c, self.planner, self.budget, start), self.config)
        if found and self.task is None:
            self.task = parse_task(self.domain, self.problem)
        domain, problem = forbid(self.task, found, self.distinct) if self.task is not None else (self.domain, self.problem)
        keep = self.on_sas and not found
        result = _staged(lambda c: _call(self.checker, domain, problem, c, self.planner, self.budget, keep_sas=keep), self.config)
        if keep:
            self.sas = result.sas
        return replace(result, sas=None)


def enumerate_skeletons(
    domain_pddl: str, problem_pddl: str, k: int, config: PlannerConfig = PlannerConfig(), *, distinct: str = "plans"
) -> list[tuple[GroundAction, ...]]:
    """Up to ``k`` distinct plans, fewer when the task has no more (or time/memory ran out).

    PlannerError when the planner fails (error, unsupported feature) instead of answering.
    """
    plans: list[tuple[GroundAction, ...]] = []
    for r in iter_skeletons(domain_pddl, problem_pddl, config, max_skeletons=k, distinct=distinct):
        if r.status is PlannerStatus.SOLVED and r.plan is not None:
            plans.append(r.plan)
        elif r.status in (PlannerStatus.ERROR, PlannerStatus.UNSUPPORTED):
            raise PlannerError(r.message)
    return plans

