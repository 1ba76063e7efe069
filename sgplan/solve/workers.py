"""N processes over the lines of a batch, each keeping the scene, its context and a planner worker.

The parent reads and numbers the lines (`LineReader`), hands each to an idle worker, and yields
the outcomes in input order as they complete. Workers are forked after the scene is loaded, so
they share it copy-on-write and load nothing. Each holds the read end of a lifeline pipe whose
only write end the parent keeps: when the parent dies, SIGKILL included, the pipe reads EOF and
the worker stops itself, which closes its planner worker (and so every Fast Downward process).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import sys
import threading
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any, Protocol

from sgplan.errors import InternalError
from sgplan.solve.batch import BatchDefaults, BatchItem, BatchSolver, GoalLine, LineReader, Outcome
from sgplan.task import TaskPlanner
from sgplan.task.runner import exit_reason

#: Seconds a worker that is told to stop gets before it is killed.
STOP_TIMEOUT_S = 10.0


class LineSource(Protocol):
    """Input lines as they arrive (`sgplan.commands.batch.FdLines`)."""

    eof: bool

    def fileno(self) -> int: ...

    def take(self) -> list[bytes]: ...


@dataclass(frozen=True)
class _Crash:
    """A worker met an exception outside sgplan's hierarchy (a bug): what the parent reports."""

    number: int
    what: str


def _quiet_exit(signum: int, _frame: object) -> None:
    raise SystemExit(128 + signum)  # the parent says why the batch stopped, once


def _watch(lifeline: int) -> None:
    os.read(lifeline, 1)  # returns (empty) only when the parent is gone
    os.kill(os.getpid(), signal.SIGTERM)


def _serve(defaults: BatchDefaults, requests: Connection, results: Connection, lifeline: tuple[int, int],
           inherited: list[Connection]) -> None:
    """A worker's life: solve each line it is sent, until its request pipe closes."""
    os.close(lifeline[1])  # the parent's ends of every pipe: a copy here would hide its death
    for end in inherited:
        end.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _quiet_exit)
    threading.Thread(target=_watch, args=(lifeline[0],), daemon=True).start()
    with TaskPlanner() as task_planner:
        task_planner.prestart()
        solver = BatchSolver(defaults, task_planner)
        while True:
            try:
                seq, line = requests.recv()
            except EOFError:
                return
            results.send((seq, _solve(solver, line)))


def _solve(solver: BatchSolver, line: GoalLine) -> Outcome | _Crash:
    try:
        return solver.solve(line).outcome()
    except Exception as e:  # a bug: no traceback here; the parent ends the batch with exit 6
        logging.getLogger("sgplan").debug("internal error in a batch worker", exc_info=True)
        return _Crash(line.number, f"{e.__class__.__name__}: {e}")


@dataclass
class _Worker:
    process: Any  # multiprocessing.Process
    requests: Connection  # the parent's ends
    results: Connection
    busy: int | None = None  # the sequence number of the line it solves


class WorkerPool:
    """`n` forked workers; use as a context manager (leaving it stops them)."""

    def __init__(self, defaults: BatchDefaults, n: int) -> None:
        ctx = multiprocessing.get_context("fork")
        sys.stdout.flush()  # a child must not inherit unwritten output
        life_r, self._life_w = os.pipe()
        self.workers: list[_Worker] = []
        for _ in range(n):
            req_r, req_w = ctx.Pipe(duplex=False)
            res_r, res_w = ctx.Pipe(duplex=False)
            inherited = [req_w, res_r, *(c for w in self.workers for c in (w.requests, w.results))]
            proc = ctx.Process(target=_serve, args=(defaults, req_r, res_w, (life_r, self._life_w), inherited), daemon=True)
            proc.start()
            req_r.close()
            res_w.close()
            self.workers.append(_Worker(proc, req_w, res_r))
        os.close(life_r)

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, source: LineSource) -> Iterator[Outcome]:
        """The outcome of every non-blank line of `source`, in input order, each as soon as it
        and the lines before it are done."""
        reader, waiting = LineReader(), deque[tuple[int, GoalLine]]()
        done: dict[int, Outcome] = {}
        sent = given = 0
        while True:
            for w in self.workers:
                if w.busy is None and waiting:
                    w.busy, line = waiting.popleft()
                    w.requests.send((w.busy, line))
            while given in done:
                yield done.pop(given)
                given += 1
            busy = [w for w in self.workers if w.busy is not None]
            if source.eof and not waiting and not busy:
                return
            reading = [source] if not source.eof and not waiting else []
            for ready in wait([*reading, *(w.results for w in busy), *(w.process.sentinel for w in busy)]):
                if ready is source:
                    sent = self._read(source, reader, waiting, done, sent)
                else:
                    self._collect(ready, done)

    def _read(self, source: LineSource, reader: LineReader, waiting: deque[tuple[int, GoalLine]],
              done: dict[int, Outcome], seq: int) -> int:
        """Queue the lines that have arrived; an unreadable one is answered here."""
        for raw in source.take():
            line = reader.read(raw)
            if line is None:
                continue
            if line.error is not None:
                done[seq] = BatchItem(line.id, error=line.error, number=line.number).outcome()
            else:
                waiting.append((seq, line))
            seq += 1
        return seq

    def _collect(self, ready: Any, done: dict[int, Outcome]) -> None:
        w = next(w for w in self.workers if ready in (w.results, w.process.sentinel))
        if ready is w.process.sentinel and not w.results.poll():
            raise InternalError(f"a batch worker {exit_reason(w.process.exitcode)} while it solved a line")
        seq, outcome = w.results.recv()
        if isinstance(outcome, _Crash):
            raise InternalError(f"internal error on line {outcome.number}: {outcome.what} (run with -vv for the traceback)")
        done[seq] = outcome
        w.busy = None

    def close(self) -> None:
        """Stop every worker: an idle one ends at EOF on its requests, a busy one on SIGTERM."""
        for w in self.workers:
            w.requests.close()
            if w.busy is not None and w.process.is_alive():
                w.process.terminate()
        for w in self.workers:
            w.process.join(STOP_TIMEOUT_S)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.results.close()
        os.close(self._life_w)
