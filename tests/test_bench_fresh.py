"""The shared fresh-process measurement and the results database that every benchmark uses."""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path

import pytest

from sgplan.bench import Limits, ResultsDB, record_component, run_fresh, trial_key


def allocate(mb: int) -> int:
    block = bytearray(mb * 2**20)
    return len(block)


def sleep(seconds: float) -> None:
    time.sleep(seconds)


def fail() -> None:
    raise ValueError("no such thing")


def test_peak_memory_is_the_fresh_process_own() -> None:
    ballast = bytearray(300 * 2**20)  # the caller's own memory must not count
    ballast[:: 4096] = b"x" * len(ballast[:: 4096])
    small = run_fresh(allocate, {"mb": 1})
    large = run_fresh(allocate, {"mb": 300})
    assert small.status == large.status == "ok" and large.value == 300 * 2**20
    assert small.peak_mb < 150 and large.peak_mb - small.peak_mb > 250


def test_limits_become_statuses_not_exceptions() -> None:
    assert run_fresh(allocate, {"mb": 4000}, Limits(time_s=30, memory_mb=1024)).status == "memout"
    t0 = time.perf_counter()
    slow = run_fresh(sleep, {"seconds": 60}, Limits(time_s=0.5, grace_s=0.5))
    assert slow.status == "timeout" and time.perf_counter() - t0 < 10
    err = run_fresh(fail)
    assert err.status == "error" and "ValueError: no such thing" in err.error


def test_rows_are_written_once_per_trial_even_by_concurrent_writers(tmp_path: Path) -> None:
    db = ResultsDB(tmp_path / "r.sqlite")
    rows = [{"key": trial_key({"i": i}), "suite": "s", "map": "m", "encoding": "relaxed", "setting": "x",
             "seed": i, "goal": "(VisitedPlace P1)", "status": "solved"} for i in range(40)]

    def write() -> None:
        for r in rows:
            ResultsDB(db.path).insert(r)

    threads = [threading.Thread(target=write) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(r["seed"] for r in db.rows()) == list(range(40))
    assert sqlite3.connect(db.path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_component_measurements_share_the_database(tmp_path: Path) -> None:
    path = tmp_path / "r.sqlite"
    record_component(path, "scene", {"map": "grid"}, {"load_s": 0.5}, peak_mb=60.0)
    record_component(path, "scene", {"map": "grid"}, {"load_s": 0.4}, peak_mb=61.0)  # replaces
    (row,) = ResultsDB(path).rows("components")
    assert row["setting"] == "scene" and row["map"] == "grid" and '"load_s": 0.4' in row["metrics"]


def test_a_refused_parent_death_signal_is_an_error_not_ignored() -> None:
    """prctl's return is checked: an invalid signal number is refused by the kernel (EINVAL),
    and that reaches the caller (the fresh child then relies on its own time limit)."""
    import errno

    from sgplan.procs import die_with_parent

    with pytest.raises(OSError) as refused:
        die_with_parent(1000)
    assert refused.value.errno == errno.EINVAL
