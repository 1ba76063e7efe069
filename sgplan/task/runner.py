"""The client side of the planner workers: a pool that one sgplan run (a solve, a benchmark) owns.

Each call takes an idle worker (``sgplan.task.worker``) or starts one, sends it the PDDL and waits
for its answer; parallel calls use different workers, and every call runs in its own directory
and its own processes inside the worker. Closing the pool (or leaving its ``with`` block, also on
an exception or a signal turned into one) closes every worker, which kills what it runs and
removes its directory before it exits.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import sgplan
from sgplan.errors import PlannerError

_WORKER = Path(__file__).with_name("worker.py")
#: Seconds to wait for a new worker's first answer (interpreter start-up on a loaded machine).
START_TIMEOUT_S = 30.0
#: Seconds a closing worker gets to clean up before it is killed.
CLOSE_TIMEOUT_S = 5.0


def _import_paths() -> list[str]:
    """Where the worker (run with ``python -S``) finds sgplan and Fast Downward's translator."""
    paths = [str(Path(sgplan.__file__).resolve().parents[1])]
    spec = importlib.util.find_spec("fast_downward")
    if spec is not None and spec.submodule_search_locations:
        paths.append(str(Path(next(iter(spec.submodule_search_locations))).parent))
    return paths


def exit_reason(returncode: int) -> str:
    if returncode < 0:
        try:
            return f"was killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"was killed by signal {-returncode}"
    return f"exited with code {returncode}"


class _Conn:
    """One worker process and its JSON-lines pipe."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-S", str(_WORKER), *_import_paths()],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            start_new_session=True,  # terminal signals go to sgplan, which closes its workers
        )
        self.buf = b""
        self.ready = False

    def alive(self) -> bool:
        return self.proc.poll() is None

    def send(self, msg: dict[str, Any]) -> None:
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write((json.dumps(msg) + "\n").encode())
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError) as exc:
            raise PlannerError(f"cannot send to the planner worker: {exc}") from None

    def _next(self, deadline: float) -> dict[str, Any] | None:
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                return None
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                raise PlannerError(f"Fast Downward's translator crashed: the planner worker {exit_reason(self.proc.wait())}")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        msg: dict[str, Any] = json.loads(line)
        if msg.get("event") == "ready":  # sent once, when the worker has warmed up
            self.ready = True
        return msg

    def recv(self, timeout: float) -> dict[str, Any] | None:
        """The next answer, or None when ``timeout`` seconds pass first."""
        deadline = time.monotonic() + timeout
        while True:
            msg = self._next(deadline)
            if msg is None or msg.get("event") != "ready":
                return msg

    def wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not self.ready and self._next(deadline) is not None:
            pass

    def close(self) -> None:
        """EOF on its stdin: the worker kills what it runs, removes its directory and exits."""
        if self.proc.stdin is not None and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        try:
            self.proc.wait(timeout=CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            try:  # the worker leads its own process group, which its search processes share
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()


class TaskPlanner(contextlib.AbstractContextManager["TaskPlanner"]):
    """A pool of planner workers; thread-safe. Use as a context manager, or call ``close()``."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._idle: list[_Conn] = []
        self._busy: set[_Conn] = set()
        self._closed = False

    def __exit__(self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def prestart(self) -> None:
        """Start a worker now, so that its start-up overlaps other work."""
        with self._lock:
            if not self._closed and not self._idle and not self._busy:
                self._idle.append(_Conn())

    def warm(self) -> None:
        """Start a worker and wait until it is ready (a benchmark, before its clock starts)."""
        self.prestart()
        with self._lock:
            conns = list(self._idle)
        for conn in conns:
            conn.wait_ready(START_TIMEOUT_S)

    def _take(self) -> _Conn:
        with self._lock:
            if self._closed:
                raise PlannerError("the task planner is closed")
            while self._idle:
                conn = self._idle.pop()
                if conn.alive():
                    break
                conn.close()
            else:
                conn = _Conn()
            self._busy.add(conn)
            return conn

    def _give(self, conn: _Conn, healthy: bool) -> None:
        with self._lock:
            self._busy.discard(conn)
            keep = healthy and not self._closed
            if keep:
                self._idle.append(conn)
        if not keep:
            conn.close()

    def call(self, request: dict[str, Any], on_start: Any, timeout: float) -> dict[str, Any]:
        """Run one request; ``on_start(started_message)`` runs once the worker has begun it.

        PlannerError when the worker died; ``{"backstop": True}`` when it did not answer within
        ``timeout`` seconds after starting (the worker is then closed, which kills the call).
        """
        conn = self._take()
        healthy = False
        work: str | None = None
        try:
            conn.send(request)
            started = conn.recv(START_TIMEOUT_S + timeout)
            if started is None:
                return {"backstop": True}
            work = started["work"]
            on_start(started)
            done = conn.recv(timeout)
            if done is None:
                return {"backstop": True}
            healthy = "error" not in done and not done.get("retire")
            return done
        finally:
            self._give(conn, healthy)
            if not healthy and work is not None:
                shutil.rmtree(work, ignore_errors=True)  # a worker that died could not remove it

    def close(self) -> None:
        with self._lock:
            self._closed = True
            conns = [*self._idle, *self._busy]
            self._idle.clear()
        for conn in conns:
            conn.close()
