"""`sgplan.task.fd` and the planner worker: real Fast Downward calls (solved, unsolvable, limits,
drivers, logging) and plan files; plans validated independently with unified_planning."""

from __future__ import annotations

import logging
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from task_helpers import mv, pddl, validate, work_dir

from sgplan.errors import PlannerError
from sgplan.task import (
    GroundAction,
    PlannerConfig,
    PlannerStatus,
    TaskPlanner,
    locate_driver,
    parse_plan,
    run_fast_downward,
)
from sgplan.task import fd as fd_module

# --- solving ---------------------------------------------------------------------------------


def test_disjunctive_goal_is_solved_and_the_plan_validates():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    r = run_fast_downward(dom, prob)
    assert r.status is PlannerStatus.SOLVED, r.message
    assert r.returncode == 0
    assert r.plan in ((mv("a", "c"),), (mv("a", "d"),))
    assert r.cost == 1.0
    assert validate(dom, prob, r.plan) == "VALID"
    assert not work_dir(r).exists()  # the temp dir is gone


def test_direct_encoding_plan_inspects_and_returns_home():
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    r = run_fast_downward(dom, prob)
    assert r.status is PlannerStatus.SOLVED, r.message
    assert r.plan is not None and len(r.plan) == 7  # the shortest tour home-p3-home plus inspect
    assert GroundAction("inspect", ("o1", "p2")) in r.plan
    assert r.plan[0] == GroundAction("move", ("home", "p1"))
    assert r.plan[-1] == GroundAction("move", ("p1", "home"))
    assert validate(dom, prob, r.plan) == "VALID"


def test_mixed_case_names_come_back_lower_case_and_validate():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-upper.pddl")
    r = run_fast_downward(dom, prob)
    assert r.status is PlannerStatus.SOLVED
    assert r.plan == (mv("p0", "p2"),)
    assert str(r.plan[0]) == "(move-relaxed p0 p2)"
    assert validate(dom, prob, r.plan) == "VALID"


def test_goal_true_initially_gives_the_empty_plan():
    r = run_fast_downward(pddl("visit-domain.pddl"), pddl("visit-done.pddl"))
    assert r.status is PlannerStatus.SOLVED
    assert r.plan == () and r.cost == 0.0


def test_search_string_config_runs_an_optimal_search():
    r = run_fast_downward(
        pddl("visit-domain.pddl"), pddl("visit-two.pddl"), PlannerConfig(search="astar(blind())")
    )
    assert r.status is PlannerStatus.SOLVED
    assert r.plan in ((mv("a", "b"), mv("b", "c")), (mv("a", "c"), mv("c", "b")))
    assert "--search 'astar(blind())'" in r.commands[0]


def test_a_driver_gets_search_after_the_input_files(tmp_path):
    # --search is a component option: it must follow the input files; --alias precedes them.
    r = run_fast_downward(
        pddl("visit-domain.pddl"), pddl("visit-two.pddl"), PlannerConfig(search="astar(blind())", driver=locate_driver())
    )
    assert r.status is PlannerStatus.SOLVED, r.message
    words = shlex.split(r.commands[0])
    assert words.index("--search") > words.index("problem.pddl")
    assert r.plan in ((mv("a", "b"), mv("b", "c")), (mv("a", "c"), mv("c", "b")))


def test_proved_unsolvable():
    r = run_fast_downward(pddl("inspect-domain.pddl"), pddl("inspect-unsolvable.pddl"))
    assert r.status is PlannerStatus.UNSOLVABLE
    assert r.plan is None and r.returncode in (10, 11)


def test_unsupported_feature_is_reported():
    # A disjunctive goal becomes axioms, which LM-cut does not support.
    r = run_fast_downward(
        pddl("visit-domain.pddl"), pddl("visit-or.pddl"), PlannerConfig(search="astar(lmcut())")
    )
    assert r.status is PlannerStatus.UNSUPPORTED
    assert r.returncode == 34 and "unsupported" in r.message.lower()


def test_input_fast_downward_rejects_is_an_error_with_its_reason():
    # FD's parser requires :effect on every action.
    r = run_fast_downward(pddl("noeffect-domain.pddl"), pddl("visit-two.pddl"))
    assert r.status is PlannerStatus.ERROR
    assert r.returncode == 31
    assert "Missing fields" in r.message


@pytest.mark.parametrize("limit", [1, 2])
def test_time_limit_on_a_hard_task(limit):
    # A 40-bit counter needs 2^40 - 1 steps: no configuration finishes. The limit is CPU time;
    # the wall clock stops the call BACKSTOP_GRACE_S later at most (a loaded machine), plus the
    # time to answer.
    with TaskPlanner() as planner:
        planner.warm()
        start = time.monotonic()
        r = run_fast_downward(
            pddl("counter-domain.pddl"), pddl("counter-40.pddl"), PlannerConfig(time_limit=limit), planner
        )
        elapsed = time.monotonic() - start
    assert r.status is PlannerStatus.TIMEOUT, r.message
    assert elapsed < limit + fd_module.BACKSTOP_GRACE_S + 1
    assert not work_dir(r).exists()


def test_backstop_kills_a_hanging_driver_and_its_children(tmp_path, monkeypatch):
    # Stands in for a wedged planner to exercise the wall-clock backstop: the script starts a
    # child that holds the output files open, then hangs. Both must die.
    pid_file = tmp_path / "child.pid"
    hang = tmp_path / "hang.py"
    hang.write_text(
        "import subprocess, sys, time\n"
        "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
        f"open({str(pid_file)!r}, 'w').write(str(child.pid))\n"
        "time.sleep(600)\n"
    )
    monkeypatch.setattr(fd_module, "BACKSTOP_GRACE_S", 0.5)
    start = time.monotonic()
    r = run_fast_downward("x", "y", PlannerConfig(time_limit=1, driver=hang))
    assert time.monotonic() - start < 5
    assert r.status is PlannerStatus.TIMEOUT and r.returncode is None
    assert "killed" in r.message
    child = int(pid_file.read_text())
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{child}/stat").read_text().split(")")[-1].split()[0]
        except FileNotFoundError:
            break
        if state == "Z":  # killed, waiting to be reaped by init
            break
        time.sleep(0.05)
    else:
        pytest.fail(f"child {child} of the hung driver survived the backstop")


def test_missing_driver_is_an_error_naming_the_path(tmp_path):
    missing = tmp_path / "nowhere" / "fast-downward.py"
    r = run_fast_downward(pddl("visit-domain.pddl"), pddl("visit-two.pddl"), PlannerConfig(driver=missing))
    assert r.status is PlannerStatus.ERROR
    assert str(missing) in r.message
    assert r.returncode is None and r.plan is None


def test_broken_driver_is_an_error_naming_the_path(tmp_path):
    broken = tmp_path / "fast-downward.py"
    broken.write_text("this is not the driver (\n")
    r = run_fast_downward(pddl("visit-domain.pddl"), pddl("visit-two.pddl"), PlannerConfig(driver=broken))
    assert r.status is PlannerStatus.ERROR
    assert str(broken) in r.message and "SyntaxError" in r.message
    assert not work_dir(r).exists()


def test_relative_driver_path_works(tmp_path, monkeypatch):
    driver = locate_driver()
    monkeypatch.chdir(driver.parent)
    r = run_fast_downward(
        pddl("visit-domain.pddl"), pddl("visit-two.pddl"), PlannerConfig(driver=Path(driver.name))
    )
    assert r.status is PlannerStatus.SOLVED, r.message


def test_locate_driver_finds_the_installed_planner():
    driver = locate_driver()
    assert driver.name == "fast-downward.py" and driver.is_file()


def test_parallel_calls_never_share_files(tmp_path, monkeypatch):
    # Eight threads share one pool: eight workers, eight private directories, eight right plans.
    monkeypatch.chdir(tmp_path)  # FD's defaults (sas_plan, output.sas) would land here
    dom = pddl("visit-domain.pddl")
    places = [f"p{i}" for i in range(8)]
    problems = [
        f"(define (problem v{i}) (:domain visit) (:objects a {' '.join(places)} - place)"
        f" (:init (at a) (visited a)) (:goal (visited {p})))"
        for i, p in enumerate(places)
    ]
    with TaskPlanner() as planner, ThreadPoolExecutor(max_workers=8) as pool:
        results = list(pool.map(lambda prob: run_fast_downward(dom, prob, planner=planner), problems))
    for p, r in zip(places, results):
        assert r.status is PlannerStatus.SOLVED, r.message
        assert r.plan == (mv("a", p),)
    dirs = {work_dir(r) for r in results}
    assert len(dirs) == 8
    assert not any(d.exists() for d in dirs)
    assert list(tmp_path.iterdir()) == []


def test_planner_output_stays_off_our_stdout(capfd):
    run_fast_downward(pddl("visit-domain.pddl"), pddl("visit-two.pddl"))
    out, err = capfd.readouterr()
    assert out == "" and "Translating" not in err


def test_command_line_is_logged_and_re_runs_by_hand(caplog, tmp_path):
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    with caplog.at_level(logging.INFO, logger="sgplan.task.fd"):
        r = run_fast_downward(dom, prob)
    lines = [rec.getMessage() for rec in caplog.records if rec.name == "sgplan.task.fd"]
    assert len(lines) == 1
    assert "limits 30s CPU, 2000 MB" in lines[0]
    line = lines[0].split(": ", 1)[1]
    assert line == r.commands[0]
    words = shlex.split(line)
    assert words[2:3] == ["&&"] and words[3] == sys.executable
    assert words[4:7] == ["-m", "fast_downward.translate", "domain.pddl"]
    assert words[words.index("--search") + 1].startswith("let(hlm,")  # lama-first, expanded
    # The line is what a user pastes: in a directory with the same two files it gives the same plan.
    (tmp_path / "domain.pddl").write_text(dom)
    (tmp_path / "problem.pddl").write_text(prob)
    rerun = line.replace(f"cd {shlex.quote(str(work_dir(r)))}", f"cd {shlex.quote(str(tmp_path))}")
    subprocess.run(["bash", "-c", rerun], check=True, capture_output=True)
    assert parse_plan((tmp_path / "plan").read_text())[0] == r.plan


@pytest.mark.slow
def test_memory_limit_is_reported():
    r = run_fast_downward(
        pddl("counter-domain.pddl"),
        pddl("counter-40.pddl"),
        PlannerConfig(search="astar(blind())", time_limit=20, memory_limit_mb=40),
    )
    assert r.status is PlannerStatus.OUT_OF_MEMORY


# --- plan files ------------------------------------------------------------------------------


def test_parse_plan_reads_actions_comments_and_cost():
    plan, cost = parse_plan("(Move A B)\n; a comment\n\n(inspect o1 p2)\n(wait)\n; cost = 3 (unit cost)\n")
    assert plan == (GroundAction("move", ("a", "b")), GroundAction("inspect", ("o1", "p2")), GroundAction("wait"))
    assert cost == 3.0


def test_parse_plan_rejects_garbage():
    with pytest.raises(PlannerError):
        parse_plan("move a b\n")


names = st.from_regex(r"[a-z][a-z0-9_-]{0,8}", fullmatch=True)


@given(st.lists(st.tuples(names, st.lists(names, max_size=4)), max_size=6))
def test_printed_actions_parse_back(steps):
    plan = tuple(GroundAction(n, tuple(a)) for n, a in steps)
    text = "".join(f"{a}\n" for a in plan) + f"; cost = {len(plan)} (unit cost)\n"
    assert parse_plan(text) == (plan, float(len(plan)))
