"""Benchmark the motion planner on the generated city map.

Mid level: median A* time (place search incl. blocked-border marking) over random pairs.
Low level: median trajectory time (corridor, shortcut, OMPL repair) for ~1 km routes.

    python scripts/bench_motion.py [--seed 1] [--pairs 100] [--long 20] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import random

from rich.console import Console
from rich.table import Table

from sgplan.bench.timing import IN_PROCESS, Laps, Timing
from sgplan.motion import Draw, MotionPlanner, sample_poses_in_place
from sgplan.problem import Robot
from sgplan.scene.generators import generate


def _points(scene, robot, rng: random.Random, k: int) -> list[tuple[float, float]]:
    pts: list[tuple[float, float]] = []
    while len(pts) < k:
        p = rng.choice(scene.places)
        pts.extend(sample_poses_in_place(scene, robot, p.id, Draw({}, rng, 1)))
    return pts


def _stats(xs: list[float]) -> dict[str, float]:
    """The planner's own times of each query's levels, measured inside this process."""
    return Timing(tuple(xs), IN_PROCESS).stats()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1, help="city map seed")
    ap.add_argument("--pairs", type=int, default=100, help="random pairs for the mid level")
    ap.add_argument("--long", type=int, default=20, help="pairs 0.9-1.1 km apart for the low level")
    ap.add_argument("--state-space", default="rv2", choices=["rv2", "dubins", "reedsshepp"])
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args()

    laps = Laps()
    with laps("generate_s"):
        scene = generate("city", args.seed)
    robot = Robot(start=(0.0, 0.0, 0.0), radius=0.3, inspect_range=3.0, reach=1.0)
    mp = MotionPlanner(scene, robot, seed=args.seed, state_space=args.state_space)
    with laps("prepare_s"):
        mp.index, mp.pieces  # one-off per-scene preparation, reported separately

    rng = random.Random(args.seed)
    pts = _points(scene, robot, rng, max(2 * args.pairs, 400))
    pairs = [(pts[2 * i], pts[2 * i + 1]) for i in range(args.pairs)]
    mid, mid_total, ok_mid = [], [], 0
    for a, b in pairs:
        r = mp.plan(a, b)
        mid.append(r.time_mid)
        mid_total.append(r.time_mid + r.time_low)
        ok_mid += r.ok

    long_pairs = []
    for a in pts:
        for b in pts:
            if 900.0 <= math.dist(a, b) <= 1100.0:
                long_pairs.append((a, b))
                break
        if len(long_pairs) >= args.long:
            break
    low, total, ompl, ok_long, lengths = [], [], 0, 0, []
    for a, b in long_pairs:
        r = mp.plan(a, b)
        low.append(r.time_low)
        total.append(r.time_mid + r.time_low)
        ompl += r.used_ompl
        ok_long += r.ok
        if r.ok:
            lengths.append(sum(math.dist(p, q) for p, q in zip(r.path, r.path[1:])) / math.dist(a, b))

    out = {
        "scene": {"kind": "city", "seed": args.seed, **scene.counts(), **laps.seconds},
        "mid_level_random_pairs": {**_stats(mid), "ok": ok_mid},
        "total_random_pairs": _stats(mid_total),
        "low_level_1km": {**_stats(low), "ok": ok_long, "used_ompl": ompl},
        "total_1km": _stats(total),
        "path_length_over_straight_1km": _stats(lengths),
        "state_space": args.state_space,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    table = Table(title=f"motion planning on city seed {args.seed} ({scene.counts()['places']} places)")
    for col in ("measure", "n", "median", "p90", "max", "notes"):
        table.add_column(col)
    rows = [
        ("mid level, random pairs (s)", out["mid_level_random_pairs"], f"ok {ok_mid}/{len(pairs)}"),
        ("mid+low, random pairs (s)", out["total_random_pairs"], ""),
        ("low level, 0.9-1.1 km (s)", out["low_level_1km"], f"ok {ok_long}/{len(long_pairs)}, OMPL {ompl}"),
        ("mid+low, 0.9-1.1 km (s)", out["total_1km"], ""),
        ("path / straight, 1 km", out["path_length_over_straight_1km"], ""),
    ]
    for name, s, note in rows:
        table.add_row(name, str(s.get("n", 0)), *(f"{s[k]:.4f}" if k in s else "-" for k in ("median", "p90", "max")), note)
    Console().print(table)
    Console().print(f"scene generation {laps.seconds['generate_s']:.2f} s, planner preparation {laps.seconds['prepare_s']:.2f} s; every time measured in-process")


if __name__ == "__main__":
    main()
