"""Relaxed vs direct encoding on the real scene graphs (b45, mp3d, apartment, uhumans2).

Per scene, sampled (2,2) visit/avoid goals from random starts clear of every object (robot radius
0.2 m, `sgplan.bench.realcases`), each solved with both encodings in this process; prints per
scene and encoding the solved / infeasible / timeout counts and the median solve time, and checks
every solved plan with the verifier.

    .venv/bin/python scripts/bench_real.py [--goals 20] [--seed 0] [--time-limit 60] [--encodings relaxed,direct] [--json FILE]

The deeper check (retrieval, Safe and region goals, the CLI, an independent shapely check, every
trial under each encoding) is `scripts/stress_trials.py --encodings relaxed,direct,auto`.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from rich.console import Console
from rich.table import Table

from sgplan.bench.realcases import case_problem, sample_cases
from sgplan.bench.timing import IN_PROCESS, in_process
from sgplan.load import load_any
from sgplan.solve import SolveOptions, solve
from sgplan.verify import verify_plan

REAL = Path(__file__).resolve().parent.parent / "tests" / "data" / "real"
SCENES = {
    "b45": "b45_mesh_places.json",
    "mp3d": "mp3d_x8F5xyUWy9e_places3d.json",
    "apartment": "uhumans_apartment_places3d.json",
    "uhumans2": "uhumans2_places3d_only.json",
}
ENCODINGS = ("relaxed", "direct", "auto")


def run_scene(name: str, goals: int, seed: int, time_limit: float, console: Console, encodings: tuple[str, ...] = ENCODINGS[:2]) -> list[dict]:
    path = REAL / SCENES[name]
    scene, _ = load_any(path)
    rows = []
    for case in sample_cases(scene, goals, seed):
        problem = case_problem(scene, case, scene_path=path)
        for enc in encodings:
            timing, (res,) = in_process(lambda: solve(problem, SolveOptions(encoding=enc, time_limit=time_limit, seed=seed)))
            plan, dt = res.plan, timing.median
            valid = plan.status != "solved" or verify_plan(plan, problem).valid
            rows.append({"scene": name, "case": case.index, "start": case.start, "goal": case.goal,
                         "encoding": enc, "status": plan.status, "time": dt, "valid": valid})
            console.log(f"{name} #{case.index} {enc}: {plan.status} {dt:.2f} s{'' if valid else ' INVALID'}")
    return rows


def table(rows: list[dict]) -> Table:
    t = Table(title=f"real scenes: sampled (2,2) visit/avoid goals, robot radius 0.2 m; solves timed {IN_PROCESS}")
    for col in ("scene", "encoding", "goals", "solved", "infeasible", "timeout", "median s (solved)", "invalid"):
        t.add_column(col, justify="left" if col in ("scene", "encoding") else "right")
    for name in SCENES:
        for enc in ENCODINGS:
            rs = [r for r in rows if r["scene"] == name and r["encoding"] == enc]
            if not rs:
                continue
            count = {s: sum(r["status"] == s for r in rs) for s in ("solved", "infeasible", "timeout")}
            times = [r["time"] for r in rs if r["status"] == "solved"]
            med = f"{statistics.median(times):.2f}" if times else "-"
            t.add_row(name, enc, str(len(rs)), *(str(count[s]) for s in count), med, str(sum(not r["valid"] for r in rs)))
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=20, help="sampled goals per scene")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=60.0, help="per solve, seconds")
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated subset of " + ", ".join(SCENES))
    ap.add_argument("--encodings", default="relaxed,direct", help="comma-separated subset of " + ", ".join(ENCODINGS))
    ap.add_argument("--json", default=None, help="also write every run as JSON here")
    args = ap.parse_args()
    console = Console(stderr=True)
    rows: list[dict] = []
    for name in args.scenes.split(","):
        rows.extend(run_scene(name.strip(), args.goals, args.seed, args.time_limit, console, tuple(args.encodings.split(","))))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    Console().print(table(rows))


if __name__ == "__main__":
    main()
