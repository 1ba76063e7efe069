"""Time an update of a few objects applied to a held scene context, against loading the scene and
building its context afresh (issue 26: at most 5% on kitti 100x100).

    python scripts/bench_update.py [--map kitti100] [--objects 10] [--doors 0] [--rounds 5] [--dir /tmp/sgplan-maps]

Both sides in one run, in turn per round. Fresh: `load_problem` (the scene file read and checked)
and the context's place index, piece graph and verifier index built. Update: the `changes` body
(a third of the objects moved by 1-3 m, a third removed, a third added next to them, and
`--doors` places' traversable flags flipped) applied
(`apply_changes`), its `sgplan-diff/1` computed, and the held context carried over
(`SceneContext.updated`). Then one solve on each context of the same goal, whose plans must be
equal (the incremental context plans as a fresh one). Prints the medians and the ratio.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import time
from pathlib import Path

from sgplan.affects import on_scene
from sgplan.bench.maps import prepare
from sgplan.motion.context import SceneContext
from sgplan.problem import Problem, load_problem
from sgplan.scene.changes import apply_changes
from sgplan.scene.diff import diff_scenes
from sgplan.scene.native import scene_to_dict
from sgplan.solve.solver import solve
from sgplan.task import TaskPlanner
from sgplan.verify import SceneIndex


def built(problem: Problem) -> SceneContext:
    ctx = SceneContext(problem.scene, problem.robot)
    ctx.pieces  # noqa: B018  (built on first use: the index, then the piece graph)
    ctx.kept("verify.SceneIndex", lambda: SceneIndex(problem.scene, problem.robot))
    return ctx


def changes(problem: Problem, n: int, rng: random.Random, doors: int = 0) -> dict:
    data = scene_to_dict(problem.scene)
    objs = data["objects"]
    picked = rng.sample([o for o in objs if o["id"] not in problem.suspicious], n)
    third = max(1, n // 3)
    moved = [dict(o, position=[o["position"][0] + rng.uniform(1, 3), o["position"][1], o["position"][2]]) for o in picked[:third]]
    added = [dict(o, id=f"NEW{rng.getrandbits(32):08x}{k}", position=[o["position"][0] + 0.5, o["position"][1] + 0.5, 0.0]) for k, o in enumerate(picked[third:2 * third])]
    start = problem.start_place.id
    flipped = [dict(p, traversable=not p["traversable"]) for p in rng.sample([p for p in data["places"] if p["id"] != start], doors)]
    return {"objects": {"change": moved, "add": added, "remove": [o["id"] for o in picked[2 * third:n]]},
            "places": {"change": flipped}}


def one_round(path: Path, held: SceneContext, problem: Problem, n: int, rng: random.Random,
              doors: int) -> tuple[float, float, SceneContext, Problem]:
    t0 = time.perf_counter()
    fresh_problem = load_problem(path)
    built(fresh_problem)
    t_fresh = time.perf_counter() - t0
    body = changes(problem, n, rng, doors)
    t0 = time.perf_counter()
    new = apply_changes(problem.scene, body)
    diff_scenes(problem.scene, new)
    ctx = held.updated(new)
    t_update = time.perf_counter() - t0
    return t_fresh, t_update, ctx, on_scene(problem, new)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", default="kitti100")
    ap.add_argument("--objects", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--doors", type=int, default=0, help="also flip this many places' traversable flag")
    ap.add_argument("--dir", default="/tmp/sgplan-maps")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    path = prepare(args.map, args.dir)
    problem = load_problem(path)
    held = built(problem)
    fresh_t, update_t, same = [], [], []
    with TaskPlanner() as tp:
        for _ in range(args.rounds):
            tf, tu, held, new_problem = one_round(path, held, problem, args.objects, rng, args.doors)
            fresh_t.append(tf)
            update_t.append(tu)
            a = solve(new_problem, task_planner=tp, context=held).plan.to_dict()
            b = solve(new_problem, task_planner=tp, context=built(new_problem)).plan.to_dict()
            a.pop("stats"), b.pop("stats")
            same.append(a == b)
            problem = new_problem
    f, u = statistics.median(fresh_t), statistics.median(update_t)
    print(json.dumps({"map": args.map, "objects": args.objects, "doors": args.doors, "rounds": args.rounds, "fresh_s": round(f, 4), "update_s": round(u, 4),
                      "ratio": round(u / f, 4), "fresh_all": [round(x, 3) for x in fresh_t], "update_all": [round(x, 4) for x in update_t],
                      "plans_equal": same}))
    return 0 if all(same) else 1


if __name__ == "__main__":
    raise SystemExit(main())
