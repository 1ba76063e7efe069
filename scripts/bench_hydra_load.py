"""Median wall time to load each real Hydra scene graph: spark_dsg read vs. the whole load_hydra.

Usage: python scripts/bench_hydra_load.py [--repeat N] [FILE ...]  (default: tests/data/real/*.json)
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from sgplan.scene.hydra import load_hydra, read_dsg

DEFAULT = sorted((Path(__file__).resolve().parent.parent / "tests" / "data" / "real").glob("*.json"))


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"{'file':40s} {'places':>7s} {'edges':>7s} {'read s':>8s} {'load s':>8s}")
    for f in args.files:
        scene = load_hydra(f)
        read = _median(lambda: read_dsg(f), args.repeat)
        full = _median(lambda: load_hydra(f), args.repeat)
        print(f"{f.name:40s} {len(scene.places):7d} {len(scene.edges):7d} {read:8.3f} {full:8.3f}")


if __name__ == "__main__":
    main()
