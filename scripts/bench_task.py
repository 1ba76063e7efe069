"""Benchmark the task level: one Fast Downward call and skeleton enumeration, by task size.

Relaxed visit tasks (move between any two places) with N places and 3 visit goals; reports the
median wall time of ``run_fast_downward`` and, per enumeration, the median time per planner call
and the time of the last call (the most forbidden plans).

    /work/venv/bin/python scripts/bench_task.py [--sizes 25,100,300] [--repeat 5] [--k 10]
"""

from __future__ import annotations

import argparse
import statistics
import time

from sgplan.task import PlannerStatus, forbid_plans, iter_skeletons, run_fast_downward

DOMAIN = """(define (domain visit)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types place)
  (:predicates (at ?p - place) (visited ?p - place))
  (:action move-relaxed
    :parameters (?from ?to - place)
    :precondition (and (at ?from) (not (= ?from ?to)))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
"""


def problem(n: int) -> str:
    places = " ".join(f"p{i}" for i in range(n))
    goals = " ".join(f"(visited p{i})" for i in (n // 3, n // 2, n - 1))
    return (
        f"(define (problem visit-{n}) (:domain visit) (:objects {places} - place)\n"
        f"  (:init (at p0) (visited p0)) (:goal (and {goals})))\n"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="25,100,300")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--k", type=int, default=10)
    args = ap.parse_args()
    print(f"{'places':>7} {'ground ops':>10} {'solve med s':>11} {'forbid s':>9} "
          f"{'enum calls':>10} {'call med s':>10} {'last call s':>11}")
    for n in (int(s) for s in args.sizes.split(",")):
        prob = problem(n)
        times = []
        for _ in range(args.repeat):
            r = run_fast_downward(DOMAIN, prob)
            assert r.status is PlannerStatus.SOLVED, r.message
            times.append(r.wall_time)
        results = list(iter_skeletons(DOMAIN, prob, max_skeletons=args.k))
        solved = [r for r in results if r.status is PlannerStatus.SOLVED]
        plans = [r.plan for r in solved]
        t0 = time.perf_counter()
        forbid_plans(DOMAIN, prob, plans)  # type: ignore[arg-type]
        forbid_s = time.perf_counter() - t0
        print(f"{n:>7} {n * (n - 1):>10} {statistics.median(times):>11.2f} {forbid_s:>9.3f} "
              f"{len(solved):>10} {statistics.median(r.wall_time for r in results):>10.2f} "
              f"{results[-1].wall_time:>11.2f}")


if __name__ == "__main__":
    main()
