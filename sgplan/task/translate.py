"""Fast Downward's translator, run inside the planner worker under limits and a watchdog.

The worker imported the translator once; each call runs it in the worker itself, in the call's
directory, with its output in files there. Limits are the ones FD's driver sets, applied to the
worker for the duration of the call: CPU seconds (RLIMIT_CPU's soft limit, counted from what the
worker has used so far), address space (RLIMIT_AS), and a wall-clock timer. A limit hit raises
inside the translator; the worker then answers and exits (its heap may be in any state), and the
pool starts a fresh one. A watchdog thread ends the worker at once when sgplan goes away mid-call,
since nothing else can interrupt the translator.
"""

from __future__ import annotations

import math
import os
import resource
import select
import shutil
import signal
import threading
import traceback
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

from sgplan.errors import PlannerTimeout

# The translator's exit codes (FD's driver/returncodes.py).
OUT_OF_MEMORY, OUT_OF_TIME, CRITICAL_ERROR, INPUT_ERROR = 20, 21, 30, 31
#: A worker whose heap grew past this after a call exits: the next call gets a fresh one.
RETIRE_RSS_MB = 512


@dataclass(frozen=True)
class Translated:
    returncode: int  # 0, or the code FD's translator exits with
    wall_killed: bool  # the wall-clock timer, not the CPU limit, ended it
    retire: bool  # the worker should exit after answering
    cpu: float  # CPU seconds it used


class _Armed:
    """The limit handlers raise only while a translation runs (a late signal is ignored)."""

    def __init__(self) -> None:
        self.on = False
        self.wall = False

    def handler(self, signum: int, _frame: FrameType | None) -> None:
        if self.on:
            self.on = False
            self.wall = signum == signal.SIGALRM
            raise PlannerTimeout("translator time limit")


@contextmanager
def _limits(limit: float, wall: float, memory_mb: int, armed: _Armed) -> Iterator[None]:
    cpu, mem = resource.getrlimit(resource.RLIMIT_CPU), resource.getrlimit(resource.RLIMIT_AS)
    used = sum(os.times()[:2])
    soft_cpu = math.ceil(used + limit)
    if cpu[1] != resource.RLIM_INFINITY:
        soft_cpu = min(soft_cpu, cpu[1])
    soft_mem = int(memory_mb) * 1024 * 1024
    if mem[1] != resource.RLIM_INFINITY:
        soft_mem = min(soft_mem, mem[1])
    handlers = signal.signal(signal.SIGXCPU, armed.handler), signal.signal(signal.SIGALRM, armed.handler)
    armed.on = True
    try:
        resource.setrlimit(resource.RLIMIT_CPU, (soft_cpu, cpu[1]))
        resource.setrlimit(resource.RLIMIT_AS, (soft_mem, mem[1]))
        signal.setitimer(signal.ITIMER_REAL, max(wall, 0.001))
        yield
    finally:
        armed.on = False
        signal.setitimer(signal.ITIMER_REAL, 0)
        resource.setrlimit(resource.RLIMIT_AS, mem)
        resource.setrlimit(resource.RLIMIT_CPU, cpu)
        signal.signal(signal.SIGXCPU, handlers[0])
        signal.signal(signal.SIGALRM, handlers[1])


@contextmanager
def _abandon_on_eof(watch_fd: int, work: Path) -> Iterator[None]:
    """While the body runs, a thread waits on ``watch_fd``: readable means the client closed the
    pipe (sgplan exited, was killed, or cancelled), so it removes ``work`` and ends the process."""
    stop_r, stop_w = os.pipe()

    def watch() -> None:
        ready, _, _ = select.select([watch_fd, stop_r], [], [])
        if watch_fd in ready:
            _remove(work)
            os._exit(0)

    thread = threading.Thread(target=watch, name="sgplan-watchdog", daemon=True)
    thread.start()
    try:
        yield
    finally:
        os.write(stop_w, b"x")
        thread.join()
        os.close(stop_r)
        os.close(stop_w)


def _remove(work: Path) -> None:
    """Remove ``work`` while the translator may still make files in it: a file made between
    rmtree's listing and its rmdir would keep the directory, so remove again until it is gone
    (once it is, nothing can be made in it)."""
    for _ in range(100):
        shutil.rmtree(work, ignore_errors=True)
        if not os.path.lexists(work):
            return


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _run(limit: float, wall: float, memory_mb: int, armed: _Armed, err: object) -> int:
    from fast_downward.translate import main, options, pddl_parser

    try:
        with _limits(limit, wall, memory_mb, armed):
            options.set_options(["domain.pddl", "problem.pddl", "--sas-file", "output.sas"])
            main.main()
        return 0
    except MemoryError:
        return OUT_OF_MEMORY
    except PlannerTimeout:
        return OUT_OF_TIME
    except pddl_parser.ParseError as exc:
        print(exc)
        return INPUT_ERROR
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else CRITICAL_ERROR
    except Exception:  # a translator bug: its traceback is the diagnostic, as the driver shows it
        traceback.print_exc(file=err)  # type: ignore[arg-type]
        return CRITICAL_ERROR


def translate(work: Path, limit: float, wall: float, memory_mb: int, watch_fd: int) -> Translated:
    """Translate ``work``/domain.pddl and problem.pddl to ``work``/output.sas, as FD's driver
    would run ``python -m fast_downward.translate`` there: ``limit`` CPU seconds, ``wall``
    seconds of wall clock, ``memory_mb`` of address space."""
    armed = _Armed()
    cwd = os.getcwd()
    cpu = sum(os.times()[:2])
    with open(work / "translate.out", "w") as out, open(work / "translate.err", "w") as err, _abandon_on_eof(watch_fd, work):
        os.chdir(work)
        try:
            with redirect_stdout(out), redirect_stderr(err):
                rc = _run(limit, wall, memory_mb, armed, err)
        finally:
            os.chdir(cwd)
    retire = rc not in (0, INPUT_ERROR) or _rss_mb() > RETIRE_RSS_MB
    return Translated(rc, armed.wall, retire, sum(os.times()[:2]) - cpu)
