"""Loading a scene and building what a solve's first goal needs, old and new code in turn.

    python scripts/bench_load.py SCENE [SCENE ...] [--old TREE] [--new TREE] [--runs 2]

Each run is a fresh interpreter with TREE first on PYTHONPATH that times, with `perf_counter`,
`load_any(SCENE)` (JSON parse, scene model and its validation), then the `SceneContext`'s place
index (`PlaceIndex`) and piece graph (`FreePieces`: which places meet, the objects per place),
for a robot of the default body. The trees run in turn, run by run, so that a drift in the
machine's speed touches both; the table gives each run and the ratio new/old of the totals'
medians.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

_PROBE = """
import json, sys, time
from sgplan.load import load_any
from sgplan.motion.context import SceneContext
from sgplan.problem import Robot
t0 = time.perf_counter()
scene, prob = load_any(sys.argv[1])
t1 = time.perf_counter()
ctx = SceneContext(scene, prob.robot if prob else Robot(start=(0.0, 0.0, 0.0)))
ctx.index
t2 = time.perf_counter()
ctx.pieces
t3 = time.perf_counter()
print(json.dumps({"load": t1 - t0, "index": t2 - t1, "pieces": t3 - t2, "total": t3 - t0}))
"""


def _run(tree: Path, scene: str) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", _PROBE, scene], env=env, capture_output=True, text=True, check=True, timeout=900)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--old", type=Path, default=None, help="a second source tree, run in turn with --new")
    ap.add_argument("--new", type=Path, default=Path(__file__).resolve().parents[1])
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    trees = [("new", args.new)] + ([("old", args.old)] if args.old else [])
    print(f"load average {os.getloadavg()[0]:.2f}")
    for scene in args.scenes:
        totals: dict[str, list[float]] = {name: [] for name, _t in trees}
        for _ in range(args.runs):
            for name, tree in trees:
                r = _run(tree, scene)
                totals[name].append(r["total"])
                print(f"{Path(scene).name} {name}: load {r['load']:.2f} s, index {r['index']:.2f} s, "
                      f"pieces {r['pieces']:.2f} s, total {r['total']:.2f} s")
        if args.old:
            print(f"{Path(scene).name} new/old {statistics.median(totals['new']) / statistics.median(totals['old']):.2f}")


if __name__ == "__main__":
    main()
