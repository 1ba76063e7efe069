"""Benchmark the task level: one Fast Downward call through sgplan's planner worker, next to the
driver (``fast-downward.py --alias lama-first``, what sgplan ran per call before the worker), in
the same run, call by call in turn.

Default: the relaxed task of every shipped problem (``problems/*.problem.json``, goal objects
only, as a solve's first task). ``--sizes`` adds relaxed visit tasks with N places and 3 visit
goals, and skeleton enumeration on them (median time per call, distinct as action sets).

    python scripts/bench_task.py [--repeat 15] [--sizes 25,100,300] [--k 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sgplan.compile import compile_problem
from sgplan.problem import load_problem
from sgplan.task import PlannerStatus, TaskPlanner, iter_skeletons, locate_driver, run_fast_downward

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


def driver_call(domain: str, problem: str) -> float:
    """Wall seconds of one driver run in a fresh directory."""
    with tempfile.TemporaryDirectory(prefix="bench-fd-") as tmp:
        work = Path(tmp)
        (work / "domain.pddl").write_text(domain)
        (work / "problem.pddl").write_text(problem)
        start = time.perf_counter()
        subprocess.run([sys.executable, str(locate_driver()), "--alias", "lama-first", "domain.pddl", "problem.pddl"],
                       cwd=work, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - start


def worker_call(planner: TaskPlanner, domain: str, problem: str) -> tuple[float, float, float]:
    """(wall, translate, search) seconds of one call through the worker, as a solve makes it."""
    start = time.perf_counter()
    r = run_fast_downward(domain, problem, planner=planner)
    assert r.status is PlannerStatus.SOLVED, r.message
    return time.perf_counter() - start, r.time_translate, r.time_search


def shipped(planner: TaskPlanner, repeat: int) -> None:
    print(f"{'problem':>12} {'worker med s':>12} {'translate':>9} {'search':>7} {'driver med s':>12} {'ratio':>6}")
    all_worker, all_driver = [], []
    for path in sorted((ROOT / "problems").glob("*.problem.json")):
        task = compile_problem(load_problem(path), "relaxed", objects="goal")
        worker_call(planner, task.domain_pddl, task.problem_pddl)  # warm the pool
        rows, drv = [], []
        for _ in range(repeat):  # in turn, so both see the same machine load
            rows.append(worker_call(planner, task.domain_pddl, task.problem_pddl))
            drv.append(driver_call(task.domain_pddl, task.problem_pddl))
        w, t, s = (statistics.median(col) for col in zip(*rows))
        d = statistics.median(drv)
        all_worker += [r[0] for r in rows]
        all_driver += drv
        print(f"{path.name.split('.')[0]:>12} {w:>12.4f} {t:>9.4f} {s:>7.4f} {d:>12.4f} {d / w:>6.1f}")
    w, d = statistics.median(all_worker), statistics.median(all_driver)
    print(f"{'all':>12} {w:>12.4f} {'':>9} {'':>7} {d:>12.4f} {d / w:>6.1f}")


def sizes(planner: TaskPlanner, ns: list[int], repeat: int, k: int) -> None:
    print(f"{'places':>7} {'ground ops':>10} {'call med s':>10} {'enum calls':>10} {'enum call med s':>15}")
    for n in ns:
        prob = visit_problem(n)
        times = [worker_call(planner, DOMAIN, prob)[0] for _ in range(repeat)]
        results = list(iter_skeletons(DOMAIN, prob, max_skeletons=k, planner=planner, distinct="actions"))
        print(f"{n:>7} {n * (n - 1):>10} {statistics.median(times):>10.4f} {len(results):>10} "
              f"{statistics.median(r.wall_time for r in results):>15.4f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--sizes", default="", help="comma-separated place counts for the scaling table")
    ap.add_argument("--k", type=int, default=5)
    args = ap.parse_args()
    with TaskPlanner() as planner:
        shipped(planner, args.repeat)
        if args.sizes:
            sizes(planner, [int(s) for s in args.sizes.split(",")], args.repeat, args.k)


if __name__ == "__main__":
    main()
