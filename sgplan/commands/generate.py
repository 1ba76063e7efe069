"""`sgplan generate KIND --seed N -o FILE [--size N] [--mesh FILE]`: write a procedural
sgplan-scene/1 map (and, for office and city, a mesh of its walls)."""

from __future__ import annotations

from pathlib import Path

import click

from sgplan.commands._options import PATH, SEED, example
from sgplan.scene.generators import KINDS


@click.command(epilog=example("sgplan generate grid --seed 1 -o grid.scene.json"))
@click.argument("kind", type=click.Choice(KINDS))
@click.option("--seed", type=SEED, default=0, show_default=True, help="Random seed, 0 to 2^32-1; same seed, same file.")
@click.option("-o", "--output", "output", type=PATH, required=True, help="Scene JSON to write; '-' for stdout.")
@click.option("--size", type=click.IntRange(1, 200), default=None, help="1-200; grid: side length in cells (default 10); kitti: junctions per side (default 10).")
@click.option("--mesh", "mesh_out", type=PATH, default=None,
              help="Also write the walls (office) or buildings (city) as a mesh: .ply, .obj, .glb or .stl.")
def command(kind: str, seed: int, output: str, size: int | None, mesh_out: str | None) -> None:
    """Generate a map of KIND (alley, grid, office, city, kitti) and write it as sgplan-scene/1 JSON."""
    from sgplan.errors import InputError
    from sgplan.io import check_outputs, write_outputs
    from sgplan.scene.generators import MESH_KINDS, generate, generate_mesh
    from sgplan.scene.mesh import MESH_SUFFIXES
    from sgplan.scene.native import scene_bytes

    if size is not None and kind not in ("grid", "kitti"):
        raise click.UsageError(f"--size applies to the grid and kitti kinds only, not {kind!r}")
    if mesh_out is not None and kind not in MESH_KINDS:
        raise InputError(f"--mesh applies to {' and '.join(MESH_KINDS)} only, not {kind!r}")
    if mesh_out is not None and Path(mesh_out).suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"--mesh {mesh_out}: the name must end in one of {', '.join(MESH_SUFFIXES)}")
    check_outputs((output, mesh_out))
    scene = generate(kind, seed=seed, size=size)
    outputs = {output: scene_bytes(scene)}
    if mesh_out is not None:
        from sgplan.scene.generators.meshes import mesh_bytes

        mesh = generate_mesh(kind, scene)
        outputs[mesh_out] = mesh_bytes(mesh, Path(mesh_out).suffix)
    write_outputs(outputs)  # the scene and its mesh: both or neither
    if mesh_out is not None:
        click.echo(f"wrote {mesh_out}: {len(mesh.faces):,} triangles", err=True)
    c = scene.counts() if len(scene.places) < 5000 else {"places": len(scene.places), "objects": len(scene.objects)}
    click.echo(f"wrote {output}: {kind} seed={seed}, " + ", ".join(f"{k}={v}" for k, v in c.items()), err=True)
