"""Decided retrieval on real scenes: how many sampled goals end solved or infeasible, and how fast.

    python scripts/bench_decided.py [--goals 30] [--scenes b45,mp3d,apartment] [--time-limit 30]
                                    [--direct-limit 120] [--seeds 0,1,2] [--crowded] [--jsonl FILE]

Each case (`sgplan.bench.realcases.retrieval_cases`): every object that stands in a place is
movable, the goal puts one of them 1-4 place-graph hops from where it stands, every odd case
also visits a place; the start is drawn clear of every object. `--crowded` draws the target
places from the five places of each scene that hold the most objects (`crowded_places`). Each
seed of `--seeds` is one set of goals; a scene's summary line covers all of them. The relaxed
encoding solves each case in `--time-limit` seconds (one Fast Downward worker pool and one scene context per scene, as
a service would). Every solved plan is verified again; every infeasible one must carry an
explanation, and is then given to the direct encoding for `--direct-limit` seconds, which must not
solve it (0 skips that check). One JSON line per case, then one summary line per scene. The
garbage collector is as `sgplan solve --goals` has it (`sgplan.collector`), since sgplan's library
calls leave it alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sgplan.bench.realcases import retrieval_cases, retrieval_problem
from sgplan.bench.timing import IN_PROCESS, Timing
from sgplan.collector import kept_build, long_lived
from sgplan.load import load_any
from sgplan.motion import SceneContext
from sgplan.problem import Problem
from sgplan.solve import SolveOptions, solve
from sgplan.task import TaskPlanner
from sgplan.verify import verify_plan

REAL = Path(__file__).resolve().parent.parent / "tests" / "data" / "real"
SCENES = {"b45": "b45_mesh_places.json", "mp3d": "mp3d_x8F5xyUWy9e_places3d.json", "apartment": "uhumans_apartment_places3d.json"}


def run_case(problem: Problem, time_limit: float, direct_limit: float, planner: TaskPlanner, context: SceneContext) -> dict:
    plan = solve(problem, SolveOptions(time_limit=time_limit), task_planner=planner, context=context).plan
    row = {"case": problem.name, "goal": problem.goal, "status": plan.status, "time_s": plan.stats.get("time_total"),
           "skeletons": plan.stats.get("skeletons_tried"), "facts_learnt": plan.stats.get("facts_learnt"),
           "reasons": [r.kind for r in plan.explanation]}
    if plan.status == "solved":
        row["valid"] = verify_plan(plan, problem).valid
    if plan.status == "infeasible" and direct_limit > 0:
        direct = solve(problem, SolveOptions(encoding="direct", time_limit=direct_limit, planner_time_limit=direct_limit),
                       task_planner=planner, context=context).plan
        row["direct"] = direct.status
    return row


def summary(name: str, rows: list[dict]) -> dict:
    def med(status: str) -> float | None:
        ts = [r["time_s"] for r in rows if r["status"] == status]
        return round(Timing(tuple(ts)).median, 2) if ts else None

    inf = [r for r in rows if r["status"] == "infeasible"]
    return {
        "scene": name, "cases": len(rows), "seeds": sorted({r["seed"] for r in rows}),
        "solved": sum(r["status"] == "solved" for r in rows), "infeasible": len(inf),
        "decided_pct": round(100 * sum(r["status"] in ("solved", "infeasible") for r in rows) / max(1, len(rows)), 1),
        "median_solved_s": med("solved"), "median_infeasible_s": med("infeasible"),
        "measured": f"{IN_PROCESS} (the solver's time_total)",
        "invalid": sum(r.get("valid") is False for r in rows),
        "infeasible_unexplained": sum(not r["reasons"] for r in inf),
        "infeasible_solved_direct": sum(r.get("direct") == "solved" for r in inf),
        "statuses": [r["status"] for r in rows],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--goals", type=int, default=30)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--direct-limit", type=float, default=120.0)
    ap.add_argument("--seeds", default="0", help="comma-separated goal-set seeds")
    ap.add_argument("--crowded", action="store_true", help="targets in the five most crowded places of each scene")
    ap.add_argument("--jsonl", type=Path, default=None, help="also append every line to this file")
    a = ap.parse_args(argv)
    out = a.jsonl.open("a") if a.jsonl else None
    failed: list[str] = []
    with TaskPlanner() as planner:
        for name in a.scenes.split(","):
            s = run_scene(name, a, planner, out)
            failed += [f"{name}: {why}" for why in shortfalls(s)]
    for line in failed:  # a non-zero exit always says why, on stderr (stdout is the JSON lines)
        print(f"bench_decided: below target: {line}", file=sys.stderr)
    return 1 if failed else 0


def run_scene(name: str, a: argparse.Namespace, planner: TaskPlanner, out) -> dict:  # type: ignore[no-untyped-def]
    """Every case of one scene, its summary last. The garbage collector as `sgplan solve --goals`
    has it (`sgplan.collector`): the scene loaded with it paused and then frozen, the context's
    parts built with it paused."""
    with long_lived(lambda: load_any(REAL / SCENES[name])[0]) as scene:
        context = SceneContext(scene, retrieval_problem(scene, retrieval_cases(scene, 1, 0)[0]).robot, around=kept_build)
        rows = []
        for seed in (int(s) for s in a.seeds.split(",")):
            for case in retrieval_cases(scene, a.goals, seed, crowded=a.crowded):
                rows.append({"seed": seed, **run_case(retrieval_problem(scene, case), a.time_limit, a.direct_limit, planner, context)})
                _emit(rows[-1], out)
        s = summary(name, rows)
        _emit(s, out)
    return s


def shortfalls(s: dict) -> list[str]:  # type: ignore[type-arg]
    """What a scene's summary misses of the targets: 97% decided, every plan valid, every
    infeasible answer explained and not solved by the direct encoding."""
    out = [f"{s['decided_pct']}% decided (target 97%)"] if s["decided_pct"] < 97 else []
    out += [f"{s[k]} {k.replace('_', ' ')}" for k in ("invalid", "infeasible_unexplained", "infeasible_solved_direct") if s[k]]
    return out


def _emit(row: dict, out) -> None:  # type: ignore[no-untyped-def]
    line = json.dumps(row)
    print(line, flush=True)
    if out is not None:
        out.write(line + "\n")
        out.flush()


if __name__ == "__main__":
    sys.exit(main())
