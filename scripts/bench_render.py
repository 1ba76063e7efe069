"""Benchmark `sgplan.render.render` on a scene or problem; prints the median of a few runs.

    python scripts/bench_render.py [problems/city.problem.json] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from sgplan.load import load_any
from sgplan.bench.timing import in_process
from sgplan.render import render


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("file", nargs="?", default="problems/city.problem.json")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    scene, problem = load_any(args.file)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "x.png"
        timing, _ = in_process(lambda: render(scene, out, problem=problem), args.repeat)
        size = out.stat().st_size
    print(timing.line(f"render {args.file} ({len(scene.places):,} places)") + f"; PNG {size / 1024:.0f} KiB")


if __name__ == "__main__":
    main()
