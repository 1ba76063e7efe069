"""Repair against a fresh solve, side by side, on warm contexts: a change that leaves the plan valid.

    python scripts/bench_repair.py [--maps city,kitti100] [--goals 5] [--repeats 5] [--dir DIR]

For each map, `--goals` (2,2) visit/avoid goals from clear starts (the scale suite's sampling) are
solved; the first half of each plan's motion steps (rounded down) is taken as done and a barrel appears far from the route
(an object off the route: the remaining plan stays valid). Timed per goal, in one process, in
turn: `sgplan.repair.repair` on the new scene with that scene's warm `SceneContext` (the first
call warms it; the median of `--repeats` calls after it), as a session calls it (`verified=True`:
the plan was solved for the problem, so an untouched remainder is kept without replaying it) and
with the remaining steps replayed in full, and a fresh `solve` of the same new problem (the same
progress) with the same warm context and task planner. Prints one row per map: the medians, the
ratio of repair to fresh solve, and the planner calls repair made (0 expected). The new scene is
`SceneGraph.with_objects` of the old one, as the session's object updates build it.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path


def far_object(scene, plan):  # type: ignore[no-untyped-def]
    """A barrel at the traversable place centroid farthest from every point of the plan."""
    from sgplan.plan import FollowPath
    from sgplan.scene.model import SceneObject

    import numpy as np
    import shapely

    route = shapely.linestrings([p for m in plan.motion if isinstance(m, FollowPath) for p in m.path])
    cands = [p for p in scene.places if p.traversable][::max(1, len(scene.places) // 2000)]  # a sample: far is enough
    d = shapely.distance(shapely.points(np.array([p.centroid for p in cands])), route)
    best = next(cands[i] for i in np.argsort(-d) if scene.place_at(*cands[i].centroid) is cands[i])
    x, y = best.centroid
    return SceneObject("BENCH_NEW", "barrel", (x, y, 0.0), 0.3, place=best.id)


def with_object(scene, obj):  # type: ignore[no-untyped-def]
    return scene.with_objects((*scene.objects, obj))


def bench_map(name: str, goals: int, repeats: int, directory: Path) -> dict[str, float]:
    from sgplan.bench.maps import prepare, start_points
    from sgplan.bench.sampler import sample_goal
    from sgplan.goals import format_goal
    from sgplan.motion import SceneContext
    from sgplan.problem import load_problem
    from sgplan.progress import advance
    from sgplan.repair import repair
    from sgplan.solve import SolveOptions, solve
    from sgplan.task import TaskPlanner

    base = load_problem(prepare(name, directory))
    opts = SolveOptions(time_limit=120)
    rows = []
    with TaskPlanner() as tp:
        ctx = SceneContext(base.scene, base.robot)
        for seed, start in enumerate(start_points(base.scene, base.suspicious, goals, seed=1)):
            goal = format_goal(sample_goal(base.scene, {}, base.scene.place_at(*start).id, 2, 2, seed=seed, kinds=("visit", "avoid")))
            prob = replace(base, goal=goal, robot=replace(base.robot, start=(*start, 0.0)))
            plan = solve(prob, opts, task_planner=tp, context=ctx).plan
            if plan.status != "solved" or not plan.motion:
                continue
            done = len(plan.motion) // 2  # half the steps done (none of a one-step plan)
            new_scene = with_object(base.scene, far_object(base.scene, plan))
            new_ctx = SceneContext(new_scene, base.robot)
            repair(prob, plan, done, scene=new_scene, context=new_ctx, options=opts, task_planner=tp)  # warms new_ctx
            times, full, calls = [], [], 0
            for _ in range(repeats):
                for verified, into in ((True, times), (False, full)):
                    t = time.perf_counter()
                    got = repair(prob, plan, done, scene=new_scene, context=new_ctx, options=opts, task_planner=tp, verified=verified)
                    into.append(time.perf_counter() - t)
                    calls += int(got.plan.stats.get("planner_calls", 0))
                    assert got.plan.repair and got.plan.repair["kept"] == len(got.plan.actions), got.plan.repair
            rest = advance(replace(prob, scene=new_scene), plan, done)
            t = time.perf_counter()
            fresh = solve(rest, opts, task_planner=tp, context=new_ctx).plan
            fresh_t = time.perf_counter() - t
            rows.append((statistics.median(times), fresh_t, calls, fresh.status, statistics.median(full)))
            print(f"{name} goal {seed}: repair {1000 * rows[-1][0]:.1f} ms ({1000 * rows[-1][4]:.1f} ms replaying the rest), "
                  f"fresh {1000 * fresh_t:.1f} ms ({fresh.status})", file=sys.stderr, flush=True)
    rep = statistics.median(r[0] for r in rows)
    fr = statistics.median(r[1] for r in rows)
    return {"goals": len(rows), "repair_ms": 1000 * rep, "fresh_ms": 1000 * fr, "ratio": rep / fr,
            "planner_calls": sum(r[2] for r in rows), "replayed_ms": 1000 * statistics.median(r[4] for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="city,kitti100")
    ap.add_argument("--goals", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dir", default=None)
    a = ap.parse_args()
    directory = Path(a.dir) if a.dir else Path(tempfile.mkdtemp(prefix="sgplan-repair-"))
    print("| map | goals | repair median (ms) | repair, the rest replayed (ms) | fresh solve median (ms) | ratio | repair planner calls |")
    print("|---|---|---|---|---|---|---|")
    for name in a.maps.split(","):
        r = bench_map(name, a.goals, a.repeats, directory)
        print(f"| {name} | {r['goals']} | {r['repair_ms']:.1f} | {r['replayed_ms']:.1f} | {r['fresh_ms']:.1f} | {r['ratio']:.3f} | "
              f"{r['planner_calls']} |", flush=True)


if __name__ == "__main__":
    main()
