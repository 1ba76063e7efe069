"""`sgplan show FILE -o out.png [--plan PLAN.json]`: a picture of a scene, a problem or a plan."""

from __future__ import annotations

import click

from sgplan.commands._options import PATH, example


@click.command(epilog=example("sgplan show problems/alley.problem.json -o alley.png"))
@click.argument("file", type=PATH)
@click.option("-o", "--output", required=True, type=PATH, help="PNG file to write; '-' for stdout.")
@click.option("--plan", "plan_file", type=PATH, help="Draw this plan's trajectory too.")
@click.option("--title", help="Figure title (default: the scene name).")
@click.option("--dpi", type=click.IntRange(30, 600), default=150, show_default=True)
def command(file: str, output: str, plan_file: str | None, title: str | None, dpi: int) -> None:
    """Draw FILE (a scene or a problem): places by terrain, the place graph, objects, hazards,
    the robot start and, with --plan, the trajectory, inspected objects and visited places."""
    from sgplan.load import load_any
    from sgplan.plan import load_plan, path_length
    from sgplan.render import render

    from sgplan.io import check_outputs

    check_outputs((output,), inputs=(file, plan_file))
    scene, problem = load_any(file)
    plan = load_plan(plan_file) if plan_file is not None else None  # read everything before writing anything
    if plan is not None and not title:
        title = f"{problem.name if problem else scene.name}: plan {plan.status}, {path_length(plan.motion):.1f} m driven"
    render(scene, output, problem=problem, plan=plan, title=title, dpi=dpi)
    click.echo(f"wrote {output}", err=True)
