"""The one fresh-process measurement of sgplan's benchmarks.

`run_fresh(target, kwargs, limits)` calls `target(**kwargs)` in a new Python interpreter with its
own time and memory limits and returns what it returned together with the wall time and the
peak resident memory of that process and its children (Fast Downward runs as a child). A fresh
process is the only fair way to measure a peak (ru_maxrss never goes down) and keeps a crash,
a hang or a leak in one measurement from touching the next.

The child is started with `subprocess` (not `multiprocessing`) so that it also works from a
daemonic worker process such as a Dask worker; it runs in a session of its own so that a
time-out kills it together with every planner it started, and it dies with its parent.

    python -m sgplan.bench.fresh IN OUT      # the child side; IN and OUT are pickle files
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import pickle
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sgplan.procs import die_with_parent, limit_address_space

GRACE_S = 30.0  # start-up, imports and clean-up on top of a trial's own time limit
OK, TIMEOUT, MEMOUT, CRASH, ERROR = "ok", "timeout", "memout", "crash", "error"


@dataclass(frozen=True)
class Limits:
    time_s: float = 120.0  # wall time after which the process (group) is killed
    memory_mb: float | None = 4096.0  # address-space limit of the process and its children
    grace_s: float = GRACE_S  # the process is killed at time_s + grace_s


@dataclass(frozen=True)
class Measured:
    """One fresh-process call: `status` is ok, timeout, memout, crash (killed by a signal or a
    non-zero exit without a result) or error (the target raised; `error` says what)."""

    status: str
    value: Any
    wall_s: float
    peak_mb: float
    exit_code: int | None
    error: str = ""


def target_name(fn: Callable[..., Any] | str) -> str:
    """`module:function`, or `path/to/script.py:function` for a function of a script run as main."""
    if isinstance(fn, str):
        return fn
    module = fn.__module__
    if module == "__main__":
        module = str(Path(sys.modules["__main__"].__file__ or "").resolve())
    return f"{module}:{fn.__qualname__}"


def run_fresh(fn: Callable[..., Any] | str, kwargs: Mapping[str, Any] | None = None, limits: Limits = Limits()) -> Measured:
    """Call `fn(**kwargs)` in a fresh interpreter under `limits`; never raises for the call's own
    failures (they are the Measured status). `fn` must be importable (a module-level function)."""
    with tempfile.TemporaryDirectory(prefix="sgplan-fresh-") as tmp:
        inp, out = Path(tmp) / "in.pickle", Path(tmp) / "out.pickle"
        # kwargs are pickled apart: the child unpickles them once it has the caller's import path
        inp.write_bytes(pickle.dumps((target_name(fn), pickle.dumps(dict(kwargs or {})), limits.memory_mb, list(sys.path))))
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "sgplan.bench.fresh", str(inp), str(out), str(os.getpid())],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)
        try:
            _, err = proc.communicate(timeout=limits.time_s + limits.grace_s)
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            return Measured(TIMEOUT, None, time.perf_counter() - t0, float("nan"), None, f"killed after {limits.time_s + limits.grace_s:g} s")
        except BaseException:
            _kill_group(proc)  # an interrupted bench leaves no planner behind
            raise
        wall = time.perf_counter() - t0
        return _collect(out, proc.returncode, wall, err.decode("utf-8", "replace"))


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def _collect(out: Path, code: int, wall: float, stderr: str) -> Measured:
    if not out.is_file():
        last = stderr.strip().splitlines()[-1:] or [f"exit code {code}"]
        status = MEMOUT if "MemoryError" in stderr else CRASH
        return Measured(status, None, wall, float("nan"), code, last[0][:300])
    status, value, peak, error = pickle.loads(out.read_bytes())
    return Measured(status, value, wall, peak, code, error)


# --- the child side ---------------------------------------------------------------------
def _die_with_parent(workdir: Path, parent: int) -> None:
    """Linux: end this process when the bench that started it dies (even by SIGKILL). The signal
    is SIGTERM, not SIGKILL, so that the child first removes the working directory its dead
    parent can no longer remove, then kills its own process group (it leads it)."""

    def orphaned(_signum: int, _frame: object) -> None:
        shutil.rmtree(workdir, ignore_errors=True)
        os.killpg(0, signal.SIGKILL)

    signal.signal(signal.SIGTERM, orphaned)
    try:
        die_with_parent(signal.SIGTERM)
    except OSError:
        pass  # not Linux, or refused: an orphan still ends at its own time limit
    if os.getppid() != parent:  # the bench died before the signal was armed
        orphaned(signal.SIGTERM, None)


def _load(target: str) -> Callable[..., Any]:
    module, _, name = target.rpartition(":")
    if module.endswith(".py"):
        spec = importlib.util.spec_from_file_location("_sgplan_fresh_target", module)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = mod
        spec.loader.exec_module(mod)
    else:
        mod = importlib.import_module(module)
    fn: Any = mod
    for part in name.split("."):
        fn = getattr(fn, part)
    return fn  # type: ignore[no-any-return]


def peak_mb() -> float:
    """Peak resident memory of this process and of its finished children, in MiB.

    Our own peak is VmHWM, which starts afresh at exec; ru_maxrss of RUSAGE_SELF would also
    count the parent's pages at the fork before exec. The children's ru_maxrss is theirs (their
    fork-time share of us is at most our own peak)."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return max(float(line.split()[1]) / 1024.0, children)
    except OSError:
        pass  # no /proc (not Linux)
    return max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, children)


def _child(inp: Path, out: Path, parent: int) -> int:
    _die_with_parent(inp.parent, parent)
    target, kwargs_pickle, memory_mb, path = pickle.loads(inp.read_bytes())
    sys.path[:] = path  # the caller's import path: its own modules (tests, scripts) import here too
    kwargs = pickle.loads(kwargs_pickle)
    if memory_mb:
        limit_address_space(memory_mb)
    try:
        value = _load(target)(**kwargs)
        result = (OK, value, peak_mb(), "")
    except MemoryError:
        result = (MEMOUT, None, peak_mb(), "MemoryError")
    except Exception as e:  # the measured call failed: reported as its status, never lost
        result = (ERROR, None, peak_mb(), f"{e.__class__.__name__}: {str(e).splitlines()[0][:300] if str(e) else ''}")
    tmp = out.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(result))
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    sys.exit(_child(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])))
