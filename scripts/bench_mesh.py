"""Benchmark the mesh layer on the generated city: read its mesh, cut it to the robot's height
band, and take it out of free space.

    python scripts/bench_mesh.py [--runs 3] [--seed 0] [--json] [--db bench.sqlite]

The city scene and its mesh (`sgplan generate city --mesh`, PLY) are written once; each run then
happens in a fresh process (sgplan.bench.fresh) so its peak resident memory belongs to that run:
read the mesh with trimesh, slice it to the slab and project it (`mesh_footprint`), then subtract
the obstacles grown by the robot radius from the union of the traversable places. Reports the
median over the runs. Target: read + slice + subtract <= 2 s, peak memory <= 1 GiB (the import
of trimesh and shapely is a once-per-process cost, reported apart as import_s).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from sgplan.bench import Limits, record_component
from sgplan.bench.timing import fresh

TIME_LIMIT_S = 2.0
MEMORY_LIMIT_MIB = 1024.0
ROBOT_RADIUS, ROBOT_HEIGHT = 0.3, 1.0


def one_run(scene_path: str, mesh_path: str) -> dict[str, float]:
    from sgplan.bench.timing import Laps

    laps = Laps()
    with laps("import_s"):  # imported before the stages' clocks start; reported apart
        import shapely
        import trimesh  # noqa: F401
        import trimesh.exchange.ply  # noqa: F401

        from sgplan.space import _grown
        from sgplan.scene.load import load_scene
        from sgplan.scene.mesh import load_mesh, project, slab_triangles, tiles

    scene = load_scene(scene_path)
    free_before = scene.traversable_union  # the places' union is not part of the mesh's cost
    with laps("read_s"):
        mesh = load_mesh(mesh_path)
    with laps("slice_s"):
        tri = slab_triangles(mesh, 0.0, ROBOT_HEIGHT)
        pieces = tiles(project(tri))
    with laps("subtract_s"):
        # Free space for a robot of this radius: the pieces' union grown as the obstacles are.
        grown = shapely.buffer(shapely.union_all(pieces), _grown(ROBOT_RADIUS), quad_segs=8)
        free = free_before.difference(grown)
    s = laps.seconds
    return {
        **s,
        "total_s": s["read_s"] + s["slice_s"] + s["subtract_s"],
        "triangles": float(len(mesh.faces)),
        "slab_triangles": float(len(tri)),
        "obstacle_pieces": float(len(pieces)),
        "free_area_m2": float(free.area),
        "free_area_before_m2": float(free_before.area),
    }


def run(seed: int, runs: int) -> dict[str, float]:
    from sgplan.io import atomic_write_bytes
    from sgplan.scene.generators import generate, generate_mesh
    from sgplan.scene.generators.meshes import mesh_bytes
    from sgplan.scene.native import write_scene

    with tempfile.TemporaryDirectory() as tmp:
        scene_path, mesh_path = Path(tmp) / "city.scene.json", Path(tmp) / "city.ply"
        scene = generate("city", seed=seed)
        write_scene(scene, scene_path)
        atomic_write_bytes(mesh_path, mesh_bytes(generate_mesh("city", scene), ".ply"))
        mesh_mib = mesh_path.stat().st_size / 2**20
        # a clean interpreter per run: fair memory peaks; the stages are timed inside it
        _whole, measured = fresh(one_run, {"scene_path": str(scene_path), "mesh_path": str(mesh_path)},
                                 Limits(time_s=300, memory_mb=None), runs)
        for m in measured:
            if m.status != "ok":
                raise SystemExit(f"benchmark run failed: {m.status} {m.error}")
        results = [{**m.value, "peak_rss_mib": m.peak_mb} for m in measured]
    med = {k: statistics.median(r[k] for r in results) for k in results[0]}
    return {**med, "mesh_file_mib": mesh_mib}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print the medians as one JSON object")
    ap.add_argument("--db", default=None, help="also store the medians in this results database (suite components)")
    args = ap.parse_args()
    med = run(args.seed, args.runs)
    if args.db:
        record_component(args.db, "mesh", {"map": "city", "seed": args.seed, "runs": args.runs}, med, peak_mb=med["peak_rss_mib"])
    ok = med["total_s"] <= TIME_LIMIT_S and med["peak_rss_mib"] <= MEMORY_LIMIT_MIB
    if args.json:
        print(json.dumps({"map": "city", "seed": args.seed, "runs": args.runs, **med, "within_targets": ok}))
    else:
        from rich.console import Console
        from rich.table import Table

        t = Table(title=f"city seed={args.seed} mesh: median of {args.runs} runs")
        t.add_column("measure")
        t.add_column("median", justify="right")
        t.add_column("target", justify="right")
        targets = {"total_s": "<= 2 s", "peak_rss_mib": "<= 1024 MiB"}
        for k, v in med.items():
            t.add_row(k, f"{v:.3f}" if k.endswith(("_s", "_mib")) else f"{v:,.0f}", targets.get(k, ""))
        Console().print(t)
        print("within targets" if ok else "OUTSIDE TARGETS")
    if not ok:  # with --json too: a non-zero exit says why on stderr
        print(f"{Path(__file__).name}: outside its targets (see the table or the JSON's within_targets)", file=sys.stderr)
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
