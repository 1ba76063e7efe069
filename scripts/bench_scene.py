"""Benchmark the city map: generation, writing, and loading (parse + place graph + spatial index).

    python scripts/bench_scene.py [--runs 3] [--seed 0] [--kind city] [--json] [--db bench.sqlite]

Each run happens in a fresh process (sgplan.bench.fresh) so its peak resident memory (getrusage
ru_maxrss, which includes GEOS allocations that tracemalloc cannot see) belongs to that run alone.
Reports the median over the runs; with --db the medians are also stored as suite `components`.
Targets: every stage <= 10 s, peak memory <= 1 GiB.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from sgplan.bench import Limits, record_component
from sgplan.bench.timing import Laps, fresh

TIME_LIMIT_S = 10.0
MEMORY_LIMIT_MIB = 1024.0


def one_run(kind: str, seed: int) -> dict[str, float]:
    from sgplan.scene.generators import generate
    from sgplan.scene.load import load_scene
    from sgplan.scene.native import write_scene

    laps = Laps()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{kind}.scene.json"
        with laps("generate_s"):
            scene = generate(kind, seed=seed)
        with laps("write_s"):
            write_scene(scene, path)
        with laps("load_s"):
            loaded = load_scene(path)
            _ = loaded.graph, loaded.place_index, loaded.object_index
            loaded.place_at(*loaded.places[len(loaded.places) // 2].centroid)  # builds the place STRtree
            if loaded.objects:
                loaded.objects_intersecting(loaded.places[0].polygon)  # builds the object STRtree
        size = path.stat().st_size
    return {
        **laps.seconds,
        "file_mib": size / 2**20,
        "places": len(loaded.places),
        "edges": len(loaded.edges),
        "objects": len(loaded.objects),
    }


def run(kind: str, seed: int, runs: int) -> dict[str, float]:
    # a clean interpreter per run: fair memory peaks; the stages are timed inside it
    _whole, measured = fresh(one_run, {"kind": kind, "seed": seed}, Limits(time_s=600, memory_mb=None), runs)
    for m in measured:
        if m.status != "ok":
            raise SystemExit(f"benchmark run failed: {m.status} {m.error}")
    results = [{**m.value, "peak_rss_mib": m.peak_mb} for m in measured]
    return {k: statistics.median(r[k] for r in results) for k in results[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kind", default="city", choices=["alley", "grid", "office", "city"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print the medians as one JSON object")
    ap.add_argument("--db", default=None, help="also store the medians in this results database (suite components)")
    args = ap.parse_args()
    med = run(args.kind, args.seed, args.runs)
    if args.db:
        record_component(args.db, "scene", {"map": args.kind, "seed": args.seed, "runs": args.runs}, med, peak_mb=med["peak_rss_mib"])
    ok = all(med[k] <= TIME_LIMIT_S for k in ("generate_s", "write_s", "load_s")) and med["peak_rss_mib"] <= MEMORY_LIMIT_MIB
    if args.json:
        print(json.dumps({"kind": args.kind, "seed": args.seed, "runs": args.runs, **med, "within_targets": ok}))
    else:
        from rich.console import Console
        from rich.table import Table

        t = Table(title=f"{args.kind} seed={args.seed}: median of {args.runs} runs, each stage timed in-process in a fresh process")
        t.add_column("measure")
        t.add_column("median", justify="right")
        t.add_column("target", justify="right")
        for k, target in (("generate_s", "<= 10 s"), ("write_s", "<= 10 s"), ("load_s", "<= 10 s"), ("peak_rss_mib", "<= 1024 MiB")):
            t.add_row(k, f"{med[k]:.3f}", target)
        for k in ("file_mib", "places", "edges", "objects"):
            t.add_row(k, f"{med[k]:.2f}" if k == "file_mib" else f"{int(med[k])}", "")
        Console().print(t)
        print("within targets" if ok else "OUTSIDE TARGETS")
    if not ok:  # with --json too: a non-zero exit says why on stderr
        print(f"{Path(__file__).name}: outside its targets (see the table or the JSON's within_targets)", file=sys.stderr)
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
