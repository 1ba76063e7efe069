"""Nothing sgplan starts outlives it, and planner faults are clear errors.

Real Fast Downward runs (and, where a fault must be provoked, small driver scripts passed as
``--planner``, as a user could): signals to a running ``sgplan solve`` of the direct city task,
planners that fork and exit or call setsid, crashed translators and searches, malformed plan
files, time and memory limits. Processes are found through /proc, directories through a private
TMPDIR.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sgplan.task import PlannerConfig, PlannerStatus, TaskPlanner, iter_skeletons, run_fast_downward

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "pddl"
VISIT = (DATA / "visit-domain.pddl").read_text()


def pddl(name: str) -> str:
    return (DATA / name).read_text()


def children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return found


def descendants(pid: int) -> list[int]:
    out, todo = [], children(pid)
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children(p)
    return out


def running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def wait_until(cond, timeout: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def work_dirs(tmp: Path) -> list[Path]:
    return list(tmp.glob("sgplan-fd-*"))


def parent(pid: int) -> int:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError):
        return 0


def is_worker(pid: int) -> bool:
    """A planner worker (its forked translators run the same command line, under a worker)."""
    return "worker.py" in cmdline(pid) and "worker.py" not in cmdline(parent(pid))


def planner_processes() -> list[int]:
    """This test process's descendants other than workers: searches, drivers."""
    return [p for p in descendants(os.getpid()) if running(p) and not is_worker(p)]


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):  # type: ignore[no-untyped-def]
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))  # workers started from now on put their dirs here
    return tmp


def visit_all(n: int) -> str:
    places = " ".join(f"p{i}" for i in range(n))
    goals = " ".join(f"(visited p{i})" for i in range(n))
    return (f"(define (problem all) (:domain visit) (:objects {places} - place)"
            f" (:init (at p0) (visited p0)) (:goal (and {goals})))")


# --- signals to a running sgplan solve ---------------------------------------------------------


def _start_city_solve(tmp: Path, out: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, TMPDIR=str(tmp))
    return subprocess.Popen(
        [sys.executable, "-m", "sgplan.cli", "solve", "problems/city.problem.json", "--encoding", "direct", "-o", str(out)],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def _translating(proc: subprocess.Popen[str], tmp: Path) -> list[int]:
    """Wait until the solve's translator runs (in the worker, in its directory); return sgplan's
    descendants at that moment."""
    def busy() -> bool:
        return bool(work_dirs(tmp)) and bool(descendants(proc.pid)) or proc.poll() is not None

    wait_until(busy, 120, "the direct city task to reach the translator")
    assert proc.poll() is None, proc.communicate()
    return descendants(proc.pid)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGKILL], ids=lambda s: s.name)
def test_a_signal_to_sgplan_solve_leaves_no_planner_process_and_no_directory(tmp_path, sig):
    tmp, out = tmp_path / "tmp", tmp_path / "plan.json"
    tmp.mkdir()
    proc = _start_city_solve(tmp, out)
    try:
        started = _translating(proc, tmp)
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    wait_until(lambda: not any(running(p) for p in started), 10, f"{started} to end")
    wait_until(lambda: not work_dirs(tmp), 10, "the sgplan-fd directory to go")
    assert not out.exists()
    if sig is signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 128 + sig
        assert err.splitlines() == [f"sgplan: error: stopped by {sig.name}"]


# --- planners that leave processes behind ------------------------------------------------------


def _driver(tmp_path: Path, body: str) -> Path:
    script = tmp_path / "fake-driver.py"
    script.write_text("import os, sys, time\nargs = sys.argv\nplan_file = args[args.index('--plan-file') + 1]\n" + body)
    return script


@pytest.mark.parametrize("setsid", [False, True], ids=["fork", "fork+setsid"])
def test_a_child_of_a_planner_that_exits_is_killed(tmp_path, setsid):
    pid_file = tmp_path / "child.pid"
    driver = _driver(tmp_path, (
        "pid = os.fork()\n"
        "if pid == 0:\n"
        f"    {'os.setsid()' if setsid else 'pass'}\n"
        "    time.sleep(600)\n"
        "    os._exit(0)\n"
        f"open({str(pid_file)!r}, 'w').write(str(pid))\n"
        "open(plan_file, 'w').write('(move-relaxed a b)\\n(move-relaxed b c)\\n; cost = 2 (unit cost)\\n')\n"
    ))
    r = run_fast_downward(VISIT, pddl("visit-two.pddl"), PlannerConfig(driver=driver))
    assert r.status is PlannerStatus.SOLVED, r.message
    child = int(pid_file.read_text())
    wait_until(lambda: not running(child), 5, f"the planner's child {child} to be killed")


def test_a_setsid_child_of_a_hung_planner_dies_at_the_time_limit(tmp_path, monkeypatch):
    from sgplan.task import fd

    monkeypatch.setattr(fd, "BACKSTOP_GRACE_S", 0.5)
    pid_file = tmp_path / "child.pid"
    driver = _driver(tmp_path, (
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    os.setsid()\n"
        "    time.sleep(600)\n"
        f"open({str(pid_file)!r}, 'w').write(str(pid))\n"
        "time.sleep(600)\n"
    ))
    start = time.monotonic()
    r = run_fast_downward(VISIT, pddl("visit-two.pddl"), PlannerConfig(driver=driver, time_limit=1))
    assert r.status is PlannerStatus.TIMEOUT and time.monotonic() - start < 10
    child = int(pid_file.read_text())
    wait_until(lambda: not running(child), 5, f"the setsid child {child} to be killed")


# --- limits ------------------------------------------------------------------------------------


def test_time_limit_gives_timeout_and_leaves_nothing(private_tmp):
    from sgplan.task.fd import BACKSTOP_GRACE_S

    with TaskPlanner() as planner:
        planner.warm()
        start = time.monotonic()
        r = run_fast_downward(pddl("counter-domain.pddl"), pddl("counter-40.pddl"), PlannerConfig(time_limit=1), planner)
        assert r.status is PlannerStatus.TIMEOUT, r.message
        assert time.monotonic() - start < 1 + BACKSTOP_GRACE_S + 1
        assert planner_processes() == []  # the worker is idle, its search is gone
        assert work_dirs(private_tmp) == []


def test_translator_memory_limit_gives_out_of_memory_and_leaves_nothing(private_tmp):
    # 300 places: about 90,000 ground moves, well over 100 MB in the translator.
    with TaskPlanner() as planner:
        r = run_fast_downward(VISIT, visit_all(300), PlannerConfig(memory_limit_mb=100), planner)
        assert r.status is PlannerStatus.OUT_OF_MEMORY and r.returncode == 20, r.message
        assert planner_processes() == []
        assert work_dirs(private_tmp) == []


@pytest.mark.slow
def test_search_memory_limit_gives_out_of_memory(private_tmp):
    r = run_fast_downward(VISIT, visit_all(19), PlannerConfig(search="astar(blind())", memory_limit_mb=60, time_limit=120))
    assert r.status is PlannerStatus.OUT_OF_MEMORY and r.returncode == 22, r.message
    assert work_dirs(private_tmp) == []


def test_every_skeleton_call_gets_only_what_is_left_of_the_budget():
    start = time.monotonic()
    results = list(iter_skeletons(pddl("counter-domain.pddl"), pddl("counter-40.pddl"), PlannerConfig(time_limit=30),
                                  budget=lambda: 1.0))
    assert [r.status for r in results] == [PlannerStatus.TIMEOUT]
    assert time.monotonic() - start < 10  # 1 s of wall clock, not 30 s of CPU (plus the worker's start)
    none_left = list(iter_skeletons(VISIT, pddl("visit-two.pddl"), budget=lambda: 0.0))
    assert [r.status for r in none_left] == [PlannerStatus.TIMEOUT] and none_left[0].commands == ()


# --- crashes and malformed output --------------------------------------------------------------


def _kill_first(pred, sig: signal.Signals) -> int:  # type: ignore[no-untyped-def]
    found: list[int] = []

    def look() -> bool:
        found[:] = [p for p in planner_processes() if pred(p)]
        return bool(found)

    wait_until(look, 60, "the planner process")
    os.kill(found[0], sig)
    return found[0]


def _in_thread(fn):  # type: ignore[no-untyped-def]
    box: list[object] = []
    t = threading.Thread(target=lambda: box.append(fn()))
    t.start()
    return t, box


def test_a_crashed_translator_is_an_error_naming_the_signal(private_tmp):
    # The translator runs inside the worker: the worker itself dies, and the call says so.
    with TaskPlanner() as planner:
        t, box = _in_thread(lambda: run_fast_downward(VISIT, visit_all(300), PlannerConfig(), planner))
        wait_until(lambda: bool(work_dirs(private_tmp)), 60, "the call to start")
        (worker,) = [p for p in descendants(os.getpid()) if is_worker(p)]
        os.kill(worker, signal.SIGSEGV)
        t.join(60)
        (r,) = box
        assert r.status is PlannerStatus.ERROR  # type: ignore[attr-defined]
        assert "translator crashed" in r.message and "SIGSEGV" in r.message  # type: ignore[attr-defined]
        assert work_dirs(private_tmp) == []
        again = run_fast_downward(VISIT, pddl("visit-two.pddl"), PlannerConfig(), planner)  # a fresh worker
        assert again.status is PlannerStatus.SOLVED


def test_a_crashed_search_is_an_error_naming_the_signal(private_tmp):
    with TaskPlanner() as planner:
        t, box = _in_thread(lambda: run_fast_downward(pddl("counter-domain.pddl"), pddl("counter-40.pddl"), PlannerConfig(), planner))
        _kill_first(lambda p: "downward" in cmdline(p), signal.SIGSEGV)
        t.join(60)
        (r,) = box
        assert r.status is PlannerStatus.ERROR  # type: ignore[attr-defined]
        assert "search crashed (killed by SIGSEGV)" in r.message  # type: ignore[attr-defined]


def _solve_with(driver: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sgplan.cli", "solve", "problems/alley.problem.json", "--planner", str(driver)],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )


def test_a_crashing_planner_is_exit_3_with_one_line(tmp_path):
    r = _solve_with(_driver(tmp_path, "import signal\nos.kill(os.getpid(), signal.SIGSEGV)\n"))
    assert r.returncode == 3, r.stderr
    assert len(r.stderr.splitlines()) == 1 and r.stderr.startswith("sgplan: error: ")
    assert "SIGSEGV" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "plan, why",
    [
        (b"(moverelaxed q0 q-nowhere p-p36)\n", "no object"),
        (b"(inspect)\n", "arguments"),
        (b"(moverelaxed q0 \xff\xfe p-p36)\n", "not UTF-8"),
        (b"(moverelaxed q0 q-p36)\n", "arguments"),
        (b"(moverelaxed q0 p-p36 p-p36)\n", "cannot be"),
        (b"(teleport q0)\n", "no action schema"),
        (b"(moverelaxed q0 q-p36 p-p36)\n; cost = 1e999999 (general cost)\n", "cost"),
        (b"(moverelaxed q0 q-p36 p-p36)\n; cost = 1.2.3 (general cost)\n", "cost"),
    ],
    ids=["unknown-pose", "no-args", "undecodable", "missing-arg", "wrong-type", "unknown-action", "infinite-cost",
         "unreadable-cost"],
)
def test_malformed_planner_output_is_exit_3_with_one_line(tmp_path, plan, why):
    r = _solve_with(_driver(tmp_path, f"open(plan_file, 'wb').write({plan!r})\n"))
    assert r.returncode == 3, r.stderr
    assert len(r.stderr.splitlines()) == 1 and r.stderr.startswith("sgplan: error: "), r.stderr
    assert why in r.stderr


def test_an_incomplete_search_is_not_reported_as_a_proof(tmp_path):
    driver = _driver(tmp_path, "sys.exit(12)\n")
    r = run_fast_downward(VISIT, pddl("visit-two.pddl"), PlannerConfig(driver=driver))
    assert r.status is PlannerStatus.INCOMPLETE and r.returncode == 12
    out = tmp_path / "plan.json"
    solved = subprocess.run(
        [sys.executable, "-m", "sgplan.cli", "solve", "problems/alley.problem.json", "--planner", str(driver),
         "--objects", "all", "-o", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert solved.returncode == 5, solved.stderr
    import json

    message = json.loads(out.read_text())["message"]
    assert "gave up" in message and "proved" not in message


# --- the translator keeps no state between calls -----------------------------------------------


def test_in_process_translation_matches_a_fresh_translator_after_other_tasks(tmp_path):
    from sgplan.task.translate import translate

    tasks = {"or": (VISIT, pddl("visit-or.pddl")), "inspect": (pddl("inspect-domain.pddl"), pddl("inspect-line.pddl"))}
    read_end, write_end = os.pipe()  # the watchdog's client pipe, held open for the test

    def here(name: str, run: int) -> str:
        work = tmp_path / f"{name}-{run}"
        work.mkdir()
        (work / "domain.pddl").write_text(tasks[name][0])
        (work / "problem.pddl").write_text(tasks[name][1])
        assert translate(work, 30, 60, 2000, read_end).returncode == 0
        return (work / "output.sas").read_text()

    def fresh(name: str) -> str:
        work = tmp_path / f"{name}-fresh"
        work.mkdir()
        (work / "domain.pddl").write_text(tasks[name][0])
        (work / "problem.pddl").write_text(tasks[name][1])
        subprocess.run([sys.executable, "-m", "fast_downward.translate", "domain.pddl", "problem.pddl", "--sas-file", "output.sas"],
                       cwd=work, check=True, capture_output=True)
        return (work / "output.sas").read_text()

    try:
        first = here("or", 0)
        here("inspect", 0)
        assert here("or", 1) == first == fresh("or")
        assert here("inspect", 1) == fresh("inspect")
    finally:
        os.close(read_end)
        os.close(write_end)


_ABANDONED = """
import os, sys, threading
from pathlib import Path
from sgplan.task.translate import translate
work = Path(sys.argv[1])

def make_files():  # as the translator does while it runs (its logs, then output.sas), but more
    for i in range(5000):
        try:
            (work / f"made-{i}").touch()
        except OSError:
            return

sys.setswitchinterval(1e-6)  # interleave the threads finely, so that the race shows
read_end, write_end = os.pipe()
os.close(write_end)  # the client is gone before the translation starts
threading.Thread(target=make_files, daemon=True).start()
while not (work / "made-100").exists():
    pass
translate(work, 30, 60, 2000, read_end)
sys.exit(3)  # not reached: the watchdog ends the process
"""


def test_a_translation_whose_client_is_gone_leaves_no_directory(tmp_path):
    # The watchdog removes the call's directory while files are still being made in it; a file
    # made between rmtree's listing and its rmdir kept the directory (2 runs in 100 did so).
    for run in range(4):
        work = tmp_path / f"call-{run}"
        work.mkdir()
        (work / "domain.pddl").write_text(VISIT)
        (work / "problem.pddl").write_text(visit_all(40))
        done = subprocess.run([sys.executable, "-c", _ABANDONED, str(work)], cwd=ROOT, capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 0, done.stderr
        assert not work.exists(), len(list(work.iterdir()))


def test_the_watchdog_removes_a_directory_that_gained_a_file_during_removal(tmp_path, monkeypatch):
    # The race above, made certain: the translator makes its file just after rmtree's listing.
    import shutil

    from sgplan.task import translate

    work, real_rmtree, passes = tmp_path / "call", shutil.rmtree, []
    work.mkdir()
    (work / "domain.pddl").write_text(VISIT)

    def rmtree_as_raced(path, ignore_errors=False):  # type: ignore[no-untyped-def]
        passes.append(path)
        real_rmtree(path, ignore_errors=ignore_errors)
        if len(passes) == 1:
            work.mkdir()
            (work / "output.sas").write_text("made while the first pass ran")

    monkeypatch.setattr(translate.shutil, "rmtree", rmtree_as_raced)
    translate._remove(work)
    assert not work.exists() and len(passes) == 2
