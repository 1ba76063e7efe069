"""Beyond the paper's scale: cold and warm solves of big maps, old and new code side by side.

    python scripts/bench_scale.py [--maps kitti100,kitti160,uhumans2] [--goals 5] [--dir DIR]
                                  [--old TREE] [--new TREE] [--time-limit 300] [--jsonl FILE]

For each map, `--goals` (2,2) visit/avoid goals from clear starts (the scale-xl suite's sampling:
seed s picks the start among clear place centroids and the goal), barrels as plain obstacles.
- cold: each goal a fresh `python -m sgplan.cli solve SCENE --start X,Y --goal G` process,
  timed whole (wall seconds) with its peak resident memory (the main process's, from wait4);
- warm: all goals through one `sgplan solve SCENE --goals FILE` process; per goal its plan's
  `stats.time_total` (the scene loaded and its context kept; the first goal builds the context);
- uhumans2 is solved from its converted native scene; `sgplan convert` of the Hydra file is timed
  once per tree (a fresh process) as its own row.
`--old TREE` runs a second source tree (put first on PYTHONPATH) in turn with the new one, goal by
goal, and adds the ratio new/old (median of the per-goal ratios). Every plan is verified by the
solver before it is written; a goal that does not end solved is reported. One JSON line per
measurement goes to `--jsonl`; the table goes to stdout.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
REAL = REPO / "tests" / "data" / "real"
HYDRA = {"uhumans2": REAL / "uhumans2_places3d_only.json"}


@dataclass(frozen=True)
class Goal:
    seed: int
    start: tuple[float, float]
    goal: str


@dataclass(frozen=True)
class Run:
    seconds: float
    peak_mib: float
    status: str


def scene_and_goals(name: str, directory: Path, count: int) -> tuple[Path, list[Goal], int]:
    """The map's native scene file (generated or converted once), its goals and its place count."""
    from sgplan.bench.maps import prepare, start_points
    from sgplan.bench.sampler import sample_goal
    from sgplan.goals import format_goal
    from sgplan.problem import load_problem

    prob = load_problem(prepare(name, directory, REAL))
    scene_file = directory / f"{name}.scene.json"
    if name in HYDRA and not scene_file.is_file():
        from sgplan.scene.native import write_scene

        write_scene(prob.scene, scene_file)
    goals = []
    for seed, start in enumerate(start_points(prob.scene, dict(prob.suspicious), count, seed=0)):
        place = prob.scene.place_at(*start)
        assert place is not None  # start_points gives place centroids
        goals.append(Goal(seed, (float(start[0]), float(start[1])), format_goal(sample_goal(prob.scene, prob.suspicious, place.id, 2, 2, seed, kinds=("visit", "avoid")))))
    return scene_file, goals, len(prob.scene.places)


def timed(cmd: list[str], tree: Path) -> tuple[float, float, int]:
    """Wall seconds, peak MiB and exit code of one fresh process with `tree` first on the path."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    t0 = time.perf_counter()
    # Run from the tree itself: `python -m` puts the working directory first on the path, so
    # from another checkout that checkout's sgplan would be run instead.
    proc = subprocess.Popen(cmd, env=env, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return time.perf_counter() - t0, usage.ru_maxrss / 1024, proc.returncode


def cold(tree: Path, scene: Path, g: Goal, limit: float, out: Path) -> Run:
    cmd = [sys.executable, "-m", "sgplan.cli", "solve", str(scene), "--start", f"{g.start[0]},{g.start[1]}",
           "--goal", g.goal, "--time-limit", str(limit), "-o", str(out)]
    wall, peak, _ = timed(cmd, tree)
    status = json.loads(out.read_text()).get("status", "?") if out.is_file() else "no plan written"
    return Run(wall, peak, status)


def warm(tree: Path, scene: Path, goals: list[Goal], limit: float, work: Path) -> list[Run]:
    lines = work / "goals.jsonl"
    lines.write_text("".join(json.dumps({"id": f"s{g.seed}", "goal": g.goal, "start": list(g.start)}) + "\n" for g in goals))
    out = work / "plans.jsonl"
    cmd = [sys.executable, "-m", "sgplan.cli", "solve", str(scene), "--goals", str(lines), "--time-limit", str(limit), "-o", str(out)]
    _, peak, _ = timed(cmd, tree)
    plans = [json.loads(line) for line in out.read_text().splitlines() if line.strip()]
    return [Run(float(p.get("stats", {}).get("time_total", float("nan"))), peak, p.get("status", "?")) for p in plans]


def convert(tree: Path, name: str, work: Path) -> Run:
    out = work / f"{name}.converted.json"
    wall, peak, code = timed([sys.executable, "-m", "sgplan.cli", "convert", str(HYDRA[name]), "-o", str(out)], tree)
    return Run(wall, peak, "ok" if code == 0 and out.is_file() else f"exit {code}")


def med(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def ratio(new: list[Run], old: list[Run]) -> str:
    pairs = [n.seconds / o.seconds for n, o in zip(new, old) if o.seconds > 0]
    return f"{med(pairs):.2f}" if pairs else ""


def cell(runs: list[Run], peak: bool = True) -> str:
    s = [r.seconds for r in runs]
    bad = [r.status for r in runs if r.status not in ("solved", "ok")]
    text = f"{med(s):.2f} s ({min(s):.2f}–{max(s):.2f})" if len(s) > 1 else f"{s[0]:.2f} s"
    text += f", {max(r.peak_mib for r in runs):.0f} MiB" if peak else ""
    return text + (f", not solved: {', '.join(bad)}" if bad else "")


def measure_map(name: str, trees: dict[str, Path], args: argparse.Namespace, log) -> list[str]:  # type: ignore[no-untyped-def]
    # The maps are loaded in a process of their own: a child's peak memory counts from its
    # parent's at the fork, so this process must stay small.
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        scene, goals, places = pool.submit(scene_and_goals, name, args.dir, args.goals).result()
    runs: dict[tuple[str, str], list[Run]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for g in goals:  # old and new in turn, goal by goal
            for label, tree in trees.items():
                r = cold(tree, scene, g, args.time_limit, work / f"{label}.plan.json")
                runs.setdefault((label, "cold"), []).append(r)
                log({"map": name, "tree": label, "mode": "cold", "seed": g.seed, **r.__dict__})
        for label, tree in trees.items():
            runs[(label, "warm")] = warm(tree, scene, goals, args.time_limit, work)
            for g, r in zip(goals, runs[(label, "warm")]):
                log({"map": name, "tree": label, "mode": "warm", "seed": g.seed, **r.__dict__})
            if name in HYDRA:
                runs[(label, "convert")] = [convert(tree, name, work)]
                log({"map": name, "tree": label, "mode": "convert", **runs[(label, "convert")][0].__dict__})
    return table_rows(name, places, runs, trees)


def table_rows(name: str, places: int, runs: dict[tuple[str, str], list[Run]], trees: dict[str, Path]) -> list[str]:
    rows = []
    for mode in ("cold", "warm", "convert"):
        if ("new", mode) not in runs:
            continue
        what = {"cold": "cold `sgplan solve`", "warm": "warm, per goal of one batch", "convert": "`sgplan convert`"}[mode]
        cells = [cell(runs[(label, mode)], peak=mode != "warm") for label in trees]
        if "old" in trees:
            cells.append(ratio(runs[("new", mode)], runs[("old", mode)]))
        rows.append(f"| {name} ({places:,} places) | {what} | " + " | ".join(cells) + " |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maps", default="kitti100,kitti160,uhumans2")
    ap.add_argument("--goals", type=int, default=5)
    ap.add_argument("--dir", type=Path, default=Path("bench-scale"), help="where generated maps are kept")
    ap.add_argument("--old", type=Path, help="a second source tree to run in turn (its repository root)")
    ap.add_argument("--new", type=Path, default=REPO, help="the tree measured (default: this one)")
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--jsonl", type=Path)
    args = ap.parse_args()
    args.dir = args.dir.resolve()  # the processes run from their own trees
    args.dir.mkdir(parents=True, exist_ok=True)
    trees = {"new": args.new.resolve(), **({"old": args.old.resolve()} if args.old else {})}
    sink = args.jsonl.open("w") if args.jsonl else None

    def log(row: dict) -> None:
        if sink:
            sink.write(json.dumps(row) + "\n")
            sink.flush()

    head = " | ".join(["new", *(["old", "new/old"] if args.old else [])])
    print(f"| map | measure | {head} |\n|---|---|" + "---|" * (3 if args.old else 1))
    for name in args.maps.split(","):
        for row in measure_map(name, trees, args, log):
            print(row, flush=True)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
