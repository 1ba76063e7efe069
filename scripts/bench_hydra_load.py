"""Median wall time to load each real Hydra scene graph: spark_dsg read vs. the whole load_hydra.

Usage: python scripts/bench_hydra_load.py [--repeat N] [FILE ...]  (default: tests/data/real/*.json)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sgplan.bench.timing import IN_PROCESS, in_process
from sgplan.scene.hydra import load_hydra, read_dsg

DEFAULT = sorted((Path(__file__).resolve().parent.parent / "tests" / "data" / "real").glob("*.json"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"medians of {args.repeat} runs, {IN_PROCESS}")
    print(f"{'file':40s} {'places':>7s} {'edges':>7s} {'read s':>8s} {'load s':>8s}")
    for f in args.files:
        scene = load_hydra(f)
        read = in_process(lambda: read_dsg(f), args.repeat)[0].median
        full = in_process(lambda: load_hydra(f), args.repeat)[0].median
        print(f"{f.name:40s} {len(scene.places):7d} {len(scene.edges):7d} {read:8.3f} {full:8.3f}")


if __name__ == "__main__":
    main()
