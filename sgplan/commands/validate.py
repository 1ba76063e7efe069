"""`sgplan validate PLAN PROBLEM`: replay a plan on the full scene and check the execution semantics."""

from __future__ import annotations

import json

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, FiniteFloat, example
from sgplan.errors import InvalidPlan
from sgplan.plan import MAX_TOLERANCE


@click.command(epilog=example("sgplan solve problems/alley.problem.json -o plan.json",
                              "sgplan validate plan.json problems/alley.problem.json"))
@click.argument("plan_file", metavar="PLAN", type=PATH)
@click.argument("problem_file", metavar="PROBLEM", type=PATH)
@click.option("--json", "as_json", is_flag=True, help="Print the verdict as one JSON object.")
@click.option("--tolerance", type=FiniteFloat(0.0, MAX_TOLERANCE), default=1e-6, show_default=True,
              help="Geometric tolerance in metres, 0 to 0.01.")
@paused_command
def command(plan_file: str, problem_file: str, as_json: bool, tolerance: float) -> None:
    """Exit 0 if PLAN is a valid solution of PROBLEM, 1 naming the first violation otherwise
    (`-` reads one of them from stdin)."""
    from sgplan.plan import load_plan
    from sgplan.problem import load_problem
    from sgplan.verify import verify_plan

    plan = load_plan(plan_file)
    problem = load_problem(problem_file)
    v = verify_plan(plan, problem, tolerance=tolerance)
    if as_json:
        click.echo(json.dumps(v.to_dict()))
        if not v.valid:
            raise click.exceptions.Exit(1)
        return
    if not v.valid:
        raise InvalidPlan(f"invalid plan: {v.violation}")
    click.echo(f"valid: {v.steps} steps, visited {len(v.visited)} places, goal satisfied")
