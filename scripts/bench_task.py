"""Benchmark the task level: one Fast Downward call through sgplan's planner worker, next to the
driver (``fast-downward.py --alias lama-first``, what sgplan ran per call before the worker), in
the same run, call by call in turn.

Default: the relaxed task of every shipped problem (``problems/*.problem.json``, goal objects
only, as a solve's first task), and the median time of a further skeleton of each (k = 3). ``--sizes`` adds relaxed visit tasks with N places and 3 visit
goals, and skeleton enumeration on them (median time per call, distinct as action sets).
``--solve NAME`` instead solves ten sampled (3,3) visit/avoid goals on ``problems/NAME`` with
the relaxed encoding, through the worker and, in turn, with the driver per call (``--planner``):
the median ``time_total`` of each (the scene loaded once, the worker started before the clock,
one motion-level SceneContext per mode kept across the goals, as a caller that solves many goals
on one scene keeps it; the first goal builds it, inside its time).

    python scripts/bench_task.py [--repeat 15] [--sizes 25,100,300] [--k 5]
    python scripts/bench_task.py --solve office
    python scripts/bench_task.py --skeletons city --encoding direct --k 3
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from dataclasses import replace

from sgplan.compile import compile_problem
from sgplan.goals import format_goal
from sgplan.bench.sampler import sample_goal
from sgplan.bench.timing import IN_PROCESS, Timing, in_process
from sgplan.motion import SceneContext
from sgplan.problem import load_problem
from sgplan.solve import SolveOptions, solve
from sgplan.task import PlannerConfig, PlannerStatus, TaskPlanner, iter_skeletons, locate_driver, run_fast_downward

ROOT = Path(__file__).resolve().parents[1]

DOMAIN = """(define (domain visit)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types place)
  (:predicates (at ?p - place) (visited ?p - place))
  (:action move-relaxed
    :parameters (?from ?to - place)
    :precondition (and (at ?from) (not (= ?from ?to)))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
"""


def visit_problem(n: int) -> str:
    places = " ".join(f"p{i}" for i in range(n))
    goals = " ".join(f"(visited p{i})" for i in (n // 3, n // 2, n - 1))
    return (
        f"(define (problem visit-{n}) (:domain visit) (:objects {places} - place)\n"
        f"  (:init (at p0) (visited p0)) (:goal (and {goals})))\n"
    )


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def driver_call(domain: str, problem: str) -> tuple[float, float]:
    """(wall, CPU) seconds of one driver run in a fresh directory."""
    with tempfile.TemporaryDirectory(prefix="bench-fd-") as tmp:
        work = Path(tmp)
        (work / "domain.pddl").write_text(domain)
        (work / "problem.pddl").write_text(problem)
        cpu = _children_cpu()
        timing, _ = in_process(lambda: subprocess.run(
            [sys.executable, str(locate_driver()), "--alias", "lama-first", "domain.pddl", "problem.pddl"],
            cwd=work, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        return timing.median, _children_cpu() - cpu


def worker_call(planner: TaskPlanner, domain: str, problem: str) -> tuple[float, float, float, float]:
    """(wall, translate, search, CPU) seconds of one call through the worker, as a solve makes it."""
    timing, (r,) = in_process(lambda: run_fast_downward(domain, problem, planner=planner, keep_sas=True))  # keeps the SAS task, as a solve's first call
    assert r.status is PlannerStatus.SOLVED, r.message
    return timing.median, r.time_translate, r.time_search, r.cpu_time


def shipped(planner: TaskPlanner, repeat: int) -> None:
    """Wall and CPU medians per call; the ratio is the driver's over the worker's (wall). Both
    timed from this process: a worker call through the pool, a driver call as the whole driver
    process it starts."""
    print(f"medians of {repeat} calls each, timed {IN_PROCESS}; the driver's are whole driver processes")
    print(f"{'problem':>12} {'worker s':>9} {'translate':>9} {'search':>7} {'cpu s':>7} "
          f"{'driver s':>9} {'cpu s':>7} {'ratio':>6}")
    all_worker: list[tuple[float, ...]] = []
    all_driver: list[tuple[float, float]] = []
    further: list[float] = []
    for path in sorted((ROOT / "problems").glob("*.problem.json")):
        task = compile_problem(load_problem(path), "relaxed", objects="goal")
        worker_call(planner, task.domain_pddl, task.problem_pddl)  # warm the pool
        rows, drv = [], []
        for _ in range(repeat):  # in turn, so both see the same machine load
            rows.append(worker_call(planner, task.domain_pddl, task.problem_pddl))
            drv.append(driver_call(task.domain_pddl, task.problem_pddl))
            results = iter_skeletons(task.domain_pddl, task.problem_pddl, max_skeletons=3, planner=planner, distinct="actions")
            further += [r.wall_time for r in list(results)[1:]]
        all_worker += rows
        all_driver += drv
        _row(path.name.split(".")[0], rows, drv)
    _row("all", all_worker, all_driver)
    print(Timing(tuple(further)).line("further skeletons (2nd and 3rd, a search on the SAS task translated once)"))


def _row(name: str, rows: list[tuple[float, ...]], drv: list[tuple[float, float]]) -> None:
    w, t, s, c = (statistics.median(col) for col in zip(*rows))
    d, dc = (statistics.median(col) for col in zip(*drv))
    print(f"{name:>12} {w:>9.4f} {t:>9.4f} {s:>7.4f} {c:>7.4f} {d:>9.4f} {dc:>7.4f} {d / w:>6.1f}")


def sizes(planner: TaskPlanner, ns: list[int], repeat: int, k: int) -> None:
    print(f"{'places':>7} {'ground ops':>10} {'call med s':>10} {'enum calls':>10} {'enum call med s':>15}")
    for n in ns:
        prob = visit_problem(n)
        times = [worker_call(planner, DOMAIN, prob)[0] for _ in range(repeat)]
        results = list(iter_skeletons(DOMAIN, prob, max_skeletons=k, planner=planner, distinct="actions"))
        print(f"{n:>7} {n * (n - 1):>10} {statistics.median(times):>10.4f} {len(results):>10} "
              f"{statistics.median(r.wall_time for r in results):>15.4f}")


def skeletons(planner: TaskPlanner, name: str, encoding: str, k: int) -> None:
    """k skeletons of ``problems/NAME``'s task (distinct as action sets), call by call: every call
    translating the forbidding PDDL (before), then one translation with the action sets left out
    on the SAS task (now)."""
    task = compile_problem(load_problem(ROOT / "problems" / f"{name}.problem.json"), encoding, objects="goal")
    config = PlannerConfig(time_limit=300, memory_limit_mb=6000)  # the PDDL path needs more than the default
    print(f"{name} {encoding}: {k} skeletons; per call wall / translate / search s (steps)")
    for label, on_sas in (("PDDL each call", False), ("SAS once", True)):
        results = list(iter_skeletons(task.domain_pddl, task.problem_pddl, config, max_skeletons=k, planner=planner,
                                      distinct="actions", on_sas=on_sas))
        calls = "  ".join(f"{r.wall_time:.2f}/{r.time_translate:.2f}/{r.time_search:.2f} "
                          f"({len(r.plan) if r.plan is not None else r.message})" for r in results)
        later = statistics.median(r.wall_time for r in results[1:]) if k > 1 else float("nan")
        print(f"{label:>15}: {calls}; further skeleton median {later:.3f} s")


def solves(planner: TaskPlanner, name: str, goals: int) -> None:
    problem = load_problem(ROOT / "problems" / f"{name}.problem.json")
    worker, driver = [], []
    # One context each: the driver's solves must not reuse pieces the worker's just computed.
    modes = [(SolveOptions(), worker, SceneContext(problem.scene, problem.robot)),
             (SolveOptions(driver=locate_driver()), driver, SceneContext(problem.scene, problem.robot))]
    for seed in range(goals):
        goal = format_goal(sample_goal(problem.scene, problem.suspicious, problem.start_place.id, 3, 3, seed,
                                       kinds=("visit", "avoid")))
        task = replace(problem, goal=goal)
        for opts, times, context in modes:
            plan = solve(task, opts, task_planner=planner, context=context).plan
            assert plan.status == "solved", plan.message
            times.append(plan.stats["time_total"])
    w, d = Timing(tuple(worker)).median, Timing(tuple(driver)).median
    print(f"{name}: relaxed (3,3) solve (the solver's time_total, {IN_PROCESS}), median of {goals}: worker {w:.3f} s, driver per call {d:.3f} s ({d / w:.1f}x);"
          f" first goal (context built) {worker[0]:.3f} s, {driver[0]:.3f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--sizes", default="", help="comma-separated place counts for the scaling table")
    ap.add_argument("--k", type=int, default=5)
    ap.add_argument("--solve", default="", help="a shipped problem's name: time solves instead of single calls")
    ap.add_argument("--goals", type=int, default=10)
    ap.add_argument("--skeletons", default="", metavar="NAME",
                    help="a shipped problem's name: time k skeletons of its task, forbidding on PDDL vs on SAS")
    ap.add_argument("--encoding", default="relaxed", choices=("relaxed", "direct"), help="for --skeletons")
    args = ap.parse_args()
    with TaskPlanner() as planner:
        planner.warm()
        if args.skeletons:
            skeletons(planner, args.skeletons, args.encoding, args.k)
            return
        if args.solve:
            solves(planner, args.solve, args.goals)
            return
        shipped(planner, args.repeat)
        if args.sizes:
            sizes(planner, [int(s) for s in args.sizes.split(",")], args.repeat, args.k)


if __name__ == "__main__":
    main()
