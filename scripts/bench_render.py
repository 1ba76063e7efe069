"""Benchmark `sgplan.render.render` on a scene or problem; prints the median of a few runs.

    python scripts/bench_render.py [problems/city.problem.json] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from sgplan.load import load_any
from sgplan.render import render


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("file", nargs="?", default="problems/city.problem.json")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    scene, problem = load_any(args.file)
    times = []
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "x.png"
        for _ in range(args.repeat):
            t = time.perf_counter()
            render(scene, out, problem=problem)
            times.append(time.perf_counter() - t)
        size = out.stat().st_size
    print(f"render {args.file}: {len(scene.places):,} places, median {statistics.median(times):.2f} s "
          f"(min {min(times):.2f}, max {max(times):.2f}) over {args.repeat} runs, PNG {size / 1024:.0f} KiB")


if __name__ == "__main__":
    main()
