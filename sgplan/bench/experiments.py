"""One experiment = a map, a goal complexity, encodings to compare; `run_experiment` runs it.

Each solve runs in a fresh worker process so that peak memory (ru_maxrss) is per solve and a
crash or hang in one run cannot poison the others.
"""

from __future__ import annotations

import multiprocessing as mp
import resource
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sgplan.problem import Problem, load_problem


@dataclass(frozen=True)
class Experiment:
    name: str
    problem: str  # a problem file: its scene, robot and suspicious objects; goals are sampled
    clauses: int = 3
    literals: int = 3
    goals: int = 10
    encodings: tuple[str, ...] = ("relaxed", "direct")
    visit_avoid_only: bool = True
    time_limit: float = 120.0
    seed: int = 0


@dataclass(frozen=True)
class RunRecord:
    experiment: str
    encoding: str
    goal_index: int
    goal: str
    status: str
    time: float
    peak_rss_mb: float
    planner_calls: int
    kept_places: int


def sample_goals(problem: Problem, exp: Experiment) -> list[str]:
    from sgplan.goals import format_goal, sample_goal

    kinds = ("visit", "avoid") if exp.visit_avoid_only else ("visit", "avoid", "inspect")
    return [
        format_goal(sample_goal(problem.scene, problem.suspicious, problem.start_place.id, exp.clauses, exp.literals, exp.seed + i, kinds=kinds))
        for i in range(exp.goals)
    ]


def _worker(problem_path: str, goal: str, encoding: str, time_limit: float, seed: int, out: Any) -> None:
    from dataclasses import replace as dc_replace

    from sgplan.solve import SolveOptions, solve

    try:
        prob = dc_replace(load_problem(problem_path), goal=goal)
        t0 = time.perf_counter()
        res = solve(prob, SolveOptions(encoding=encoding, time_limit=time_limit, planner_time_limit=time_limit, seed=seed))
        dt = time.perf_counter() - t0
        # Fast Downward runs as child processes: the peak is the larger of ours and theirs.
        peak = max(resource.getrusage(who).ru_maxrss for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) / 1024.0
        out.send((res.plan.status, dt, peak, res.plan.stats.get("planner_calls", 0), res.plan.stats.get("kept_places", 0)))
    except Exception as e:  # reported as a failed run, never lost
        out.send(("error: " + str(e).splitlines()[0][:200], float("nan"), float("nan"), 0, 0))


def run_one(problem_path: str, goal: str, encoding: str, time_limit: float, seed: int) -> tuple[str, float, float, int, int]:
    ctx = mp.get_context("spawn")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_worker, args=(problem_path, goal, encoding, time_limit, seed, send))
    proc.start()
    # Fast Downward gets the solve's own limit; the extra margin covers start-up and refinement.
    if recv.poll(time_limit + 60):
        result = recv.recv()
    else:
        proc.kill()
        result = ("timeout", float("nan"), float("nan"), 0, 0)
    proc.join(5)
    return result


def run_experiment(exp: Experiment, on_record: Callable[[RunRecord], None] | None = None) -> list[RunRecord]:
    problem = load_problem(exp.problem)
    records: list[RunRecord] = []
    for gi, goal in enumerate(sample_goals(problem, exp)):
        for enc in exp.encodings:
            status, dt, peak, calls, kept = run_one(str(Path(exp.problem).resolve()), goal, enc, exp.time_limit, exp.seed)
            rec = RunRecord(exp.name, enc, gi, goal, status, dt, peak, calls, kept)
            records.append(rec)
            if on_record:
                on_record(rec)
    return records


def summarize(records: Sequence[RunRecord]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for enc in sorted({r.encoding for r in records}):
        rs = [r for r in records if r.encoding == enc]
        solved = [r for r in rs if r.status == "solved"]
        times = [r.time for r in solved]
        out[enc] = {
            "runs": len(rs),
            "solved": len(solved),
            "median_time": statistics.median(times) if times else None,
            "max_peak_rss_mb": max((r.peak_rss_mb for r in rs if r.peak_rss_mb == r.peak_rss_mb), default=None),
            "median_kept_places": statistics.median([r.kept_places for r in rs]) if rs else None,
        }
    if "relaxed" in out and "direct" in out:
        # Ratio of medians over goals both encodings solved, so a failure of one does not skew it.
        both = {r.goal_index for r in records if r.status == "solved" and r.encoding == "relaxed"} & {
            r.goal_index for r in records if r.status == "solved" and r.encoding == "direct"
        }
        rel = [r.time for r in records if r.encoding == "relaxed" and r.goal_index in both]
        dir_ = [r.time for r in records if r.encoding == "direct" and r.goal_index in both]
        out["direct_over_relaxed"] = statistics.median(dir_) / statistics.median(rel) if rel and dir_ else None
    return out


def record_dict(r: RunRecord) -> dict[str, Any]:
    return asdict(r)
