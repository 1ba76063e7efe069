"""Running replanning episodes: the warm world they drive, one episode, a batch of episodes in a
fresh process, and the batches of `sgplan bench run replan`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sgplan.bench.db import trial_key
from sgplan.bench.replan import (EVENT_CHANCE, MAX_EVENTS, MAX_STEPS, SUITE, Answer, Log, changed_problem, draw_event,
                                 episode_row, event_row, goal_met, remaining, run_step, timed)
from sgplan.bench.replan_world import TRAJECTORY_MAP, Start, episode_start
from sgplan.plan import FollowPath, Plan
from sgplan.problem import Problem

MAPS = ("office", "city", "kitti100", "b45", "mp3d")
EPISODE_SETUP_S = 120.0  # an episode's start on a shared machine, at most (docs/performance.md)


class WarmWorld:
    """An episode's warm `sgplan.session.Session` (one planner worker for the whole batch, the
    scene and its motion context held): events go in through `update`, the fresh solve through
    `solve`, and repair runs against the session's held context and worker: an event's problem
    may change beyond the scene (a new suspicious object), which a `repair` request of a held
    plan and its steps done cannot say, so the bench calls `sgplan.repair.repair` on it."""

    def __init__(self, session: Any, problem: Problem) -> None:
        self.session = session
        self.options = session.options
        session.update(scene=problem.scene)
        self.requests = 0

    @property
    def scene(self) -> Any:
        return self.session.world.scene

    @property
    def context(self) -> Any:
        return self.session.in_force.context

    def held(self, problem: Problem) -> Problem:
        """`problem` on the scene object the session holds (its context serves only that one)."""
        from dataclasses import replace

        return problem if problem.scene is self.scene else replace(problem, scene=self.scene)

    def update(self, event: Any) -> tuple[Any, float]:
        """The scene after `event`, now held with its context built; and the seconds it took."""

        def take() -> Any:
            if event.scene is not None:
                self.session.update(scene=event.scene)
            else:
                self.session.update(changes=dict(event.changes))
            if self.context is not None:
                _ = self.context.pieces  # the held structures ready before the next request
            return self.scene

        return timed(take)

    def warm(self, problem: Problem) -> float:
        """Seconds to build what every request on the new scene needs first (the verifier's
        index in the held context), so that neither answer pays for it alone."""
        from sgplan.verify import verify_plan

        return timed(lambda: verify_plan(Plan("solved"), problem, context=self.context_for(problem)))[1]

    def solve(self, problem: Problem) -> Answer:
        from sgplan.plan import plan_from_dict

        self.requests += 1
        out, s = timed(lambda: self.session.solve(f"r{self.requests}", problem=problem))
        plan = plan_from_dict(out["plan"])
        return Answer(plan, s, self.valid(plan, problem))

    def repair(self, problem: Problem, plan: Plan) -> tuple[Answer, Problem]:
        from sgplan.repair import repair

        out, s = timed(lambda: repair(problem, plan, 0, scene=problem.scene, options=self.options, context=self.context,
                                      task_planner=self.session.task_planner))
        return Answer(out.plan, s, self.valid(out.plan, out.problem)), out.problem

    def valid(self, plan: Plan, problem: Problem) -> bool:
        from sgplan.verify import verify_plan

        return plan.status == "solved" and verify_plan(plan, problem, context=self.context_for(problem)).valid

    def context_for(self, problem: Problem) -> Any:
        ctx = self.context
        return ctx if ctx is not None and ctx.fits(problem.scene, problem.robot) else None


def _keys(map_name: str, seed: int, start: Start | None, suffix: str) -> dict[str, Any]:
    goal = start.problem.goal if start else ""
    ident = {"suite": SUITE, "map": map_name, "seed": seed, "row": suffix}
    return {"key": trial_key(ident), "suite": SUITE, "map": map_name, "encoding": "relaxed", "seed": seed, "goal": goal,
            "params": ident}


def run_episode(map_name: str, base: Problem, seed: int, session: Any,
                poses: tuple[tuple[float, float], ...] = ()) -> list[dict[str, Any]]:
    """One episode's rows: one per event, then the episode's."""
    start = episode_start(map_name, base, seed, poses)
    if start is None:
        return [{**_keys(map_name, seed, None, "episode"), "setting": "episode", "status": "no-episode",
                 "message": "no start or goal drawn"}]
    world = WarmWorld(session, start.problem)
    prob = world.held(start.problem)
    first = world.solve(prob)
    log = Log(invalid_plans=int(first.solved and not first.valid))
    if not first.solved:
        return [{**_keys(map_name, seed, start, "episode"), "setting": "episode", "status": "no-plan",
                 "message": first.plan.message[:300], "metrics": {"kind": start.kind}}]
    prob = _execute(map_name, seed, replace(start, problem=prob), world, first.plan, log)
    met = not log.stopped and goal_met(prob, world.context_for(prob))
    return [*log.events, episode_row(_keys(map_name, seed, start, "episode"), start, log, met)]


def _execute(map_name: str, seed: int, start: Start, world: WarmWorld, plan: Plan, log: Log) -> Problem:
    """Step by step, with the events; returns the problem at the end (its progress the history).
    `plan` is the plan in force, made for `made_for`, of which `done` steps have run."""
    rng = np.random.default_rng(seed + 7_919)
    prob, reserve = start.problem, start.reserve
    made_for, done = prob, 0
    while done < len(plan.motion) and log.steps < MAX_STEPS:
        if len(log.events) < MAX_EVENTS and isinstance(plan.motion[done], FollowPath) and rng.random() < EVENT_CHANCE:
            rest = remaining(plan, done, made_for.domain)
            made = draw_event(prob, rest, reserve, rng, len(log.events), log.gone)
            if made is not None:
                prob, plan, reserve = _event(map_name, seed, start, world, prob, rest, made, log)
                made_for, done = prob, 0
                if log.stopped:
                    return prob
                continue
        prob, why = run_step(prob, plan.motion[done], world.context_for(prob))
        log.steps += 1
        if why is not None:
            log.invalid_steps.append(f"step {log.steps - 1}: {why}")
            log.stopped = "an executed step was invalid"
            return prob
        done += 1
    return prob


def _event(map_name: str, seed: int, start: Start, world: WarmWorld, prob: Problem, rest: Plan, made: Any,
           log: Log) -> tuple[Problem, Plan, Any]:
    """The world changes; repair and a fresh solve of the same problem, side by side."""
    ev, reserve = made
    scene, update_s = world.update(ev)
    log.gone |= set(ev.removed)
    asked = changed_problem(prob, ev, scene)
    update_s += world.warm(asked)
    if len(log.events) % 2:  # the first answer after an update may fill the held context for both
        fresh = world.solve(asked)
        rep, new = world.repair(asked, rest)
    else:
        rep, new = world.repair(asked, rest)
        fresh = world.solve(new)
    log.invalid_plans += sum(a.solved and not a.valid for a in (rep, fresh))
    key = _keys(map_name, seed, start, f"event{len(log.events)}")
    log.events.append(event_row(key, ev, log.steps, len(rest.actions), rep, fresh, update_s))
    nxt = rep if rep.solved else fresh
    if not nxt.solved:
        log.stopped = f"event {len(log.events) - 1} ({ev.kind}): neither repair nor a fresh solve solved"
    return new, nxt.plan, reserve


# --- batches in fresh processes ------------------------------------------------------------
@dataclass(frozen=True)
class Batch:
    """Episodes `seeds` of `map` solved in one process (one warm planner worker)."""

    map: str
    problem: str  # the map's problem file
    seeds: tuple[int, ...]
    time_limit: float = 30.0
    real_dir: str = "tests/data/real"

    def episode_keys(self) -> list[str]:
        return [_keys(self.map, s, None, "episode")["key"] for s in self.seeds]


def run_batch(batch: Batch) -> list[dict[str, Any]]:
    """The child side: every episode of the batch, in turn."""
    from pathlib import Path

    from sgplan.bench.replan_world import trajectory
    from sgplan.problem import load_problem
    from sgplan.task import TaskPlanner

    from sgplan.session import Session
    from sgplan.solve import SolveOptions

    base = load_problem(batch.problem)
    poses = trajectory(Path(batch.real_dir) / "mp3d_x8F5xyUWy9e_places3d.json") if batch.map == TRAJECTORY_MAP else ()
    rows: list[dict[str, Any]] = []
    options = SolveOptions(time_limit=batch.time_limit, planner_time_limit=batch.time_limit)
    _warm_imports()
    with TaskPlanner() as planner:
        planner.prestart()
        planner.warm()
        with Session(max_plans=1, options=options, task_planner=planner) as session:
            session.load_scene(base.scene_path)  # type: ignore[arg-type]
            for seed in batch.seeds:
                rows += _guarded(batch.map, base, seed, session, poses)
    return rows


def _warm_imports() -> None:
    """OMPL's modules (slow to import): a robot stack has them loaded before
    the first event, so the first answer that needs them must not pay for the process."""
    import ompl.base  # noqa: F401
    import ompl.geometric  # noqa: F401


def _guarded(map_name: str, base: Problem, seed: int, session: Any, poses: tuple[tuple[float, float], ...]) -> list[dict[str, Any]]:
    """The episode's rows; an sgplan error in it (a bad event, a problem that no longer holds)
    is its episode row, status `error`, and the batch goes on."""
    from sgplan.errors import SgplanError

    try:
        return run_episode(map_name, base, seed, session, poses)
    except SgplanError as e:
        return [{**_keys(map_name, seed, None, "episode"), "setting": "episode", "status": "error", "message": str(e)[:300]}]


def execute_batch(batch: Batch, memory_mb: float | None = 4096.0) -> list[dict[str, Any]]:
    """`run_batch` in a fresh process; a crash or time-out is one row per episode saying so."""
    from sgplan.bench.fresh import OK, Limits, run_fresh

    # each episode: its start (a large scene rebuilt, its context built) and up to 2 * MAX_EVENTS + 1 solves
    budget = len(batch.seeds) * (EPISODE_SETUP_S + batch.time_limit * (2 * MAX_EVENTS + 2))
    m = run_fresh(run_batch, {"batch": batch}, Limits(time_s=budget, memory_mb=memory_mb))
    if m.status == OK:
        return list(m.value)
    return [{**_keys(batch.map, s, None, "episode"), "setting": "episode", "status": m.status, "message": m.error[:300]}
            for s in batch.seeds]


def batches(problems: Mapping[str, str], episodes: Mapping[str, int], per_batch: int, time_limit: float,
            real_dir: str) -> list[Batch]:
    """`episodes[m]` episodes of each map m (its problem file in `problems`), `per_batch` to a process."""
    out = []
    for m, path in problems.items():
        seeds = list(range(episodes[m]))
        for i in range(0, len(seeds), per_batch):
            out.append(Batch(m, path, tuple(seeds[i:i + per_batch]), time_limit, real_dir))
    return out
