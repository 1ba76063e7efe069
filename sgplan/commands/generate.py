"""`sgplan generate KIND --seed N -o FILE [--size N]`: write a procedural sgplan-scene/1 map."""

from __future__ import annotations

import click

from sgplan.scene.generators import KINDS


@click.command()
@click.argument("kind", type=click.Choice(KINDS))
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed; same seed, same file.")
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False), required=True, help="Scene JSON to write.")
@click.option("--size", type=click.IntRange(min=1), default=None, help="Side length in cells (grid only; default 10).")
def command(kind: str, seed: int, output: str, size: int | None) -> None:
    """Generate a map of KIND (alley, grid, office, city) and write it as sgplan-scene/1 JSON."""
    from sgplan.scene.generators import generate
    from sgplan.scene.native import write_scene

    if size is not None and kind != "grid":
        raise click.UsageError(f"--size applies to the grid kind only, not {kind!r}")
    scene = generate(kind, seed=seed, size=size)
    write_scene(scene, output)
    c = scene.counts() if len(scene.places) < 5000 else {"places": len(scene.places), "objects": len(scene.objects)}
    click.echo(f"wrote {output}: {kind} seed={seed}, " + ", ".join(f"{k}={v}" for k, v in c.items()))
