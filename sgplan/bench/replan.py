"""Replanning episodes: the robot executes its plan step by step while the world changes.

An episode starts from `sgplan.bench.replan_world.episode_start` (a map, a seed: the known scene,
the start, the goal) and solves once. Then, before each motion step, with probability
`EVENT_CHANCE` (at most `MAX_EVENTS` times) the world changes (`sgplan.bench.replan_events`):
the warm world takes the change, and the same problem (the new scene, the progress so far, the
robot where it stands) is answered twice, side by side and timed: `repair` of the remaining plan
and a fresh `solve` (in turn first: the first answer after an update may fill structures of the
held context that the second then finds built). The robot goes on with the repaired plan (the fresh one if only it solved;
the episode stops when neither did). Every executed step is checked by the verifier on the scene
in force when it ran, from the progress then; at the end, whether the executed history meets the
goal. One results row per event and one per episode (docs/changing-world.md).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from sgplan.bench.replan_events import GENERATORS, KINDS, Event, Situation
from sgplan.bench.replan_world import Reserve, Start, reveal
from sgplan.plan import FollowPath, Plan
from sgplan.problem import Problem

EVENT_CHANCE = 0.6
MAX_EVENTS = 3
MAX_STEPS = 60  # an episode's executed motion steps, at most (a plan is far shorter)
SUITE = "replan"


@dataclass(frozen=True)
class Answer:
    """One timed answer to an event's problem: repair or fresh solve."""

    plan: Plan
    seconds: float
    valid: bool  # a solved plan that the verifier accepts on the event's problem (False if not solved)

    @property
    def solved(self) -> bool:
        return self.plan.status == "solved"

    @property
    def record(self) -> Mapping[str, Any]:
        return self.plan.to_dict().get("repair") or {}


@dataclass
class Log:
    """What an episode accumulates for its rows."""

    events: list[dict[str, Any]] = field(default_factory=list)
    steps: int = 0
    invalid_steps: list[str] = field(default_factory=list)
    invalid_plans: int = 0
    gone: set[str] = field(default_factory=set)
    stopped: str = ""


def remaining(plan: Plan, k: int, domain: str) -> Plan:
    """`plan` without its first `k` motion steps and the actions they carried out (`k` at the
    start of a FollowPath: the rest begins with the move that owns it, so the rest is a plan
    from where the robot stands)."""
    from sgplan.repair import remaining as rest_of
    from sgplan.repair import restarted

    rest = rest_of(plan, k, domain)
    # from the start pose, as the problem of that moment starts there: repair then matches the
    # old actions with the new plan's by name and arguments
    return Plan("solved", restarted(rest, domain), tuple(s for steps in rest.steps for s in steps), dict(plan.stats))


def situation(prob: Problem, plan: Plan, serial: int) -> Situation:
    """What the generators see before the next step of `plan` on `prob`."""
    from sgplan.goals import atoms_of, parse_goal

    paths = [m.path for m in plan.motion if isinstance(m, FollowPath)]
    nxt = next((m.path for m in plan.motion[:1] if isinstance(m, FollowPath)), ())
    route = tuple(p for path in paths for p in path)
    named = {str(a) for atom in atoms_of(parse_goal(prob.goal)) for a in atom.args}
    keep = frozenset(named | ({prob.progress.holding} if prob.progress.holding else set()))
    return Situation(prob.scene, prob.robot.start_xy, prob.robot.radius, tuple(nxt), route, keep, tuple(prob.movable),
                     tuple(prob.progress.placed), serial)


def draw_event(prob: Problem, plan: Plan, reserve: Reserve, rng: np.random.Generator, serial: int,
               gone: set[str]) -> tuple[Event, Reserve] | None:
    """An event of a kind drawn uniformly, the next kind in turn when a kind has nothing to change."""
    kinds = list(KINDS)
    first = int(rng.integers(len(kinds)))
    sit = situation(prob, plan, serial)
    for kind in kinds[first:] + kinds[:first]:
        if kind == "new-places":
            made = reveal(reserve, prob.scene, gone, (prob.robot.start_xy, prob.robot.radius))
            if made is not None:
                return made
            continue
        ev = GENERATORS[kind](sit, rng)
        if ev is not None:
            return ev, (reserve.after(ev.transform) if ev.transform else reserve)
    return None


def changed_problem(prob: Problem, ev: Event, scene: Any) -> Problem:
    """`prob` in the world after `ev`: its scene, the robot where it stands in the new frame,
    the new suspicious objects, and the progress following what a person moved or removed."""
    from sgplan.problem import Progress

    pr = prob.progress
    at = ev.transform.apply(prob.robot.start_xy) if ev.transform else prob.robot.start_xy
    placed = {o: ev.moved.get(o, ev.transform.apply(xy) if ev.transform else xy) for o, xy in pr.placed.items()}
    gone = set(ev.removed)
    progress = Progress(visited=pr.visited, inspected=tuple(o for o in pr.inspected if o not in gone), holding=pr.holding,
                        placed=placed, reported=pr.reported)
    sus = {o: h for o, h in {**prob.suspicious, **ev.suspicious}.items() if o not in gone}
    robot = replace(prob.robot, start=(at[0], at[1], prob.robot.start[2]))
    return replace(prob, scene=scene, robot=robot, suspicious=sus, progress=progress,
                   movable=tuple(o for o in prob.movable if o not in gone))


def run_step(prob: Problem, step: Any, context: Any) -> tuple[Problem, str | None]:
    """The problem after one motion step run now, replayed and judged by the verifier on the
    scene in force from the progress then (`sgplan.progress.history`, judge=True); and the
    step's violation (then the problem is left as it was)."""
    from sgplan.errors import InvalidPlan
    from sgplan.progress import history, moved_robot, progress_of

    try:
        h = history(prob, Plan("solved", motion=(step,)), 1, context, judge=True)
    except InvalidPlan as e:
        return prob, str(e)
    return replace(prob, robot=moved_robot(prob.robot, h.position), progress=progress_of(h)), None


def goal_met(prob: Problem, context: Any) -> bool:
    """Whether the history so far (the problem's progress) meets the goal."""
    from sgplan.verify import verify_plan

    return verify_plan(Plan("solved"), prob, context=context).goal_satisfied


def event_row(key: dict[str, Any], ev: Event, step: int, remaining_actions: int, rep: Answer, fresh: Answer,
              update_s: float) -> dict[str, Any]:
    rec = rep.record
    return {**key, "setting": ev.kind, "status": rep.plan.status, "time_total": rep.seconds,
            "planner_calls": rep.plan.stats.get("planner_calls"), "message": ev.note,
            "metrics": {"step": step, "remaining_actions": remaining_actions, "kept": rec.get("kept"), "refined": rec.get("refined"),
                        "replanned": rec.get("replanned"), "repair_s": rep.seconds, "repair_status": rep.plan.status,
                        "repair_valid": rep.valid, "fresh_s": fresh.seconds, "fresh_status": fresh.plan.status,
                        "fresh_valid": fresh.valid, "fresh_calls": fresh.plan.stats.get("planner_calls"), "update_s": update_s,
                        "first_broken": rec.get("first_broken"), "why": (rec.get("reason") or "")[:200],
                        "repair_message": rep.plan.message[:200], "fresh_message": fresh.plan.message[:200]}}


def episode_row(key: dict[str, Any], start: Start, log: Log, met: bool) -> dict[str, Any]:
    fresh_all = all(e["metrics"]["fresh_status"] == "solved" for e in log.events)
    return {**key, "setting": "episode", "status": "goal-met" if met else ("stopped" if log.stopped else "goal-missed"),
            "message": log.stopped or "; ".join(log.invalid_steps)[:500],
            "metrics": {"kind": start.kind, "events": len(log.events), "steps": log.steps, "invalid_steps": len(log.invalid_steps),
                        "invalid_plans": log.invalid_plans, "goal_met": met, "fresh_solved_every_event": fresh_all,
                        "held_back": len(start.reserve.withheld), "places": len(start.problem.scene.places)}}


def timed(call: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = call()
    return out, time.perf_counter() - t0
