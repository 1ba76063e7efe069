"""`sgplan info FILE`: counts for a scene or problem file."""

from __future__ import annotations

import json

import click

from sgplan.commands._options import PATH, example


@click.command(epilog=example("sgplan info problems/alley.problem.json", "sgplan generate grid --seed 1 -o - | sgplan info -"))
@click.argument("file", type=PATH)
@click.option("--json", "as_json", is_flag=True, help="Print the counts as one JSON object.")
def command(file: str, as_json: bool) -> None:
    """Print places, edges, objects, regions, components and traversable area of FILE (`-`: stdin;
    for a problem with a mesh, also the number of obstacles cut from it)."""
    from sgplan.load import load_any

    scene, prob = load_any(file)
    counts = scene.counts()
    if prob is not None:
        counts = {**counts, "suspicious": len(prob.suspicious), "start_place": prob.start_place.id}
        if prob.mesh is not None:  # connected obstacles cut from the mesh at the robot's height
            counts["mesh_obstacles"] = scene.mesh_obstacle_count
    if as_json:
        click.echo(json.dumps(counts))
        return
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"{scene.name} ({file})")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in counts.items():
        t.add_row(k, f"{v:,.3f}" if isinstance(v, float) else str(v))
    Console().print(t)
