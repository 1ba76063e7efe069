"""SAS task text and plan forbidding on it: real translator output, real ``downward`` searches.

Plans found on an edited SAS task are checked on the ORIGINAL PDDL task with unified_planning's
validator, and their action sets against the forbidden ones by set inclusion, independently of
the encoding; the same forbidden sets compiled into PDDL (``forbid_plans``) must agree on whether
a plan is left.
"""

from __future__ import annotations

import itertools
import logging
import shlex
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from task_helpers import mv, pddl, validate, work_dir

from sgplan.compile import compile_problem
from sgplan.errors import PlannerError
from sgplan.problem import load_problem
from sgplan.task import (
    GroundAction,
    PlannerConfig,
    PlannerStatus,
    TaskPlanner,
    iter_skeletons,
    parse_plan,
    run_fast_downward,
)
from sgplan.task.fd import run_search
from sgplan.task.sas import leave_out, parse_sas, write_sas
from sgplan.task.sascmd import leave_out_argv, main, parse_steps
from sgplan.task.skeletons import forbid_plans

ROOT = Path(__file__).resolve().parents[1]

WAYS_DOMAIN = """(define (domain ways)
  (:requirements :strips :typing :disjunctive-preconditions)
  (:types city)
  (:predicates (at ?c - city) (road ?a ?b - city) (rail ?a ?b - city))
  (:action go :parameters (?a ?b - city)
    :precondition (and (at ?a) (or (road ?a ?b) (rail ?a ?b)))
    :effect (and (not (at ?a)) (at ?b))))
"""
# Two ways from a to b: the translator splits the disjunction into two operators "go a b".
WAYS_PROBLEM = """(define (problem ways-abc) (:domain ways)
  (:objects a b c - city)
  (:init (at a) (road a b) (rail a b) (road a c) (road c b))
  (:goal (at b)))
"""


def counter(n: int) -> str:
    """An n-bit counter problem: translated in a fraction of a second, 2^n - 1 steps to solve."""
    bits = " ".join(f"b{i}" for i in range(n))
    below = " ".join(f"(below b{i} b{j})" for j in range(n) for i in range(j))
    goal = " ".join(f"(one b{i})" for i in range(n))
    return f"(define (problem counter-{n}) (:domain counter) (:objects {bits} - bit) (:init {below}) (:goal (and {goal})))"


def go(a: str, b: str) -> GroundAction:
    return GroundAction("go", (a, b))


@pytest.fixture(scope="module")
def planner():
    with TaskPlanner() as pool:
        yield pool


def translated(planner: TaskPlanner, domain: str, problem: str) -> str:
    """FD's translation of the task (the search after it stops at once: cost bound 0)."""
    r = run_fast_downward(domain, problem, PlannerConfig(search="astar(blind(),bound=0)"), planner, keep_sas=True)
    assert r.sas is not None, r.message
    return r.sas


def _shipped_tasks() -> list[tuple[str, str]]:
    tasks = []
    for name, encoding in (("office", "relaxed"), ("alley", "direct"), ("office", "direct")):
        task = compile_problem(load_problem(ROOT / "problems" / f"{name}.problem.json"), encoding, objects="goal")
        tasks.append((task.domain_pddl, task.problem_pddl))
    return tasks


# --- parser and writer --------------------------------------------------------------------------


def test_parse_then_write_gives_the_translator_s_text_back(planner):
    tasks = [(pddl(d), pddl(p)) for d, p in (("visit-domain.pddl", "visit-or.pddl"), ("inspect-domain.pddl", "inspect-line.pddl"),
                                             ("carry-domain.pddl", "carry-two.pddl"))]
    tasks.append((pddl("counter-domain.pddl"), counter(20)))
    tasks += [(WAYS_DOMAIN, WAYS_PROBLEM), *_shipped_tasks()]
    seen = {"axioms": 0, "mutexes": 0, "conditional effects": 0, "metric": 0}
    for domain, problem in tasks:
        text = translated(planner, domain, problem)
        task = parse_sas(text)
        assert write_sas(task) == text
        seen["axioms"] += len(task.axioms)
        seen["mutexes"] += len(task.mutexes)
        seen["conditional effects"] += sum(bool(e.conditions) for op in task.operators for e in op.effects)
        seen["metric"] += task.metric
    # The round trip covered every part of the format the tasks use.
    assert all(seen.values()), seen


@pytest.mark.parametrize("cut", ["truncated", "word", "count"])
def test_a_malformed_sas_task_is_a_planner_error(planner, cut):
    text = translated(planner, pddl("visit-domain.pddl"), pddl("visit-two.pddl"))
    bad = {"truncated": text[: len(text) // 2], "word": text.replace("begin_goal", "begin_goals"),
           "count": text.replace("end_variable\n", "end_variable\nx\n", 1)}[cut]
    with pytest.raises(PlannerError, match="SAS task"):
        parse_sas(bad)


# --- the encoding -------------------------------------------------------------------------------


def leaves_out_one_of_each(plan, sets) -> bool:
    return all(not set(s) <= set(plan) for s in sets)


def search(planner, sas: str, sets, config=PlannerConfig()):
    """The stripped plan (or None) and the result of searching ``sas`` with ``sets`` left out."""
    left = leave_out(parse_sas(sas), sets)
    r = run_search(write_sas(left.task), leave_out_argv(sets), config, planner)
    return (left.strip(r.plan) if r.plan is not None else None), r


def test_every_operator_of_a_split_action_is_left_out(planner):
    sas = translated(planner, WAYS_DOMAIN, WAYS_PROBLEM)
    assert [op.name for op in parse_sas(sas).operators].count("go a b") == 2
    plan, _ = search(planner, sas, [(go("a", "b"),)])
    assert plan == (go("a", "c"), go("c", "b"))
    plan, r = search(planner, sas, [(go("a", "b"),), (go("a", "c"), go("c", "b"))])
    assert plan is None and r.status is PlannerStatus.UNSOLVABLE
    # Leaving out either action of the second skeleton is enough.
    plan, _ = search(planner, sas, [(go("a", "c"), go("c", "b"))])
    assert plan == (go("a", "b"),)


def test_an_action_the_translator_pruned_is_left_out_for_free(planner):
    sas = translated(planner, pddl("visit-domain.pddl"), pddl("visit-two.pddl"))
    loop = mv("b", "b")  # statically impossible: (not (= ?from ?to))
    assert "move-relaxed b b" not in {op.name for op in parse_sas(sas).operators}
    plan, r = search(planner, sas, [(loop, mv("a", "b"), mv("b", "c")), (loop,)])
    assert r.status is PlannerStatus.SOLVED and validate(pddl("visit-domain.pddl"), pddl("visit-two.pddl"), plan) == "VALID"


def test_an_empty_earlier_skeleton_leaves_nothing(planner):
    sas = translated(planner, pddl("visit-domain.pddl"), pddl("visit-done.pddl"))
    plan, r = search(planner, sas, [()])
    assert plan is None and r.status is PlannerStatus.UNSOLVABLE


def test_leaving_out_an_action_every_plan_needs_is_proved_unsolvable(planner):
    # The counter's only plan sets every bit: leaving out one increment leaves no plan.
    sas = translated(planner, pddl("counter-domain.pddl"), counter(20))
    plan, r = search(planner, sas, [(GroundAction("increment", ("b0",)),)])
    assert plan is None and r.status is PlannerStatus.UNSOLVABLE


def test_helper_steps_and_their_cost_are_stripped(planner):
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=3, planner=planner, distinct="actions"))
    for r in results:
        assert all(not a.name.startswith("sgplan-") for a in r.plan)
        assert r.cost == len(r.plan)  # unit cost: the helpers' 1 each is taken off
        assert r.message == f"plan of {len(r.plan)} steps, cost {len(r.plan)}"
    # With action costs the helpers cost nothing: the cost is the plan's own.
    dom, prob = pddl("carry-domain.pddl"), pddl("carry-two.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=3, planner=planner, distinct="actions"))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 3
    for i, r in enumerate(results):
        assert r.cost == sum(2 if a.name == "move" else 1 for a in r.plan)
        assert validate(dom, prob, r.plan) == "VALID"
        assert leaves_out_one_of_each(r.plan, [e.plan for e in results[:i]])


places = st.integers(min_value=3, max_value=5)


@st.composite
def visit_tasks(draw):
    """A relaxed visit task (n places, 1-3 goals) and 1-3 forbidden action sets of valid moves."""
    n = draw(places)
    names = [f"p{i}" for i in range(n)]
    goals = draw(st.lists(st.sampled_from(names[1:]), min_size=1, max_size=3, unique=True))
    moves = [mv(a, b) for a in names for b in names if a != b]
    sets = draw(st.lists(st.lists(st.sampled_from(moves), min_size=0, max_size=4, unique=True), min_size=1, max_size=3))
    problem = (f"(define (problem v) (:domain visit) (:objects {' '.join(names)} - place)\n"
               f"  (:init (at p0) (visited p0)) (:goal (and {' '.join(f'(visited {g})' for g in goals)})))\n")
    return problem, [tuple(s) for s in sets], names, goals


def plan_left(names, goals, sets) -> bool:
    """Brute force: some choice of one action per set, all left out, still lets the robot visit
    every goal (breadth first over (place, visited) states of the relaxed visit domain)."""
    for banned in itertools.product(*sets):
        start = ("p0", frozenset({"p0"}))
        seen, todo = {start}, [start]
        while todo:
            at, visited = todo.pop()
            if set(goals) <= visited:
                return True
            for to in names:
                state = (to, visited | {to})
                if to != at and mv(at, to) not in banned and state not in seen:
                    seen.add(state)
                    todo.append(state)
    return False


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(visit_tasks())
@example(case=("(define (problem v) (:domain visit) (:objects p0 p1 p2 - place)\n"
               "  (:init (at p0) (visited p0)) (:goal (and (visited p1))))\n",
               [(mv("p0", "p1"),), (mv("p0", "p2"),)], ["p0", "p1", "p2"], ["p1"]))  # every first move used up
def test_sas_and_pddl_forbidding_agree(planner, case):
    problem, sets, names, goals = case
    dom = pddl("visit-domain.pddl")
    plan, r = search(planner, translated(planner, dom, problem), sets)
    fdom, fprob = forbid_plans(dom, problem, sets, distinct="actions")
    by_pddl = run_fast_downward(fdom, fprob, planner=planner)
    assert r.status is by_pddl.status, (r.message, by_pddl.message)
    for p in (plan, by_pddl.plan):
        if p is not None:
            assert validate(dom, problem, p) == "VALID"
            assert leaves_out_one_of_each(p, sets)
    assert (r.status is PlannerStatus.SOLVED) == plan_left(names, goals, sets)


@st.composite
def once_tasks(draw):
    """A task of the "once" domain (finitely many plans: no place is entered twice), 3-5 places."""
    names = [f"p{i}" for i in range(draw(places))]
    goals = draw(st.lists(st.sampled_from(names[1:]), min_size=1, max_size=2, unique=True))
    return (f"(define (problem o) (:domain once) (:objects {' '.join(names)} - place)\n"
            f"  (:init (at p0) (visited p0)) (:goal (and {' '.join(f'(visited {g})' for g in goals)})))\n")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(once_tasks())
def test_skeletons_enumerated_on_sas_are_valid_and_the_pddl_compilation_agrees_on_what_is_left(planner, problem):
    dom = pddl("once-domain.pddl")
    results = list(iter_skeletons(dom, problem, max_skeletons=6, planner=planner, distinct="actions"))
    plans = [r.plan for r in results if r.status is PlannerStatus.SOLVED]
    assert plans and all(r.status is PlannerStatus.SOLVED for r in results[:-1])
    for i, plan in enumerate(plans):
        assert validate(dom, problem, plan) == "VALID"
        assert leaves_out_one_of_each(plan, plans[:i])
    # With every skeleton found forbidden, both encodings agree whether another one exists.
    fdom, fprob = forbid_plans(dom, problem, plans, distinct="actions")
    by_pddl = run_fast_downward(fdom, fprob, planner=planner)
    _, on_sas = search(planner, translated(planner, dom, problem), plans)
    assert on_sas.status is by_pddl.status
    if results[-1].status is not PlannerStatus.SOLVED:
        assert results[-1].status is by_pddl.status is PlannerStatus.UNSOLVABLE


def test_k_skeletons_on_sas_are_distinct_valid_and_leave_out_the_earlier_ones(planner):
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    for name, encoding in (("office", "relaxed"), ("alley", "direct")):
        task = compile_problem(load_problem(ROOT / "problems" / f"{name}.problem.json"), encoding, objects="goal")
        results = list(iter_skeletons(task.domain_pddl, task.problem_pddl, max_skeletons=5, planner=planner, distinct="actions"))
        plans = [r.plan for r in results if r.status is PlannerStatus.SOLVED]
        assert len(plans) == 5, [r.message for r in results]
        for i, plan in enumerate(plans):
            assert validate(task.domain_pddl, task.problem_pddl, plan) == "VALID"
            assert leaves_out_one_of_each(plan, plans[:i])
    # The first plan is the same as without forbidding; exhausting gives the same verdict.
    on_sas = list(iter_skeletons(dom, prob, max_skeletons=3, planner=planner, distinct="actions"))
    on_pddl = list(iter_skeletons(dom, prob, max_skeletons=3, planner=planner, distinct="actions", on_sas=False))
    assert [r.status for r in on_sas] == [r.status for r in on_pddl] == [PlannerStatus.SOLVED, PlannerStatus.UNSOLVABLE]


def test_later_calls_do_not_translate_again(planner, caplog):
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    with caplog.at_level(logging.INFO, logger="sgplan.task.fd"):
        results = list(iter_skeletons(dom, prob, max_skeletons=3, planner=planner, distinct="actions"))
    assert results[0].time_translate > 0
    assert all(r.time_translate == 0 for r in results[1:])
    assert all("forbidden.sas" in r.commands[0] for r in results[1:])


# --- the runner on SAS tasks --------------------------------------------------------------------


def test_a_sas_call_s_command_line_re_runs_by_hand(planner, caplog, tmp_path):
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    with caplog.at_level(logging.INFO, logger="sgplan.task.fd"):
        results = list(iter_skeletons(dom, prob, max_skeletons=2, planner=planner, distinct="actions"))
    line = results[1].commands[0]
    assert [rec.getMessage().split(": ", 1)[1] for rec in caplog.records][1] == line
    assert "--leave-out" in shlex.split(line)
    (tmp_path / "domain.pddl").write_text(dom)
    (tmp_path / "problem.pddl").write_text(prob)
    rerun = line.replace(f"cd {shlex.quote(str(work_dir(results[1])))}", f"cd {shlex.quote(str(tmp_path))}")
    subprocess.run(["bash", "-c", rerun], check=True, capture_output=True)
    steps = parse_plan((tmp_path / "plan").read_text())[0]
    left = leave_out(parse_sas((tmp_path / "output.sas").read_text()), [results[0].plan])
    assert left.strip(steps) == results[1].plan
    assert not work_dir(results[1]).exists()


def test_a_sas_search_out_of_time_is_a_timeout_and_leaves_no_process(planner):
    sas = translated(planner, pddl("counter-domain.pddl"), counter(20))
    _, r = search(planner, sas, [], PlannerConfig(search="astar(blind())", time_limit=1))
    assert r.status is PlannerStatus.TIMEOUT, r.message
    assert "search ran out of time" in r.message
    assert not work_dir(r).exists()
    assert _worker_children(planner) == []


@pytest.mark.slow
def test_a_sas_search_out_of_memory_is_reported(planner):
    sas = translated(planner, pddl("counter-domain.pddl"), counter(24))
    _, r = search(planner, sas, [], PlannerConfig(search="astar(blind())", time_limit=60, memory_limit_mb=30))
    assert r.status is PlannerStatus.OUT_OF_MEMORY, r.message
    assert _worker_children(planner) == []


def _worker_children(planner: TaskPlanner) -> list[str]:
    pids = []
    for conn in planner._idle:
        path = Path(f"/proc/{conn.proc.pid}/task/{conn.proc.pid}/children")
        pids += path.read_text().split() if path.exists() else []
    return pids


def test_a_crashed_search_on_a_sas_task_is_an_error_with_one_line(planner):
    r = run_search("begin_version\n3\nend_version\n", [], PlannerConfig(), planner)
    assert r.status is PlannerStatus.ERROR
    assert "\n" not in r.message and "search" in r.message


def test_a_driver_cannot_search_a_sas_task(planner):
    r = run_search("", [], PlannerConfig(driver=Path("/x/fast-downward.py")), planner)
    assert r.status is PlannerStatus.ERROR and "driver" in r.message


# --- the command-line step ----------------------------------------------------------------------


def test_the_command_line_step_writes_the_edited_task(planner, tmp_path, capsys):
    sas = translated(planner, WAYS_DOMAIN, WAYS_PROBLEM)
    (tmp_path / "in.sas").write_text(sas)
    sets = [(go("a", "b"),)]
    assert main([str(tmp_path / "in.sas"), *leave_out_argv(sets), "--sas-file", str(tmp_path / "out.sas")]) == 0
    assert (tmp_path / "out.sas").read_text() == write_sas(leave_out(parse_sas(sas), sets).task)
    assert parse_steps("(GO a b)  (go b c)") == (go("a", "b"), go("b", "c"))
    assert main([str(tmp_path / "in.sas"), "--leave-out", "go a b", "--sas-file", str(tmp_path / "x.sas")]) == 2
    assert capsys.readouterr().err.startswith("sgplan: error: --leave-out")
    assert not (tmp_path / "x.sas").exists()
