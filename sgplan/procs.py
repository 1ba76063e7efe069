"""Process control on Linux: limits, parent-death signals, spawning, reaping orphans.

Used inside the planner worker (``sgplan.task.worker``), which is the parent of every translator
and search process sgplan starts, and by the bench's fresh processes (``sgplan.bench.fresh``).
Standard library only: the worker must start fast.
"""

from __future__ import annotations

import ctypes
import errno
import math
import os
import resource
import select
import shutil
import signal
import time
from dataclasses import dataclass
from pathlib import Path

_PR_SET_PDEATHSIG = 1
_PR_SET_CHILD_SUBREAPER = 36


def _prctl(option: int, value: int) -> None:
    """prctl(2), its return checked: OSError where it fails or the C library has none."""
    prctl = getattr(ctypes.CDLL(None, use_errno=True), "prctl", None)
    if prctl is None:
        raise OSError(errno.ENOSYS, "prctl is Linux's")
    if prctl(option, value, 0, 0, 0) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"prctl({option}) failed: {os.strerror(err)}")


def die_with_parent(sig: int) -> None:
    """This process is sent `sig` when its parent dies (even by SIGKILL)."""
    _prctl(_PR_SET_PDEATHSIG, sig)


def limit_address_space(memory_mb: float) -> None:
    """This process (and what it starts) may map at most `memory_mb` MiB (RLIMIT_AS)."""
    limit = int(memory_mb * 2**20)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def become_subreaper() -> None:
    """Orphaned descendants (a planner's child whose parent exited, or that called setsid) are
    re-parented to this process instead of init, so it can find and kill them."""
    _prctl(_PR_SET_CHILD_SUBREAPER, 1)


def _limits(time_limit: float, memory_limit_mb: int) -> dict[int, tuple[int, int]]:
    """CPU seconds (soft: SIGXCPU, hard one second later: SIGKILL) and address space, as FD's
    driver sets them on its components."""
    cpu = max(1, math.ceil(time_limit))
    mem = int(memory_limit_mb) * 1024 * 1024
    return {resource.RLIMIT_CPU: (cpu, cpu + 1), resource.RLIMIT_AS: (mem, mem)}


def spawn(argv: list[str], cwd: Path, stdin: Path | None, name: str, time_limit: float, memory_limit_mb: int) -> int:
    """Start ``argv`` in ``cwd`` with stdin from ``stdin`` (None: /dev/null) and stdout/stderr in
    ``name``.out/.err: the one way the worker starts a planner process.

    posix_spawn does not copy this process as fork does (a few milliseconds per call for a
    Python process). The child leads its own process group, so killing the group kills what it
    started too; it is wrapped in util-linux ``setpriv --pdeathsig KILL`` where that exists, so
    that it dies with us, and gets its limits right after it starts (prlimit).
    """
    wrapper = shutil.which("setpriv")
    full = [wrapper, "--pdeathsig", "KILL", "--", *argv] if wrapper else argv
    create = os.O_WRONLY | os.O_CREAT | os.O_TRUNC
    actions = [(os.POSIX_SPAWN_OPEN, 0, str(stdin) if stdin is not None else os.devnull, os.O_RDONLY, 0),
               (os.POSIX_SPAWN_OPEN, 1, str(cwd / f"{name}.out"), create, 0o644),
               (os.POSIX_SPAWN_OPEN, 2, str(cwd / f"{name}.err"), create, 0o644)]
    here = os.getcwd()
    os.chdir(cwd)  # the worker is single-threaded here: the child inherits this directory
    try:
        pid = os.posix_spawn(full[0], full, os.environ, file_actions=actions, setpgroup=0,
                             setsigdef=(signal.SIGINT, signal.SIGXCPU, signal.SIGALRM))
    finally:
        os.chdir(here)
    for which, value in _limits(time_limit, memory_limit_mb).items():
        try:
            resource.prlimit(pid, which, value)
        except ProcessLookupError:  # already gone: its exit status says why
            pass
    return pid


@dataclass(frozen=True)
class Exit:
    """How a child ended: ``returncode`` as subprocess reports it (negative: killed by that
    signal), its CPU seconds, and whether the wall-clock limit killed it."""

    returncode: int
    cpu: float
    wall_killed: bool


def children() -> list[int]:
    """Pids of this (single-threaded) process's children, orphans re-parented to it included."""
    path = Path(f"/proc/self/task/{os.getpid()}/children")
    try:
        return [int(p) for p in path.read_text().split()]
    except FileNotFoundError:  # kernel without CONFIG_PROC_CHILDREN: scan /proc
        return _children_by_scan()


def _children_by_scan() -> list[int]:
    me = os.getpid()
    return [pid for pid, parent in parent_pids().items() if parent == me]


def parent_pids() -> dict[int, int]:
    """Every live process's parent, read from /proc (a process that ends meanwhile is left out)."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])  # the field after the name
    return parents


def _kill(pid: int, group: bool) -> None:
    try:
        if group:
            os.killpg(pid, signal.SIGKILL)
        else:
            os.kill(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def kill_all_children() -> None:
    """SIGKILL every child and reap it, until none is left (a killed child's own orphans come to
    us as it dies). Children run in their own process groups: the group goes too."""
    for _ in range(100):
        pids = children()
        if not pids:
            return
        for pid in pids:
            _kill(pid, group=True)
            _kill(pid, group=False)
        for pid in pids:
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass


def wait(pid: int, wall_limit: float, watch_fd: int) -> Exit | None:
    """Wait for child ``pid``; SIGKILL its process group at ``wall_limit`` seconds.

    Returns None (after killing the child) when ``watch_fd`` becomes readable first: the client
    went away or cancelled, so the call is abandoned.
    """
    pidfd = os.pidfd_open(pid)
    deadline = time.monotonic() + wall_limit
    killed = False
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0 and not killed:
                _kill(pid, group=True)
                _kill(pid, group=False)
                killed = True
            ready, _, _ = select.select([pidfd, watch_fd], [], [], None if killed else max(left, 0))
            if pidfd in ready:
                break
            if watch_fd in ready:
                _kill(pid, group=True)
                _kill(pid, group=False)
                os.wait4(pid, 0)
                return None
    finally:
        os.close(pidfd)
    _, status, usage = os.wait4(pid, 0)
    return Exit(os.waitstatus_to_exitcode(status), usage.ru_utime + usage.ru_stime, killed)
