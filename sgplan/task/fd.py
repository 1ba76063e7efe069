"""Run the real Fast Downward planner (PyPI ``up-fast-downward``) on PDDL text.

Calls go through a planner worker (``sgplan.task.worker``, via ``TaskPlanner``) that imported the
translator once: per call it translates in the worker process itself and runs the ``downward``
search binary as its own process, each in the call's private directory under CPU and memory
limits, so a call costs milliseconds instead of the driver's start-up. With a driver given
(``--planner``), or an alias the driver resolves to a portfolio, the worker runs
``fast-downward.py`` itself.
"""

from __future__ import annotations

import ast
import importlib.util
import logging
import math
import re
import shlex
import signal
import time
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from sgplan.errors import PlannerError
from sgplan.task.runner import TaskPlanner

log = logging.getLogger(__name__)

#: Seconds of wall clock a call gets beyond its CPU time limit when no wall-clock limit is given
#: (the limit is CPU time, as the driver's; a loaded machine or a hung child needs the wall clock
#: too), and that sgplan waits for a worker's answer beyond the wall-clock limit.
BACKSTOP_GRACE_S = 5.0


class PlannerStatus(str, Enum):
    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"  # proved: the task has no plan
    INCOMPLETE = "incomplete"  # an incomplete search gave up: no plan found, nothing proved
    TIMEOUT = "timeout"
    OUT_OF_MEMORY = "out_of_memory"
    UNSUPPORTED = "unsupported"
    ERROR = "error"


@dataclass(frozen=True)
class GroundAction:
    """One plan step as FD prints it (names lower-cased)."""

    name: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return "(" + " ".join((self.name, *self.args)) + ")"


@dataclass(frozen=True)
class PlannerConfig:
    """How to call FD: ``search`` is an ``--alias`` name, or a ``--search`` string if it has "("."""

    search: str = "lama-first"
    time_limit: float = 30.0  # CPU seconds for translation and search together, as the driver's
    wall_limit: float | None = None  # wall-clock seconds for the call; None: time_limit + BACKSTOP_GRACE_S
    memory_limit_mb: int = 2000
    driver: Path | None = None  # None: the driver of the installed up_fast_downward
    optimal: bool = False  # ``search`` is optimal for the task's costs (sgplan.task.search)
    cap: float | None = None  # CPU seconds for ``search`` when ``fallback`` follows it
    fallback: str | None = None  # run when ``search`` runs out of ``cap``


@dataclass(frozen=True)
class PlannerResult:
    status: PlannerStatus
    plan: tuple[GroundAction, ...] | None
    cost: float | None
    wall_time: float
    commands: tuple[str, ...]  # shell lines that re-run the call by hand (``cd WORK && ...``)
    returncode: int | None
    message: str
    time_translate: float = 0.0
    time_search: float = 0.0
    cpu_time: float = 0.0  # CPU seconds of the call (translator, search, the worker's own work)
    sas: str | None = field(default=None, repr=False, compare=False)  # the translated task, if asked for
    optimal: bool = False  # solved by an optimal search: no plan of the task costs less


# FD exit codes (driver/returncodes.py of FD 26.x).
_EXIT_STATUS = {
    0: PlannerStatus.SOLVED,
    1: PlannerStatus.SOLVED,  # plan found, then out of memory (anytime configs)
    2: PlannerStatus.SOLVED,  # plan found, then out of time
    3: PlannerStatus.SOLVED,
    10: PlannerStatus.UNSOLVABLE,  # translator proved it
    11: PlannerStatus.UNSOLVABLE,
    12: PlannerStatus.INCOMPLETE,  # search space exhausted by an incomplete search
    13: PlannerStatus.INCOMPLETE,  # unsolvable within a cost bound: not a proof without one
    20: PlannerStatus.OUT_OF_MEMORY,
    21: PlannerStatus.TIMEOUT,
    22: PlannerStatus.OUT_OF_MEMORY,
    23: PlannerStatus.TIMEOUT,
    24: PlannerStatus.TIMEOUT,
    34: PlannerStatus.UNSUPPORTED,
    37: PlannerStatus.UNSUPPORTED,
}

_EXIT_TEXT = {
    10: "translator proved the task unsolvable",
    11: "search proved the task unsolvable",
    12: "search gave up without a plan (incomplete search: not a proof of unsolvability)",
    13: "search found no plan within the cost bound",
    20: "translator ran out of memory",
    21: "translator ran out of time",
    22: "search ran out of memory",
    23: "search ran out of time",
    24: "search ran out of memory and time",
}


def locate_driver() -> Path:
    """The ``fast-downward.py`` driver of the installed ``up_fast_downward`` package.

    Found without importing the package (its ``__init__`` needs unified_planning).
    """
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        raise PlannerError(
            "Fast Downward not found: install the PyPI package up-fast-downward "
            "(pip install up-fast-downward) or pass a driver path"
        )
    driver = Path(next(iter(spec.submodule_search_locations))) / "downward" / "fast-downward.py"
    if not driver.is_file():
        raise PlannerError(f"Fast Downward driver missing from up_fast_downward: {driver}")
    return driver


def parse_plan(text: str) -> tuple[tuple[GroundAction, ...], float | None]:
    """Parse an FD plan file: ``(action a b)`` lines, ``;`` comments, ``; cost = N``."""
    steps: list[GroundAction] = []
    cost: float | None = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        if line.startswith(";"):
            m = re.match(r";\s*cost\s*=\s*([0-9.eE+-]+)", line)
            if m:
                cost = _cost(m.group(1), raw)
            continue
        if not (line.startswith("(") and line.endswith(")")):
            raise PlannerError(f"unreadable plan line from Fast Downward: {raw!r}")
        words = line[1:-1].split()
        if not words:
            raise PlannerError(f"empty action in Fast Downward plan: {raw!r}")
        steps.append(GroundAction(words[0].lower(), tuple(w.lower() for w in words[1:])))
    return tuple(steps), cost


def _cost(text: str, raw: str) -> float:
    """A plan's cost: a finite number, or the planner's output is unreadable."""
    try:
        cost = float(text)
    except ValueError:
        cost = math.nan
    if not math.isfinite(cost):
        raise PlannerError(f"unreadable plan cost from Fast Downward: {raw.strip()!r}")
    return cost


# Driver lines that say nothing about why FD failed.
_NOISE = ("INFO ", "Driver aborting", "translate exit code", "search exit code", "Remove intermediate")


def _diagnostic(stderr: str, stdout: str) -> str:
    """The most telling line of FD's output: the last stderr line, else the last real stdout line."""
    for text, skip in ((stderr, ("INFO ",)), (stdout, _NOISE)):
        lines = [ln.strip() for ln in text.splitlines()]
        lines = [ln for ln in lines if ln and not ln.startswith(skip) and not ln.startswith("[t=")]
        if lines:
            line = lines[-1]
            # The driver prints a crashed translator's stderr as one bytes repr: unpack it.
            if line.startswith(("b'", 'b"')):
                try:
                    inner = ast.literal_eval(line).decode(errors="replace")
                    line = [ln for ln in inner.splitlines() if ln.strip()][-1].strip()
                except (ValueError, SyntaxError, IndexError, AttributeError):
                    pass
            return line[:300]
    return "(no output)"



def _shell_line(work: str, commands: list[list[str]]) -> str:
    """One line a user can paste: ``cd WORK && translate && search < output.sas``."""
    parts = [shlex.join(cmd[: cmd.index("<")]) + " < " + shlex.quote(cmd[-1]) if "<" in cmd else shlex.join(cmd)
             for cmd in commands]
    return " && ".join([f"cd {shlex.quote(work)}", *parts])


def _signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


def _failure(reply: dict[str, Any], rc: int, status: PlannerStatus, who: str) -> str:
    if rc < 0:
        return f"Fast Downward {who} crashed (killed by {_signal_name(rc)}): {_diagnostic(reply.get('err', ''), reply.get('out', ''))}"
    if status in (PlannerStatus.ERROR, PlannerStatus.UNSUPPORTED):
        return f"Fast Downward {who} exited {rc}: {_diagnostic(reply.get('err', ''), reply.get('out', ''))}"
    return _EXIT_TEXT.get(rc, f"Fast Downward {who} exited {rc}")


def _solved(reply: dict[str, Any], rc: int, base: dict[str, Any], who: str) -> PlannerResult:
    if reply.get("plan_error"):
        return PlannerResult(PlannerStatus.ERROR, None, None, **base, returncode=rc,
                             message=f"unreadable Fast Downward output: {reply['plan_error']}")
    if reply.get("plan") is None:
        return PlannerResult(PlannerStatus.ERROR, None, None, **base, returncode=rc,
                             message=f"Fast Downward {who} exited {rc} without a plan file: "
                                     f"{_diagnostic(reply.get('err', ''), reply.get('out', ''))}")
    try:
        plan, cost = parse_plan(reply["plan"])
    except PlannerError as exc:
        return PlannerResult(PlannerStatus.ERROR, None, None, **base, returncode=rc, message=str(exc))
    text = f"plan of {len(plan)} steps" + (f", cost {cost:g}" if cost is not None else "")
    return PlannerResult(PlannerStatus.SOLVED, plan, cost, **base, returncode=rc, message=text)


def _result(reply: dict[str, Any], config: PlannerConfig, driver: Path, wall: float, commands: tuple[str, ...]) -> PlannerResult:
    """Map a worker's answer to a result, with the statuses of FD's exit codes."""
    base: dict[str, Any] = {"wall_time": wall, "commands": commands, "cpu_time": reply.get("cpu", 0.0),
                            "time_translate": reply.get("t_translate", 0.0), "time_search": reply.get("t_search", 0.0),
                            "sas": reply.get("sas")}
    if "error" in reply:
        return PlannerResult(PlannerStatus.ERROR, None, None, **base, returncode=None,
                             message=f"the planner worker failed: {reply['error']}")
    if reply.get("backstop") or reply.get("wall_killed"):
        return PlannerResult(PlannerStatus.TIMEOUT, None, None, **base, returncode=None,
                             message=f"Fast Downward killed after {wall:.1f} s wall clock (limit {_wall_limit(config):g} s)")
    rc = int(reply["rc"])
    who = {"translate": "translator", "search": "search", "driver": f"driver {driver}"}[reply["stage"]]
    status = _EXIT_STATUS.get(rc, PlannerStatus.ERROR)
    if reply["stage"] == "driver" and rc in (-signal.SIGXCPU, 256 - signal.SIGXCPU):
        status = PlannerStatus.TIMEOUT  # the driver's translator dies of the CPU rlimit's signal
    if reply["stage"] == "translate" and status is PlannerStatus.SOLVED:
        status = PlannerStatus.ERROR  # the translator exits 0 or fails; 1-3 are search codes
    if status is PlannerStatus.SOLVED:
        return _solved(reply, rc, base, who)
    return PlannerResult(status, None, None, **base, returncode=rc, message=_failure(reply, rc, status, who))


def _request(config: PlannerConfig) -> dict[str, Any]:
    """What every request carries (the driver is added when it is located)."""
    return {"fast": config.driver is None, "search": config.search, "time_limit": config.time_limit,
            "memory_limit_mb": int(config.memory_limit_mb), "wall_limit": _wall_limit(config)}


def _wall_limit(config: PlannerConfig) -> float:
    return config.wall_limit if config.wall_limit is not None else config.time_limit + BACKSTOP_GRACE_S


def run_fast_downward(
    domain_pddl: str, problem_pddl: str, config: PlannerConfig = PlannerConfig(), planner: TaskPlanner | None = None,
    *, keep_sas: bool = False,
) -> PlannerResult:
    """Plan with Fast Downward; never raises for planner failures, reports them in the status.

    ``planner``: the worker pool to use (a solve keeps one for all its calls); without it a pool
    is started for this call alone, which adds the worker's start-up (tens of milliseconds).
    ``keep_sas``: return the translated task in ``sas`` (worker calls, translation succeeded).
    """
    request = {**_request(config), "domain": domain_pddl, "problem": problem_pddl, "keep_sas": keep_sas}
    return _run(request, config, planner)


def run_search(sas: str, leave_out: list[str], config: PlannerConfig, planner: TaskPlanner | None = None) -> PlannerResult:
    """Search a SAS task (an earlier translation, edited) with Fast Downward's ``downward`` binary,
    under ``config``'s limits, as a worker call; ``leave_out``: the options of ``python -m
    sgplan.task.sascmd`` that made it from the translation, for the logged command line."""
    if config.driver is not None:
        return PlannerResult(PlannerStatus.ERROR, None, None, 0.0, (), None, "a SAS task needs the worker's search, not a driver")
    return _run({**_request(config), "sas": sas, "leave_out": leave_out}, config, planner)


def _run(request: dict[str, Any], config: PlannerConfig, planner: TaskPlanner | None) -> PlannerResult:
    if planner is None:
        with TaskPlanner() as own:
            return _run(request, config, own)
    start = time.monotonic()
    try:
        driver = Path(config.driver).absolute() if config.driver is not None else locate_driver()
    except PlannerError as exc:
        return PlannerResult(PlannerStatus.ERROR, None, None, 0.0, (), None, str(exc))
    if not driver.is_file():
        return PlannerResult(PlannerStatus.ERROR, None, None, 0.0, (), None, f"Fast Downward driver not found: {driver}")
    commands: list[str] = []

    def started(msg: dict[str, Any]) -> None:
        commands.append(_shell_line(msg["work"], msg["commands"]))
        log.info("fast downward (limits %gs CPU, %d MB): %s", config.time_limit, config.memory_limit_mb, commands[0])

    try:
        reply = planner.call({**request, "driver": str(driver)}, started, _wall_limit(config) + BACKSTOP_GRACE_S)
    except PlannerError as exc:
        reply = {"error": str(exc)}
    return _result(reply, config, driver, time.monotonic() - start, tuple(commands))
