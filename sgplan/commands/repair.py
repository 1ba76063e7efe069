"""`sgplan repair PLAN PROBLEM --done K [--scene NEW]`: the plan for what remains on a changed scene."""

from __future__ import annotations

from pathlib import Path

import click

from sgplan.commands._options import PATH, example, plan_done, spec_type


@click.command(epilog=example("sgplan solve problems/alley.problem.json -o plan.json",
                              "sgplan repair plan.json problems/alley.problem.json --done 1 -o new.plan.json --problem-out new.problem.json",
                              "sgplan validate new.plan.json new.problem.json"))
@plan_done("Where the robot stands now, in the new scene's frame (default: where step K ends).")
@click.option("--scene", "scene_file", type=PATH, default=None, help="The new scene (default: PROBLEM's scene file read again).")
@click.option("-o", "--output", "output", type=PATH, required=True, help="The repaired plan (`-`: stdout).")
@click.option("--problem-out", "problem_out", type=PATH, default=None, help="Write the new problem here too.")
@click.option("--time-limit", type=spec_type("time_limit"), default=60.0, show_default=True,
              help="Seconds for a new solve, if one is needed.")
def command(plan_file: str, problem_file: str, done: int, at: tuple[float, float] | None, scene_file: str | None,
            output: str, problem_out: str | None, time_limit: float) -> None:
    """Keep PLAN's remaining steps if they still verify on the new scene, else refine its remaining
    actions again, else solve again from the progress trying them first. PLAN's first K steps are
    replayed on PROBLEM's scene as it was; exit 5 when no plan is found (the plan file says why)."""
    from sgplan.errors import Infeasible, PlannerTimeout, ProblemError
    from sgplan.io import check_outputs, read_json, write_outputs
    from sgplan.plan import load_plan, plan_bytes
    from sgplan.problem import load_problem, problem_bytes, scene_as_seen
    from sgplan.repair import repair
    from sgplan.solve import SolveOptions

    check_outputs([output, problem_out], [plan_file, problem_file, scene_file])
    plan = load_plan(plan_file)
    data = read_json(problem_file, ProblemError)
    problem = load_problem(problem_file, data=data)
    scene = None if scene_file is None else scene_as_seen(problem, scene_file)
    got = repair(problem, plan, done, scene=scene, at=at, options=SolveOptions(time_limit=time_limit))
    new = got.problem if scene_file is None else _with_scene_path(got.problem, scene_file)
    outputs = {output: plan_bytes(got.plan)}
    if problem_out is not None:
        outputs[problem_out] = problem_bytes(new, problem_out, data if isinstance(data, dict) else None)
    write_outputs(outputs)
    _summary(got.plan, output)
    if got.plan.status == "timeout":
        raise PlannerTimeout(got.plan.message)
    if got.plan.status != "solved":
        raise Infeasible(got.plan.message)


def _with_scene_path(problem, scene_file: str):  # type: ignore[no-untyped-def]
    import dataclasses
    import os

    return dataclasses.replace(problem, scene_path=Path(os.path.abspath(scene_file)))


def _summary(plan, output: str) -> None:  # type: ignore[no-untyped-def]
    r = plan.repair or {}
    how = "replanned" if r.get("replanned") else "refined" if r.get("refined") else "kept"
    click.echo(f"{plan.status} ({how}): {r.get('kept', 0)} actions kept, {r.get('refined', 0)} refined, "
               f"{len(plan.actions)} in the new plan; {r.get('reason', '')}"
               + (f"; wrote {output}" if output != "-" else ""), err=True)
