"""`sgplan generate KIND --seed N -o FILE [--size N]`: write a procedural sgplan-scene/1 map."""

from __future__ import annotations

import click

from sgplan.commands._options import SEED, example
from sgplan.scene.generators import KINDS


@click.command(epilog=example("sgplan generate grid --seed 1 -o grid.scene.json"))
@click.argument("kind", type=click.Choice(KINDS))
@click.option("--seed", type=SEED, default=0, show_default=True, help="Random seed, 0 to 2^32-1; same seed, same file.")
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False), required=True, help="Scene JSON to write; '-' for stdout.")
@click.option("--size", type=click.IntRange(1, 200), default=None, help="Side length in cells, 1-200 (grid only; default 10).")
def command(kind: str, seed: int, output: str, size: int | None) -> None:
    """Generate a map of KIND (alley, grid, office, city) and write it as sgplan-scene/1 JSON."""
    from sgplan.scene.generators import generate
    from sgplan.scene.native import write_scene

    if size is not None and kind != "grid":
        raise click.UsageError(f"--size applies to the grid kind only, not {kind!r}")
    scene = generate(kind, seed=seed, size=size)
    write_scene(scene, output)
    c = scene.counts() if len(scene.places) < 5000 else {"places": len(scene.places), "objects": len(scene.objects)}
    click.echo(f"wrote {output}: {kind} seed={seed}, " + ", ".join(f"{k}={v}" for k, v in c.items()), err=True)
