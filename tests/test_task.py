"""The task level: real Fast Downward calls, plan parsing, plan forbidding, skeleton enumeration.

Plans are checked against what the problem allows and validated independently with
unified_planning's PlanValidator (against the ORIGINAL task for enumerated skeletons).
"""

from __future__ import annotations

import logging
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.errors import InputError, PlannerError
from sgplan.task import (
    GroundAction,
    PlannerConfig,
    PlannerResult,
    PlannerStatus,
    TaskPlanner,
    enumerate_skeletons,
    forbid_plans,
    iter_skeletons,
    locate_driver,
    parse_plan,
    run_fast_downward,
)
from sgplan.task import fd as fd_module
from sgplan.task.sexpr import dumps, parse, parse_all, typed_list, untyped_list

DATA = Path(__file__).parent / "data" / "pddl"


def pddl(name: str) -> str:
    return (DATA / name).read_text()


def with_all_costs(up_problem):  # type: ignore[no-untyped-def]
    """The problem with 0 wherever the PDDL leaves a cost function undefined. sgplan's tasks give
    MoveCost only where a move can happen (a direct task: along its Motion facts; a cost for every
    pair of poses would be quadratic in the places); unified_planning's validators refuse any
    undefined numeric fluent, and whether a plan is valid does not depend on its costs."""
    import itertools

    defined = up_problem.explicit_initial_values
    for f in (f for f in up_problem.fluents if f.type.is_int_type() or f.type.is_real_type()):
        domains = [list(up_problem.objects(p.type)) for p in f.signature]
        for args in itertools.product(*domains):
            if f(*args) not in defined:
                up_problem.set_initial_value(f(*args), 0)
    return up_problem


def validate(domain: str, problem: str, plan) -> str:
    """unified_planning's verdict on a plan: 'VALID' or 'INVALID'."""
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import PlanValidator, get_environment

    get_environment().credits_stream = None
    reader = PDDLReader()
    task = with_all_costs(reader.parse_problem_string(domain, problem))
    parsed = reader.parse_plan_string(task, "".join(f"{a}\n" for a in plan))
    with PlanValidator(problem_kind=task.kind) as validator:
        return validator.validate(task, parsed).status.name


def work_dir(result: PlannerResult) -> Path:
    words = shlex.split(result.commands[0])
    assert words[0] == "cd"
    return Path(words[1])


def mv(a: str, b: str) -> GroundAction:
    return GroundAction("move-relaxed", (a, b))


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


# --- s-expressions ---------------------------------------------------------------------------

atoms = st.from_regex(r"[?:a-zA-Z=-][a-zA-Z0-9_?=-]{0,6}", fullmatch=True)
trees = st.recursive(atoms, lambda kids: st.lists(kids, max_size=5).map(tuple), max_leaves=40)


@settings(max_examples=200)
@given(st.lists(trees, min_size=1, max_size=4).map(tuple), st.integers(10, 100))
def test_sexpr_print_parse_round_trip(tree, width):
    assert parse(dumps(tree, width=width)) == tree


def test_sexpr_skips_comments_and_reports_unbalanced():
    assert parse_all("; hi (\n(a (b ; c )\n c))") == [("a", ("b", "c"))]
    with pytest.raises(InputError, match="line 2"):
        parse("(a)\n(b")
    with pytest.raises(InputError, match="unexpected"):
        parse("(a))")


def test_typed_lists_round_trip():
    items = parse("(a b - place c - (either x y) d)")
    pairs = typed_list(items)
    assert pairs == [("a", "place"), ("b", "place"), ("c", ("either", "x", "y")), ("d", None)]
    # Untyped names must not be swallowed by a later type.
    again = typed_list(untyped_list([("d", None), *pairs[:3]]))
    assert sorted(again, key=str) == sorted([("d", None), *pairs[:3]], key=str)


# --- plan forbidding -------------------------------------------------------------------------


def test_forbidding_a_plan_makes_the_planner_find_another():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    first = run_fast_downward(dom, prob).plan
    assert first is not None
    fdom, fprob = forbid_plans(dom, prob, [first])
    second = run_fast_downward(fdom, fprob)
    assert second.status is PlannerStatus.SOLVED and second.plan != first
    # The compiled task parses with unified_planning, which agrees that the forbidden plan is no
    # longer a plan while the new plan is one, of the compiled and of the original task.
    assert validate(fdom, fprob, first) == "INVALID"
    assert validate(fdom, fprob, second.plan) == "VALID"
    assert validate(dom, prob, second.plan) == "VALID"


def test_forbidden_task_passes_a_strict_pddl_parser(tmp_path):
    import pddl as strict

    fdom, fprob = forbid_plans(
        pddl("inspect-domain.pddl"), pddl("inspect-line.pddl"),
        [run_fast_downward(pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")).plan],
    )
    (tmp_path / "d.pddl").write_text(fdom)
    (tmp_path / "p.pddl").write_text(fprob)
    domain = strict.parse_domain(tmp_path / "d.pddl")
    problem = strict.parse_problem(tmp_path / "p.pddl")
    # The plan's objects moved to the domain's constants; home stays a constant, o1 and the
    # places the plan names leave the problem's objects.
    names = {c.name for c in domain.constants}
    assert {"home", "p1", "p2", "p3", "o1"} <= names
    assert {o.name for o in problem.objects} == set()


def test_longer_plan_with_the_forbidden_prefix_counts_as_new():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    pi = (mv("a", "b"), mv("b", "c"))
    fdom, fprob = forbid_plans(dom, prob, [pi])
    assert validate(fdom, fprob, pi) == "INVALID"
    assert validate(fdom, fprob, (*pi, mv("c", "a"))) == "VALID"
    assert validate(fdom, fprob, pi[:1]) == "INVALID"  # not a plan of the original either
    assert validate(fdom, fprob, (mv("a", "c"), mv("c", "b"))) == "VALID"


def test_forbidding_handles_mixed_case_objects():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-upper.pddl")
    fdom, fprob = forbid_plans(dom, prob, [(mv("p0", "p2"),)])
    r = run_fast_downward(fdom, fprob)
    assert r.status is PlannerStatus.SOLVED and r.plan != (mv("p0", "p2"),)
    assert validate(dom, prob, r.plan) == "VALID"


def test_forbidding_adds_an_effect_to_actions_without_one():
    dom, prob = pddl("noeffect-domain.pddl"), pddl("visit-two.pddl")
    fdom, fprob = forbid_plans(dom, prob, [(mv("a", "b"), mv("b", "c"))])
    r = run_fast_downward(fdom, fprob)  # FD rejected the original domain (no :effect)
    assert r.status is PlannerStatus.SOLVED, r.message
    assert r.plan != (mv("a", "b"), mv("b", "c"))


def test_forbidding_the_empty_plan():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-done.pddl")
    fdom, fprob = forbid_plans(dom, prob, [()])
    r = run_fast_downward(fdom, fprob)
    assert r.status is PlannerStatus.SOLVED and r.plan is not None and len(r.plan) >= 1


def test_forbidding_nothing_leaves_the_task_unchanged():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    assert forbid_plans(dom, prob, []) == (dom, prob)


@pytest.mark.parametrize(
    "plan, match",
    [
        ((GroundAction("fly", ("a", "b")),), "no action schema"),
        ((GroundAction("move-relaxed", ("a",)),), "arguments"),
        ((mv("a", "zz"),), "no object"),
    ],
)
def test_forbidding_a_plan_the_task_cannot_have_is_an_input_error(plan, match):
    with pytest.raises(InputError, match=match):
        forbid_plans(pddl("visit-domain.pddl"), pddl("visit-two.pddl"), [plan])


# --- skeleton enumeration --------------------------------------------------------------------


def test_enumerate_k_distinct_skeletons_valid_on_the_original_task():
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    skeletons = enumerate_skeletons(dom, prob, 4)
    assert len(skeletons) == 4 and len(set(skeletons)) == 4
    for plan in skeletons:
        assert validate(dom, prob, plan) == "VALID"


def test_optimal_enumeration_gives_the_cheapest_skeletons_first():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-two.pddl")
    skeletons = enumerate_skeletons(dom, prob, 3, PlannerConfig(search="astar(blind())"))
    assert set(skeletons[:2]) == {(mv("a", "b"), mv("b", "c")), (mv("a", "c"), mv("c", "b"))}
    assert len(skeletons[2]) == 3
    for plan in skeletons:
        assert validate(dom, prob, plan) == "VALID"


def test_iteration_is_lazy_and_ends_when_no_plan_is_left(caplog):
    dom, prob = pddl("once-domain.pddl"), pddl("once-three.pddl")
    with caplog.at_level(logging.INFO, logger="sgplan.task.fd"):
        it = iter_skeletons(dom, prob, max_skeletons=10)
        assert not caplog.records  # nothing runs before the first next()
        first = next(it)
        assert len(caplog.records) == 1
        rest = list(it)
    results = [first, *rest]
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 3 + [PlannerStatus.UNSOLVABLE]
    assert {r.plan for r in results[:3]} == {
        (GroundAction("go", ("a", "c")),),
        (GroundAction("go", ("a", "b")), GroundAction("go", ("b", "c"))),
        (GroundAction("go", ("a", "c")), GroundAction("go", ("c", "b"))),
    }
    assert enumerate_skeletons(dom, prob, 10) == [r.plan for r in results[:3]]


def test_untyped_parameters_cannot_take_the_compilation_s_constants():
    dom, prob = pddl("mark-domain.pddl"), pddl("mark-two.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=10))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 3 + [PlannerStatus.UNSOLVABLE]
    assert {r.plan for r in results[:3]} == {
        (GroundAction("mark", ("a",)),),
        (GroundAction("mark", ("a",)), GroundAction("mark", ("b",))),
        (GroundAction("mark", ("b",)), GroundAction("mark", ("a",))),
    }


def test_many_forbidden_plans_stay_fast():
    # Regression: one nullary fact per step made FD's invariant synthesis explode (15 s for
    # two forbidden plans here); one marker predicate per plan keeps it linear.
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=8))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 8
    assert max(r.wall_time for r in results) < 5.0
    assert len({r.plan for r in results}) == 8


def test_iteration_stops_at_max_skeletons():
    results = list(iter_skeletons(pddl("visit-domain.pddl"), pddl("visit-or.pddl"), max_skeletons=2))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 2


def test_enumeration_raises_when_the_planner_fails():
    with pytest.raises(PlannerError, match="unsupported"):
        enumerate_skeletons(
            pddl("visit-domain.pddl"), pddl("visit-or.pddl"), 2, PlannerConfig(search="astar(lmcut())")
        )


def test_enumeration_returns_what_it_found_when_time_runs_out():
    plans = enumerate_skeletons(pddl("counter-domain.pddl"), pddl("counter-40.pddl"), 3, PlannerConfig(time_limit=1))
    assert plans == []


# --- skeletons distinct as action sets ---------------------------------------------------------


def test_action_set_skeletons_are_valid_and_never_repeat_an_earlier_one_with_a_detour():
    dom, prob = pddl("visit-domain.pddl"), pddl("visit-or.pddl")
    results = list(iter_skeletons(dom, prob, max_skeletons=10, distinct="actions"))
    assert [r.status for r in results] == [PlannerStatus.SOLVED] * 4 + [PlannerStatus.UNSOLVABLE]
    skeletons = [r.plan for r in results[:4]]
    assert {frozenset(s) for s in skeletons} == {
        frozenset({mv("a", "c")}), frozenset({mv("a", "d")}),
        frozenset({mv("a", "b"), mv("b", "c")}), frozenset({mv("a", "b"), mv("b", "d")}),
    }
    for i, plan in enumerate(skeletons):
        assert validate(dom, prob, plan) == "VALID"
        assert not any(set(earlier) <= set(plan) for earlier in skeletons[:i])


def test_on_a_line_every_other_plan_is_the_first_plus_detours():
    # Plan forbidding alone returns the first tour plus back-and-forth loops; as action sets
    # there is exactly one skeleton, and the planner proves there is no other.
    dom, prob = pddl("inspect-domain.pddl"), pddl("inspect-line.pddl")
    by_plan = enumerate_skeletons(dom, prob, 3)
    assert all(set(by_plan[0]) <= set(p) for p in by_plan[1:])
    results = list(iter_skeletons(dom, prob, max_skeletons=3, distinct="actions"))
    assert [r.status for r in results] == [PlannerStatus.SOLVED, PlannerStatus.UNSOLVABLE]
    assert results[0].plan == by_plan[0]


def test_forbidden_action_sets_pass_a_strict_pddl_parser(tmp_path):
    import pddl as strict

    # A problem that states its requirements (as sgplan's do) gets the disjunctive goal's too.
    dom = pddl("visit-domain.pddl")
    prob = pddl("visit-two.pddl").replace("(:domain visit)", "(:domain visit) (:requirements :strips :typing)")
    fdom, fprob = forbid_plans(dom, prob, [(mv("a", "c"),), (mv("a", "b"), mv("b", "d"))], distinct="actions")
    (tmp_path / "d.pddl").write_text(fdom)
    (tmp_path / "p.pddl").write_text(fprob)
    strict.parse_domain(tmp_path / "d.pddl")
    strict.parse_problem(tmp_path / "p.pddl")
    assert validate(fdom, fprob, (mv("a", "b"), mv("b", "c"))) == "VALID"
    assert validate(fdom, fprob, (mv("a", "b"), mv("b", "a"), mv("a", "c"), mv("c", "b"))) == "INVALID"  # all of plan 0
    assert validate(fdom, fprob, (mv("a", "b"), mv("b", "d"), mv("d", "c"))) == "INVALID"  # all of plan 1
    assert validate(fdom, fprob, (mv("a", "d"), mv("d", "b"), mv("b", "c"))) == "VALID"


def test_unknown_distinct_mode_is_an_input_error():
    with pytest.raises(InputError, match="distinct"):
        forbid_plans(pddl("visit-domain.pddl"), pddl("visit-or.pddl"), [(mv("a", "c"),)], distinct="places")
