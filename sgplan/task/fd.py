"""Run the real Fast Downward planner (PyPI ``up-fast-downward``) on PDDL text.

Every call runs in its own temporary directory (FD writes its SAS and plan files to disk, and two
runs sharing a directory corrupt each other), in its own process group (so a wall-clock backstop
can kill the driver, the translator and the search binary together), with its output captured in
files in that directory (so the translator's chatter never reaches our stdout).
"""

from __future__ import annotations

import ast
import importlib.util
import logging
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from sgplan.errors import PlannerError

log = logging.getLogger(__name__)

#: Seconds the wall-clock backstop waits beyond the time limit FD enforces itself (FD's limit is
#: CPU time, set with setrlimit; a loaded machine or a hung child needs the wall clock too).
BACKSTOP_GRACE_S = 5.0


class PlannerStatus(str, Enum):
    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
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
    time_limit: float = 30.0
    memory_limit_mb: int = 2000
    driver: Path | None = None  # None: the driver of the installed up_fast_downward


@dataclass(frozen=True)
class PlannerResult:
    status: PlannerStatus
    plan: tuple[GroundAction, ...] | None
    cost: float | None
    wall_time: float
    command: tuple[str, ...]
    returncode: int | None
    message: str


# FD exit codes (driver/returncodes.py of FD 26.x).
_EXIT_STATUS = {
    0: PlannerStatus.SOLVED,
    1: PlannerStatus.SOLVED,  # plan found, then out of memory (anytime configs)
    2: PlannerStatus.SOLVED,  # plan found, then out of time
    3: PlannerStatus.SOLVED,
    10: PlannerStatus.UNSOLVABLE,  # translator proved it
    11: PlannerStatus.UNSOLVABLE,
    12: PlannerStatus.UNSOLVABLE,  # search space exhausted by an incomplete search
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
    12: "search space exhausted without a plan (incomplete search)",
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
                cost = float(m.group(1))
            continue
        if not (line.startswith("(") and line.endswith(")")):
            raise PlannerError(f"unreadable plan line from Fast Downward: {raw!r}")
        words = line[1:-1].split()
        if not words:
            raise PlannerError(f"empty action in Fast Downward plan: {raw!r}")
        steps.append(GroundAction(words[0].lower(), tuple(w.lower() for w in words[1:])))
    return tuple(steps), cost


def _plan_text(plan_file: Path) -> str | None:
    """The plan FD wrote: ``plan_file``, or the last of ``plan_file.N`` (anytime configs)."""
    if plan_file.is_file():
        return plan_file.read_text()
    numbered = []
    for p in plan_file.parent.glob(plan_file.name + ".*"):
        suffix = p.name[len(plan_file.name) + 1 :]
        if suffix.isdigit():
            numbered.append((int(suffix), p))
    if not numbered:
        return None
    return max(numbered)[1].read_text()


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


def _build_command(driver: Path, work: Path, config: PlannerConfig) -> list[str]:
    t = max(1, math.ceil(config.time_limit))  # the driver takes whole seconds only
    cmd = [
        sys.executable,
        str(driver),
        "--overall-time-limit",
        f"{t}s",
        "--overall-memory-limit",
        f"{int(config.memory_limit_mb)}M",
        "--plan-file",
        str(work / "plan"),
        "--sas-file",
        str(work / "output.sas"),
    ]
    files = [str(work / "domain.pddl"), str(work / "problem.pddl")]
    # Driver options come before the input files, component options (--search) after them.
    if "(" in config.search:
        return cmd + files + ["--search", config.search]
    return cmd + ["--alias", config.search] + files


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def run_fast_downward(
    domain_pddl: str, problem_pddl: str, config: PlannerConfig = PlannerConfig()
) -> PlannerResult:
    """Plan with Fast Downward; never raises for planner failures, reports them in the status."""
    start = time.monotonic()
    try:
        driver = config.driver if config.driver is not None else locate_driver()
    except PlannerError as exc:
        return PlannerResult(PlannerStatus.ERROR, None, None, 0.0, (), None, str(exc))
    driver = Path(driver).absolute()  # FD runs with cwd = its temp dir
    if not driver.is_file():
        return PlannerResult(
            PlannerStatus.ERROR, None, None, 0.0, (), None,
            f"Fast Downward driver not found: {driver}",
        )

    with tempfile.TemporaryDirectory(prefix="sgplan-fd-") as tmp:
        work = Path(tmp)
        (work / "domain.pddl").write_text(domain_pddl)
        (work / "problem.pddl").write_text(problem_pddl)
        cmd = _build_command(driver, work, config)
        log.info("fast downward: %s", shlex.join(cmd))
        out_path, err_path = work / "stdout.log", work / "stderr.log"
        timed_out = False
        with open(out_path, "wb") as out, open(err_path, "wb") as err:
            try:
                proc = subprocess.Popen(
                    cmd, cwd=work, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                    start_new_session=True,  # own process group: the backstop kills all of it
                )
            except OSError as exc:
                return PlannerResult(
                    PlannerStatus.ERROR, None, None, time.monotonic() - start, tuple(cmd), None,
                    f"cannot start Fast Downward driver {driver}: {exc}",
                )
            try:
                proc.wait(timeout=config.time_limit + BACKSTOP_GRACE_S)
            except subprocess.TimeoutExpired:
                timed_out = True
                _kill_group(proc)
                proc.wait()
            except BaseException:
                # A KeyboardInterrupt must not leave FD running.
                _kill_group(proc)
                proc.wait()
                raise
        wall = time.monotonic() - start
        rc = proc.returncode
        if timed_out:
            return PlannerResult(
                PlannerStatus.TIMEOUT, None, None, wall, tuple(cmd), None,
                f"Fast Downward killed after {wall:.1f} s wall clock (limit {config.time_limit} s)",
            )
        stdout = out_path.read_text(errors="replace")
        stderr = err_path.read_text(errors="replace")
        status = _EXIT_STATUS.get(rc, PlannerStatus.ERROR)
        if rc in (-signal.SIGXCPU, 256 - signal.SIGXCPU):
            # The translator (Python) dies of the CPU rlimit's signal instead of exiting 21.
            status = PlannerStatus.TIMEOUT
        if status is PlannerStatus.SOLVED:
            text = _plan_text(work / "plan")
            if text is None:
                return PlannerResult(
                    PlannerStatus.ERROR, None, None, wall, tuple(cmd), rc,
                    f"Fast Downward ({driver}) exited {rc} without a plan file: "
                    f"{_diagnostic(stderr, stdout)}",
                )
            try:
                plan, cost = parse_plan(text)
            except PlannerError as exc:
                return PlannerResult(PlannerStatus.ERROR, None, None, wall, tuple(cmd), rc, str(exc))
            return PlannerResult(
                status, plan, cost, wall, tuple(cmd), rc,
                f"plan of {len(plan)} steps, cost {cost:g}" if cost is not None
                else f"plan of {len(plan)} steps",
            )
        if status is PlannerStatus.ERROR or status is PlannerStatus.UNSUPPORTED:
            msg = f"Fast Downward ({driver}) exited {rc}: {_diagnostic(stderr, stdout)}"
        else:
            msg = _EXIT_TEXT.get(rc, f"killed by the CPU time limit (exit code {rc})")
        return PlannerResult(status, None, None, wall, tuple(cmd), rc, msg)
