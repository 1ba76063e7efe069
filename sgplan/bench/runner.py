"""Run trials that have no row yet, in parallel, and write each row as soon as it ends.

Every trial runs in a fresh process (`sgplan.bench.trial.execute`). Locally, `workers` threads
each wait on one such process; with a Dask scheduler address the same `execute` calls run on the
cluster's workers (which must have sgplan installed and see the map files) and their rows come
back here, so the database stays on this machine. Rows are written only by this process, one
short transaction each.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, TypeVar

from sgplan.bench.db import ResultsDB
from sgplan.bench.trial import Trial, execute
from sgplan.errors import InputError

R = TypeVar("R")

OnRow = Callable[[dict[str, Any]], None]


@dataclass(frozen=True)
class RunPlan:
    todo: tuple[Trial, ...]
    skipped: int  # trials that already had a row


def plan_run(trials: Sequence[Trial], db: ResultsDB) -> RunPlan:
    """The trials still to run (first occurrence of each key), and how many are done."""
    done = db.finished_keys()
    todo: dict[str, Trial] = {}
    for t in trials:
        if t.key not in done:
            todo.setdefault(t.key, t)
    return RunPlan(tuple(todo.values()), len({t.key for t in trials} & done))


def run_trials(trials: Sequence[Trial], db: ResultsDB, workers: int = 1, scheduler: str | None = None,
               memory_mb: float | None = 4096.0, on_row: OnRow | None = None) -> int:
    """Run every trial, writing its row as it ends; returns how many rows were written."""
    results = _dask(trials, scheduler, memory_mb) if scheduler else _local(trials, workers, memory_mb)
    written = 0
    for row in results:
        written += db.insert(row)
        if on_row:
            on_row(row)
    return written


def _local(trials: Sequence[Trial], workers: int, memory_mb: float | None) -> Iterator[dict[str, Any]]:
    if workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    yield from in_threads(execute, trials, workers, memory_mb)


def in_threads(fn: Callable[..., R], items: Sequence[Any], workers: int, *args: Any) -> Iterator[R]:
    """`fn(item, *args)` for each item on `workers` threads, results as they finish; submitted as
    slots free up, so an interrupt leaves nothing queued behind it."""
    pending = list(reversed(items))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        running: set[Future[R]] = set()
        while pending or running:
            while pending and len(running) < workers:
                running.add(pool.submit(fn, pending.pop(), *args))
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()


def check_dask() -> None:
    """`--scheduler` needs Dask's distributed, the optional extra `sgplan[dask]`."""
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise InputError("--scheduler needs Dask's distributed, not installed: pip install 'sgplan[dask]'")


def _dask(trials: Sequence[Trial], address: str, memory_mb: float | None) -> Iterator[dict[str, Any]]:
    check_dask()
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as e:
        raise InputError(f"--scheduler {address}: cannot connect ({e})") from None
    with client:
        futures = [client.submit(execute, t, memory_mb, key=f"sgplan-trial-{t.key}", pure=False) for t in trials]
        for fut in as_completed(futures):
            yield fut.result()
