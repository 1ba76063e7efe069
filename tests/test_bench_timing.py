"""The component scripts' timing helper: its statistics, its stages, and that every figure says
where it was measured (a real fresh interpreter for `fresh`)."""

from __future__ import annotations

import math
import time

import pytest

from sgplan.bench.fresh import Limits
from sgplan.bench.timing import FRESH_PROCESS, IN_PROCESS, Laps, Timing, fresh, in_process, series


def test_statistics_of_a_series() -> None:
    t = Timing(tuple(float(i) for i in range(1, 11)))
    assert (t.median, t.p90, t.max) == (5.5, 10.0, 10.0)
    assert t.stats() == {"n": 10, "median": 5.5, "p90": 10.0, "max": 10.0}
    assert math.isnan(Timing(()).median) and Timing(()).stats() == {"n": 0}


def test_every_line_says_where_it_was_measured() -> None:
    assert Timing((0.001, 0.002, 0.003)).line("x", "ms") == "x: median 2 ms (p90 3 ms, max 3 ms) over 3 runs, in-process"
    assert Timing((3.408,), FRESH_PROCESS).line("direct") == "direct: 3.408 s (1 run, fresh process)"


def test_in_process_returns_each_value_and_a_time_per_call() -> None:
    calls = iter(range(3))
    timing, values = in_process(lambda: (time.sleep(0.01), next(calls))[1], runs=3)
    assert values == [0, 1, 2] and timing.where == IN_PROCESS
    assert len(timing.seconds) == 3 and all(s >= 0.01 for s in timing.seconds)


def test_laps_add_up_per_name_and_series_collects_runs() -> None:
    laps = Laps()
    for _ in range(2):
        with laps("a"):
            time.sleep(0.01)
    with pytest.raises(ZeroDivisionError), laps("b"):
        1 / 0  # a stage that fails is still timed
    assert set(laps.seconds) == {"a", "b"} and laps.seconds["a"] >= 0.02
    s = series([{"a": 1.0}, {"a": 3.0}], FRESH_PROCESS)
    assert s["a"] == Timing((1.0, 3.0), FRESH_PROCESS)


def _pid() -> int:
    import os

    return os.getpid()


def test_fresh_runs_each_call_in_a_new_interpreter() -> None:
    import os

    timing, measured = fresh(_pid, {}, Limits(time_s=60, memory_mb=None), runs=2)
    pids = [m.value for m in measured]
    assert timing.where == FRESH_PROCESS and len(timing.seconds) == 2
    assert all(m.status == "ok" for m in measured) and len(set(pids)) == 2 and os.getpid() not in pids
    assert timing.seconds == tuple(m.wall_s for m in measured)
