"""The one timing helper of the component scripts (`scripts/bench_*.py`), beside the fresh-process
measurement of `sgplan.bench.fresh`.

Every figure says where it was measured: `IN_PROCESS` (a stage timed inside the script's own
process, after its imports and set-up: warm caches, no interpreter start-up) or `FRESH_PROCESS`
(each run a new interpreter through `run_fresh`: start-up and imports included, and the only fair
peak memory). `Laps` times named stages inside one run (wherever that run is); `Timing` is a
series of one stage's runs and prints as one line naming its median, p90, max, count and where.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, TypeVar

from sgplan.bench.fresh import Limits, Measured, run_fresh

IN_PROCESS = "in-process"
FRESH_PROCESS = "fresh process"
T = TypeVar("T")


@dataclass(frozen=True)
class Timing:
    """Wall seconds of `len(seconds)` runs of one stage, and where they were measured."""

    seconds: tuple[float, ...]
    where: str = IN_PROCESS

    @property
    def median(self) -> float:
        return statistics.median(self.seconds) if self.seconds else math.nan

    @property
    def p90(self) -> float:
        if not self.seconds:
            return math.nan
        s = sorted(self.seconds)
        return s[min(len(s) - 1, int(0.9 * len(s)))]

    @property
    def max(self) -> float:
        return max(self.seconds) if self.seconds else math.nan

    def stats(self) -> dict[str, float]:
        """n, median, p90, max (as JSON numbers; only n when there is no run)."""
        if not self.seconds:
            return {"n": 0}
        return {"n": len(self.seconds), "median": self.median, "p90": self.p90, "max": self.max}

    def line(self, what: str, unit: str = "s") -> str:
        """`what: median 12.3 ms (p90 15.0 ms, max 20.1 ms) over 20 runs, in-process`, or
        `what: 3.41 s (1 run, in-process)`."""
        scale = {"s": 1.0, "ms": 1e3}[unit]
        f = lambda v: f"{v * scale:.4g} {unit}"  # noqa: E731
        if len(self.seconds) == 1:
            return f"{what}: {f(self.seconds[0])} (1 run, {self.where})"
        return (f"{what}: median {f(self.median)} (p90 {f(self.p90)}, max {f(self.max)}) "
                f"over {len(self.seconds)} run{'s' if len(self.seconds) != 1 else ''}, {self.where}")


def in_process(fn: Callable[[], T], runs: int = 1) -> tuple[Timing, list[T]]:
    """Call `fn()` `runs` times in this process; the timing and what each call returned."""
    seconds, out = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        out.append(fn())
        seconds.append(time.perf_counter() - t0)
    return Timing(tuple(seconds), IN_PROCESS), out


def fresh(target: Callable[..., Any] | str, kwargs: Mapping[str, Any], limits: Limits, runs: int = 1) -> tuple[Timing, list[Measured]]:
    """`runs` calls of `target(**kwargs)`, each in a fresh process (`run_fresh`); the timing of
    the whole processes and each measurement (its value, status and peak memory)."""
    measured = [run_fresh(target, kwargs, limits) for _ in range(runs)]
    return Timing(tuple(m.wall_s for m in measured), FRESH_PROCESS), measured


@dataclass
class Laps:
    """Named stages of one run: `with laps("load"): ...`; `laps.seconds` maps each name to its
    total wall seconds (a name timed twice adds up)."""

    seconds: dict[str, float] = field(default_factory=dict)

    @contextmanager
    def __call__(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0


def series(runs: list[Mapping[str, float]], where: str) -> dict[str, Timing]:
    """Per stage name, the Timing over several runs' `Laps.seconds` (or any name -> seconds)."""
    return {k: Timing(tuple(r[k] for r in runs), where) for k in runs[0]} if runs else {}
