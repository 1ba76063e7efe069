"""`sgplan.solve.refine`: a real skeleton from Fast Downward bound to motion on the shipped alley,
whose barrel (suspicious, outside the goal) closes the only way to the far yard. The motion it
returns is checked by the verifier on the full scene; a skeleton that ignores the barrel reports
the barrel as a blocker outside the task, which is what the incremental solver learns."""

from __future__ import annotations

from pathlib import Path

import pytest

from sgplan.compile import Feedback, compile_problem
from sgplan.motion import MotionPlanner
from sgplan.plan import FollowPath, InspectObject, Plan
from sgplan.problem import load_problem
from sgplan.solve.refine import RefineOptions, refine
from sgplan.task import run_fast_downward
from sgplan.verify import verify_plan

ALLEY = Path(__file__).resolve().parents[1] / "problems" / "alley.problem.json"


@pytest.fixture(scope="module")
def problem():  # type: ignore[no-untyped-def]
    return load_problem(ALLEY)


def _skeleton(problem, objects, feedback=Feedback()):  # type: ignore[no-untyped-def]
    task = compile_problem(problem, "relaxed", objects=objects, feedback=feedback)
    result = run_fast_downward(task.domain_pddl, task.problem_pddl)
    assert result.plan is not None, result.message
    return task, tuple(result.plan)


def test_a_skeleton_without_the_barrel_learns_it_as_a_blocker_outside_the_task(problem) -> None:
    task, skeleton = _skeleton(problem, "goal")  # the goal names no object: the barrel is unknown
    out = refine(skeleton, task, problem, MotionPlanner(problem.scene, problem.robot), frozenset(), RefineOptions(seed=0))
    assert out.motion is None
    assert set(problem.suspicious) <= out.new_objects  # the barrel, which the task does not have


def _refined(problem, seed: int = 0):  # type: ignore[no-untyped-def]
    """The barrel in the task; skeletons refined, each failure's Blocks facts learnt, as the solver
    does, until one refines (a few rounds on the alley)."""
    feedback = Feedback()
    for _ in range(8):
        task, skeleton = _skeleton(problem, "all", feedback)
        out = refine(skeleton, task, problem, MotionPlanner(problem.scene, problem.robot, seed=seed), frozenset(),
                     RefineOptions(seed=seed))
        if out.motion is not None:
            return skeleton, out
        assert out.blocks, out.reason  # every failure here is the barrel's
        feedback = feedback.merge(Feedback(blocks=out.blocks))
    raise AssertionError("no skeleton refined in 8 rounds")


def test_a_skeleton_that_inspects_first_refines_to_a_verified_plan(problem) -> None:
    skeleton, out = _refined(problem)
    kinds = [type(m) for m in out.motion]
    assert InspectObject in kinds and kinds[-1] is FollowPath
    assert kinds.index(InspectObject) < len(kinds) - 1  # inspected before the last drive
    verdict = verify_plan(Plan(status="solved", motion=out.motion), problem)
    assert verdict.valid, verdict.violation


def test_the_same_seed_refines_to_the_same_motion(problem) -> None:
    assert _refined(problem, seed=3)[1].motion == _refined(problem, seed=3)[1].motion
