"""`sgplan show FILE -o out.png|.svg|.pdf|.html [--plan PLAN.json]`: a picture of a scene, a
problem or a plan, or the interactive view."""

from __future__ import annotations

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, example


@click.command(epilog=example("sgplan show problems/alley.problem.json -o alley.png",
                              "sgplan show problems/city.problem.json --focus P8301,O419 -o near.pdf",
                              "sgplan show problems/city.problem.json -o city.html"))
@click.argument("file", type=PATH)
@click.option("-o", "--output", required=True, type=PATH,
              help="Picture to write, its format by extension: .png, .svg, .pdf or .html (interactive); '-': PNG on stdout.")
@click.option("--plan", "plan_file", type=PATH, help="Draw this plan's trajectory too (and why it is not solved).")
@click.option("--focus", help="Frame these ids (places, objects, regions): ID[,ID...].")
@click.option("--bbox", help="Frame this box of the scene, in metres: X0,Y0,X1,Y1.")
@click.option("--old-plan", "old_plan_file", type=PATH,
              help="With a repaired --plan: the plan it repaired; its remaining route is drawn dashed.")
@click.option("--old-scene", "old_scene_file", type=PATH,
              help="With --old-plan: the scene it was made for; what changed since is outlined.")
@click.option("--title", help="Figure title (default: the scene name).")
@click.option("--dpi", type=click.IntRange(30, 600), default=150, show_default=True)
@paused_command
def command(file: str, output: str, plan_file: str | None, focus: str | None, bbox: str | None,
            old_plan_file: str | None, old_scene_file: str | None, title: str | None, dpi: int) -> None:
    """Draw FILE (a scene or a problem): places by terrain, the place graph, objects, hazards,
    the robot start, the goal's places and objects labelled with their ids and, with --plan, the
    trajectory, inspections, picks and puts, visited places, and the reasons a plan is not
    solved, each in an inset around the ids it names."""
    from sgplan.errors import InputError
    from sgplan.io import check_outputs
    from sgplan.load import load_any
    from sgplan.plan import load_plan, path_length
    from sgplan.render import picture_format, render
    from sgplan.render.focus import parse_bbox, parse_focus

    picture_format(output)  # an unknown format is bad input before anything is read or drawn
    if focus is not None and bbox is not None:
        raise InputError("--focus and --bbox both frame the picture: give one")
    if (old_plan_file is None) != (old_scene_file is None) or (old_plan_file is not None and plan_file is None):
        raise InputError("--old-plan and --old-scene go together, with the repaired plan as --plan")
    check_outputs((output,), inputs=(file, plan_file, old_plan_file, old_scene_file))
    frame_ids, box = (parse_focus(focus) if focus else None), (parse_bbox(bbox) if bbox else None)
    scene, problem = load_any(file)
    plan = load_plan(plan_file) if plan_file is not None else None  # read everything before writing anything
    change = _change(old_plan_file, old_scene_file, scene, plan)
    if frame_ids:
        from sgplan.render.focus import focus_box

        box = focus_box(scene, {p.id: p.centroid for p in scene.places}, frame_ids)
    if plan is not None and not title:
        title = f"{problem.name if problem else scene.name}: plan {plan.status}, {path_length(plan.motion):.1f} m driven"
    render(scene, output, problem=problem, plan=plan, title=title, dpi=dpi, frame=box, change=change)
    click.echo(f"wrote {output}", err=True)


def _change(old_plan_file: str | None, old_scene_file: str | None, scene, plan):  # type: ignore[no-untyped-def]
    """The repair to draw: the old plan's remaining route and what changed since its scene."""
    if old_plan_file is None or old_scene_file is None:
        return None
    from sgplan.load import load_any
    from sgplan.plan import load_plan
    from sgplan.render.change import change_of

    return change_of(load_any(old_scene_file)[0], scene, load_plan(old_plan_file), plan)
