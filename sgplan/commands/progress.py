"""`sgplan progress PLAN PROBLEM --done K`: the problem after the plan's first K motion steps."""

from __future__ import annotations

import click

from sgplan.commands._options import PATH, example, plan_done


@click.command(epilog=example("sgplan solve problems/alley.problem.json -o plan.json",
                              "sgplan progress plan.json problems/alley.problem.json --done 2 -o rest.problem.json",
                              "sgplan solve rest.problem.json -o rest.plan.json"))
@plan_done("Where the robot stands now (default: where step K ends).")
@click.option("-o", "--output", "output", type=PATH, required=True, help="The new problem file (`-`: stdout).")
def command(plan_file: str, problem_file: str, done: int, at: tuple[float, float] | None, output: str) -> None:
    """Write PROBLEM with `progress` and `robot.start` after PLAN's first K whole motion steps,
    replayed by the verifier on PROBLEM's scene from PROBLEM's own progress; the scene and mesh
    paths are rewritten relative to OUT."""
    from sgplan.io import check_outputs, read_json, write_outputs
    from sgplan.errors import ProblemError
    from sgplan.plan import load_plan
    from sgplan.problem import load_problem, problem_bytes
    from sgplan.progress import advance

    check_outputs([output], [plan_file, problem_file])
    plan = load_plan(plan_file)
    data = read_json(problem_file, ProblemError)
    problem = load_problem(problem_file, data=data)
    after = advance(problem, plan, done, at)
    write_outputs({output: problem_bytes(after, output, data if isinstance(data, dict) else None)})
    pr = after.progress
    click.echo(f"after {done} steps: at ({after.robot.start[0]:g}, {after.robot.start[1]:g}), {len(pr.visited)} places visited, "
               f"{len(pr.inspected)} inspected, holding {pr.holding or 'nothing'}; wrote {output}", err=output == "-")
