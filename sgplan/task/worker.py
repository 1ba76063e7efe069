"""The planner worker: one long-lived process that runs Fast Downward calls for one sgplan process.

It imports Fast Downward's translator once, then for every request (a JSON line on stdin) makes a
private ``sgplan-fd-*`` directory, translates there in-process under the call's limits
(``sgplan.task.translate``; it exits after a limit is hit, and the pool starts a fresh worker),
runs the ``downward`` search binary on the result as its own process with what is left of the
limits, answers with a JSON line on stdout and removes the directory. A request may instead
carry a SAS task (one translated earlier, with plans forbidden by the client): then it only
searches; ``keep_sas`` asks for the translated task back. A request for a driver
(``--planner``, or an alias that is a portfolio) runs ``fast-downward.py`` instead, under the
same supervision.

Nothing it starts outlives it: children die with it (parent-death signal), it is a subreaper so
orphaned grandchildren (a planner that forked and exited, a child that called setsid) come back to
it and are killed after every call, and when its stdin closes (sgplan exited, even by SIGKILL) it
kills what runs, removes the directory and exits. Started as ``python -S worker.py PATH...`` (the
paths to import sgplan and the translator from) so that its start-up stays short.
"""

from __future__ import annotations

import gc
import json
import math
import os
import resource
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

if __name__ == "__main__":  # a script run with -S: find sgplan and fast_downward, not this dir
    sys.path[0:1] = sys.argv[1:]

from sgplan import procs  # noqa: E402
from sgplan.task.translate import OUT_OF_TIME, translate  # noqa: E402

_TAIL = 4000  # bytes of each log sent back for diagnostics

_S_OUT_OF_TIME = 23  # FD's exit code for a search out of time
SAS_FILE = "forbidden.sas"  # where a request's own SAS task goes (search only)


class _Client:
    """The request pipe: JSON lines in on fd 0, out on fd 1."""

    def __init__(self) -> None:
        self.buf = b""

    def read(self) -> dict[str, Any] | None:
        while b"\n" not in self.buf:
            chunk = os.read(0, 1 << 20)
            if not chunk:
                return None
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return json.loads(line)

    @staticmethod
    def send(msg: dict[str, Any]) -> None:
        data = (json.dumps(msg) + "\n").encode()
        while data:
            data = data[os.write(1, data):]


def _aliases(downward_dir: Path) -> dict[str, list[str]]:
    """The driver's search aliases, read from its own ``driver/aliases.py``."""
    sys.path.insert(0, str(downward_dir))
    try:
        from driver import aliases  # type: ignore[import-not-found]
    finally:
        sys.path.remove(str(downward_dir))
    return dict(aliases.ALIASES)


def _cpu() -> float:
    """CPU seconds used by this process and its finished children."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _tail(path: Path) -> str:
    try:
        with open(path, "rb") as f:
            f.seek(max(0, path.stat().st_size - _TAIL))
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def _plan_text(plan_file: Path) -> tuple[str | None, str | None]:
    """(plan text, None), (None, None) without a plan, or (None, why) when it is not text. Anytime
    configs write ``plan.1``, ``plan.2``, …: the last is the best."""
    path = plan_file
    if not path.is_file():
        numbered = sorted(
            (int(p.name[len(plan_file.name) + 1:]), p)
            for p in plan_file.parent.glob(plan_file.name + ".*")
            if p.name[len(plan_file.name) + 1:].isdigit()
        )
        if not numbered:
            return None, None
        path = numbered[-1][1]
    data = path.read_bytes()
    try:
        return data.decode("utf-8"), None
    except UnicodeDecodeError as exc:
        return None, f"the plan file is not UTF-8 text (byte {data[exc.start]:#04x} at offset {exc.start})"


class Worker:
    def __init__(self) -> None:
        self.client = _Client()
        self.aliases: dict[Path, dict[str, list[str]]] = {}
        self.retire = False  # set after a call that hit a limit or grew the heap: exit after it

    def _search_args(self, driver: Path, search: str) -> list[str] | None:
        """``--search`` options for the binary, or None when only the driver can run ``search``
        (a portfolio, or a name the driver must reject itself)."""
        if "(" in search:
            return ["--search", search]
        if driver.parent not in self.aliases:
            self.aliases[driver.parent] = _aliases(driver.parent)
        table = self.aliases[driver.parent]
        if search not in table:
            return None
        return [x.replace(" ", "").replace("\n", "") for x in table[search]]

    def _run(self, pid: int, wall: float) -> procs.Exit | None:
        try:
            return procs.wait(pid, wall, 0)
        finally:
            procs.kill_all_children()

    def _translate(self, req: dict[str, Any], work: Path) -> tuple[dict[str, Any], float, float]:
        """Translate (or write the request's SAS task); (reply so far, CPU and wall seconds left).
        A reply with "rc" set ends the call there."""
        limit, wall, mem = float(req["time_limit"]), float(req["wall_limit"]), int(req["memory_limit_mb"])
        if "sas" in req:  # a task translated earlier, edited by the client: search only
            (work / SAS_FILE).write_text(req["sas"])
            return {"t_translate": 0.0, "t_search": 0.0, "stage": "search", "retire": False}, limit, wall
        start = time.monotonic()
        done = translate(work, limit, wall, mem, 0)
        t_translate = time.monotonic() - start
        self.retire = done.retire
        reply: dict[str, Any] = {"t_translate": t_translate, "t_search": 0.0, "stage": "translate", "retire": done.retire}
        cpu_left, wall_left = limit - done.cpu, wall - t_translate
        if done.returncode != 0 or cpu_left <= 0 or wall_left <= 0:
            rc = done.returncode
            return {**reply, "rc": OUT_OF_TIME if rc == 0 else rc, "wall_killed": done.wall_killed or wall_left <= 0,
                    "out": _tail(work / "translate.out"), "err": _tail(work / "translate.err")}, 0, 0
        if req.get("keep_sas"):
            reply["sas"] = (work / "output.sas").read_text()
        return reply, cpu_left, wall_left

    def fast(self, req: dict[str, Any], work: Path, commands: list[list[str]]) -> dict[str, Any]:
        """Translate here, then search; CPU ``time_limit`` for both together (as the driver's
        overall limit), ``wall_limit`` seconds of wall clock for the whole call."""
        start = time.monotonic()
        reply, cpu_left, wall_left = self._translate(req, work)
        if "rc" in reply:
            return reply
        search = commands[-1]
        search_argv, stdin = search[: search.index("<")], work / search[-1]
        sdone = self._run(procs.spawn(search_argv, work, stdin, "search", cpu_left, int(req["memory_limit_mb"])), wall_left)
        if sdone is None:
            return {"cancelled": True}
        rc = sdone.returncode
        if rc in (-signal.SIGXCPU, -signal.SIGKILL) and sdone.cpu >= cpu_left - 0.05:
            rc = _S_OUT_OF_TIME
        plan, plan_error = _plan_text(work / "plan")
        return {**reply, "stage": "search", "rc": rc, "wall_killed": sdone.wall_killed,
                "t_search": time.monotonic() - start - reply["t_translate"], "plan": plan, "plan_error": plan_error,
                "out": _tail(work / "search.out"), "err": _tail(work / "search.err")}

    def driver(self, req: dict[str, Any], work: Path, commands: list[list[str]]) -> dict[str, Any]:
        limit, mem = float(req["time_limit"]), int(req["memory_limit_mb"])
        # The driver sets its own limits on its components; ours (looser) bound the driver itself.
        done = self._run(procs.spawn(commands[0], work, None, "driver", limit + 5, mem + 512), float(req["wall_limit"]))
        if done is None:
            return {"cancelled": True}
        plan, plan_error = _plan_text(work / "plan")
        return {"stage": "driver", "rc": done.returncode, "wall_killed": done.wall_killed, "plan": plan,
                "plan_error": plan_error, "out": _tail(work / "driver.out"), "err": _tail(work / "driver.err")}

    def _commands(self, req: dict[str, Any]) -> tuple[bool, list[list[str]]]:
        """(fast, the command lines of the call), relative to its directory."""
        driver = Path(req["driver"])
        search_args = self._search_args(driver, req["search"]) if req["fast"] else None
        if search_args is not None:
            binary = driver.parent / "builds" / "release" / "bin" / "downward"
            translate = [sys.executable, "-m", "fast_downward.translate", "domain.pddl", "problem.pddl", "--sas-file", "output.sas"]
            if "sas" not in req:
                return True, [translate, [str(binary), *search_args, "--internal-plan-file", "plan", "<", "output.sas"]]
            # What the client did to the translated task, as a step a user can re-run.
            forbid = [sys.executable, "-m", "sgplan.task.sascmd", "output.sas", *req["leave_out"], "--sas-file", SAS_FILE]
            return True, [translate, forbid, [str(binary), *search_args, "--internal-plan-file", "plan", "<", SAS_FILE]]
        limit, mem = float(req["time_limit"]), int(req["memory_limit_mb"])
        argv = [sys.executable, str(driver), "--overall-time-limit", f"{max(1, math.ceil(limit))}s",
                "--overall-memory-limit", f"{mem}M", "--plan-file", "plan", "--sas-file", "output.sas"]
        files = ["domain.pddl", "problem.pddl"]
        argv += files + ["--search", req["search"]] if "(" in req["search"] else ["--alias", req["search"], *files]
        return False, [argv]

    def handle(self, req: dict[str, Any]) -> dict[str, Any]:
        cpu = _cpu()
        reply = self._handle(req)
        return {**reply, "cpu": _cpu() - cpu}

    def _handle(self, req: dict[str, Any]) -> dict[str, Any]:
        fast, commands = self._commands(req)
        work = Path(tempfile.mkdtemp(prefix="sgplan-fd-"))
        try:
            # Named to the client first: if this worker dies from here on, the client removes it.
            self.client.send({"event": "started", "work": str(work), "commands": commands})
            if "sas" not in req:
                (work / "domain.pddl").write_text(req["domain"])
                (work / "problem.pddl").write_text(req["problem"])
            return self.fast(req, work, commands) if fast else self.driver(req, work, commands)
        finally:
            shutil.rmtree(work, ignore_errors=True)

    def serve(self) -> None:
        while True:
            req = self.client.read()
            if req is None:
                return
            try:
                reply = self.handle(req)
            except Exception as exc:  # reported to the client, which turns it into an error status
                reply = {"error": f"{exc.__class__.__name__}: {exc}"}
            if reply.get("cancelled"):
                return  # the client went away mid-call
            self.client.send({"event": "done", **reply})
            if self.retire:
                return


# A tiny task with the features sgplan's tasks use (typing, negative and disjunctive conditions,
# forall, conditional effects, equality, an or-goal that becomes axioms), to warm the translator.
_WARM_DOMAIN = """(define (domain warm)
  (:requirements :typing :negative-preconditions :disjunctive-preconditions :universal-preconditions
                 :conditional-effects :equality)
  (:types t o) (:constants c - t)
  (:predicates (at ?x - t) (seen ?x - t) (link ?x ?y - t) (safe ?o - o) (blocks ?o - o ?x - t))
  (:action go :parameters (?a ?b - t)
    :precondition (and (at ?a) (link ?a ?b) (not (= ?a ?b)) (forall (?o - o) (or (not (blocks ?o ?b)) (safe ?o))))
    :effect (and (not (at ?a)) (at ?b) (seen ?b) (when (seen c) (seen ?a))))
  (:action fix :parameters (?o - o ?a - t) :precondition (and (at ?a) (not (safe ?o))) :effect (safe ?o)))"""
_WARM_PROBLEM = """(define (problem warm) (:domain warm) (:objects a b - t x - o)
  (:init (at a) (link a b) (link b c) (link c a) (blocks x c))
  (:goal (and (or (seen c) (and (seen b) (safe x))) (not (at a)))))"""


def _warm_up() -> None:
    """Import the translator and run it once on a tiny task while sgplan still compiles, so the
    first real call does not pay for what a first run sets up (about as much as a call)."""
    import io
    from contextlib import redirect_stdout

    try:
        from fast_downward.translate import main as fd_main, options
    except ImportError:
        return  # driver requests still work; a fast request reports the import error itself
    # In memory files (no directory that a kill during start-up could leave behind).
    fds = [os.memfd_create(name) for name in ("domain.pddl", "problem.pddl", "output.sas")]
    try:
        os.write(fds[0], _WARM_DOMAIN.encode())
        os.write(fds[1], _WARM_PROBLEM.encode())
        domain, problem, sas = (f"/proc/self/fd/{fd}" for fd in fds)
        options.set_options([domain, problem, "--sas-file", sas])
        with redirect_stdout(io.StringIO()):
            fd_main.main()
    finally:
        for fd in fds:
            os.close(fd)


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is sgplan's to handle
    procs.become_subreaper()
    _warm_up()
    _Client.send({"event": "ready"})
    Worker().serve()
    procs.kill_all_children()
    # sgplan waits for this exit: spare it the full collections over the translator's objects
    # that the interpreter's exit would run; nothing is left open to finalize.
    gc.freeze()


if __name__ == "__main__":
    main()
