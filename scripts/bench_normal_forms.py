"""Normal forms at their limits: the wall-clock figures the unit tests used to assert.

    python scripts/bench_normal_forms.py [--runs 5]

- a 34-term DNF of three literals each: its CNF hits the work limit (NormalFormTooLarge); the
  target is well under a second;
- a disjunction as wide as the quantifier expansion limit (MAX_EXPANSION atoms), and the same
  with a tautology: the target is a few seconds (the conversion was quadratic: 50 s at 2,000).

Every figure is timed in-process (`sgplan.bench.timing`), after the imports.
"""

from __future__ import annotations

import argparse

from sgplan.bench.timing import in_process
from sgplan.errors import NormalFormTooLarge
from sgplan.goals import MAX_EXPANSION, And, Not, Or, to_cnf, visited


def _hits_the_limit() -> None:
    places = [f"P{i}" for i in range(1, 37)]
    terms = [And(tuple(visited(places[(3 * i + j) % 36]) if (i + j) % 2 else Not(visited(places[(5 * i + j) % 36]))
                       for j in range(3))) for i in range(34)]
    try:
        to_cnf(Or(tuple(terms)), limit=20_000)
    except NormalFormTooLarge:
        return
    raise SystemExit("the 34-term DNF no longer hits the work limit")


def _wide() -> None:
    atoms = [visited(f"P{i}") for i in range(MAX_EXPANSION)]
    to_cnf(Or(tuple(atoms)))
    to_cnf(Or((*atoms, Not(atoms[0]))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    print(in_process(_hits_the_limit, args.runs)[0].line("34-term DNF to CNF, up to the work limit (target < 1 s)", "ms"))
    print(in_process(_wide, args.runs)[0].line(f"CNF of a {MAX_EXPANSION:,}-atom disjunction, and with a tautology (target < 30 s)"))


if __name__ == "__main__":
    main()
