"""`sgplan convert IN -o OUT.json`: any readable scene to `sgplan-scene/1`."""

from __future__ import annotations

import click

from sgplan.collector import paused_command
from sgplan.commands._options import PATH, example


@click.command(epilog=example("sgplan convert problems/scenes/b45_mesh_places.json -o b45.scene.json"))
@click.argument("src", type=PATH)
@click.option("-o", "--output", required=True, type=PATH, help="Output scene JSON; '-' for stdout.")
@click.option("--traversable", default=None, help="Comma-separated terrain classes to treat as traversable (Hydra input).")
@paused_command
def command(src: str, output: str, traversable: str | None) -> None:
    """Convert SRC (native or Hydra / Spark-DSG; `-`: stdin) to the native scene format."""
    from sgplan.io import check_outputs
    from sgplan.scene.load import load_scene
    from sgplan.scene.native import write_scene

    check_outputs((output,), inputs=(src,))  # before the work: a converted scene is not lost to a typo
    trav = None if traversable is None else [t.strip() for t in traversable.split(",") if t.strip()]
    scene = load_scene(src, traversable=trav)
    write_scene(scene, output)
    click.echo(f"wrote {output}: {len(scene.places)} places, {len(scene.objects)} objects", err=True)
