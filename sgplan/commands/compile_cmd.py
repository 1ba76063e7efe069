"""`sgplan compile PROBLEM`: write the PDDL domain, problem and symbol map of a problem."""

from __future__ import annotations

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, example
from sgplan.errors import InputError


@click.command(epilog=example("sgplan compile problems/alley.problem.json -o alley-pddl"))
@click.argument("problem_file", metavar="PROBLEM", type=PATH)
@click.option("--encoding", "-e", type=click.Choice(["direct", "relaxed"]), default="relaxed", show_default=True)
@click.option("--objects", default="goal", show_default=True,
              help="Objects in the task: 'goal' (the goal's), 'all' (every suspicious object) or ids 'O1,O2'.")
@click.option("--goal", "goal_text", default=None, help="Override the problem's goal formula.")
@click.option("-o", "--output", required=True,
              help="Directory for domain.pddl, problem.pddl, symbols.json; '-' prints problem.pddl.")
@paused_command
def command(problem_file: str, encoding: str, objects: str, goal_text: str | None, output: str) -> None:
    """Compile PROBLEM with the direct or relaxed encoding."""
    import dataclasses

    from sgplan.compile import compile_problem
    from sgplan.problem import load_problem

    from sgplan.io import STDIO, output_directory

    if not output:
        raise InputError("-o: empty directory name")
    if output != STDIO:
        output_directory(output)  # a bad name is reported before the work, not after
    problem = load_problem(problem_file)
    if goal_text is not None:
        problem = dataclasses.replace(problem, goal=goal_text)
    objs: str | list[str] = objects if objects in ("goal", "all") else [o.strip() for o in objects.split(",") if o.strip()]
    task = compile_problem(problem, encoding, objects=objs)
    if output == "-":
        click.echo(task.problem_pddl, nl=False)
        return
    task.write(output)
    click.echo(
        f"{output}: {len(task.places)} places ({len(task.dropped_places)} dropped), "
        f"{len(task.objects)} objects, {len(task.poses)} poses ({encoding})",
        err=True,
    )
