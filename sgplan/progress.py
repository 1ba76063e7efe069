"""The problem after a plan's first steps: what the robot has done so far, as a problem's
`"progress"`, and where it stands now (docs/changing-world.md).

The first K whole motion steps are replayed by the verifier on the problem's own scene, from the
problem's own progress: the places they visit, the objects they inspect, what the hand holds and
where the objects put down stand all come from the replay, never from the plan's actions.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import replace
from sgplan.errors import InputError
from sgplan.plan import Plan
from sgplan.problem import Problem, Progress, Robot
from sgplan.verify import History, replay_steps
from sgplan.verify.index import Keeper as SceneContext  # what the replay asks of a `sgplan.motion.SceneContext`

XY = tuple[float, float]


def check_done(plan: Plan, done: int) -> None:
    """`done` counts whole motion steps of `plan`: 0 to all of them."""
    if isinstance(done, bool) or not isinstance(done, int) or not 0 <= done <= len(plan.motion):
        raise InputError(f"--done must be a whole number of motion steps from 0 to {len(plan.motion)}, got {done!r}")


def history(problem: Problem, plan: Plan, done: int, context: SceneContext | None = None, *, judge: bool = True,
            places: Collection[str] | None = None) -> History:
    """The world after `plan`'s first `done` motion steps on `problem`'s scene (`judge`, `places`:
    see `sgplan.verify.replay_steps`)."""
    check_done(plan, done)
    if plan.status != "solved" and done:
        raise InputError(f"a plan whose status is {plan.status!r} has no steps to have done")
    return replay_steps(plan, problem, done, context=context, judge=judge, places=places)


def progress_of(h: History) -> Progress:
    return Progress(visited=h.visited, inspected=h.safe, holding=h.holding, placed=dict(h.placed), reported=h.reported)


def moved_robot(robot: Robot, at: XY) -> Robot:
    return replace(robot, start=(float(at[0]), float(at[1]), robot.start[2]))


def advance(problem: Problem, plan: Plan, done: int, at: XY | None = None, *, context: SceneContext | None = None) -> Problem:
    """`problem` after `plan`'s first `done` whole motion steps: its `progress` is the replayed
    history and its start where the robot stands, `at` (part way along the next step, or after
    a loop closure moved the map) or, without it, where step `done` ends. A problem whose new
    start lies outside free space is a ProblemError, as any problem's."""
    h = history(problem, plan, done, context)
    return replace(problem, robot=moved_robot(problem.robot, at if at is not None else h.position), progress=progress_of(h))
