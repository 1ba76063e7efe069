"""The PDDL compiler: files every independent reader accepts, pruning rules, names, and the
relaxed encoding's plans carrying over to the direct encoding."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pddl
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pddl.parser.problem import ProblemParser, ProblemTransformer
from task_helpers import with_all_costs

from sgplan.bench.sampler import sample_goal
from sgplan.compile import CompiledTask, Feedback, compile_problem, decode, pddl_name
from sgplan.compile.names import NAME_RE, SymbolMap
from sgplan.errors import InputError, PlannerError
from sgplan.goals import format_goal, parse_goal, places_of
from sgplan.problem import Problem, Robot, load_problem
from sgplan.scene.native import scene_from_dict
from sgplan.task import locate_driver

ROOT = Path(__file__).resolve().parents[1]


def fd_driver() -> Path:
    """The installed Fast Downward driver, located when a test needs it: without the planner
    those tests skip and the rest of the module still runs."""
    try:
        return locate_driver()
    except PlannerError as exc:
        pytest.skip(str(exc))


# --- helpers -------------------------------------------------------------------------------
def grid_scene(n: int, m: int, size: float = 4.0, blocked=(), objects=(), pid=lambda i, j: f"P{i}_{j}"):  # type: ignore[no-untyped-def]
    places, edges = [], []
    for i in range(n):
        for j in range(m):
            x, y = i * size, j * size
            places.append({"id": pid(i, j), "polygon": [[x, y], [x + size, y], [x + size, y + size], [x, y + size]],
                           "traversable": (i, j) not in blocked, "terrain": "floor"})
            if i:
                edges.append([pid(i - 1, j), pid(i, j)])
            if j:
                edges.append([pid(i, j - 1), pid(i, j)])
    objs = [{"id": oid, "label": "barrel", "position": [(i + 0.5) * size, (j + 0.5) * size], "radius": 0.2}
            for oid, (i, j) in objects]
    return scene_from_dict({"format": "sgplan-scene/1", "name": "grid", "places": places, "edges": edges, "objects": objs})


def problem(scene, goal: str, suspicious=(), home=(), start=(2.0, 2.0)) -> Problem:  # type: ignore[no-untyped-def]
    return Problem(scene=scene, robot=Robot(start=(*start, 0.0), inspect_range=3.0), goal=goal,
                   suspicious={o: 1.0 for o in suspicious}, home=tuple(home), name="test grid")


class _StrictProblemTransformer(ProblemTransformer):
    # pddl 0.5.1 checks a problem's goal against an empty requirement set (its problem
    # transformer never forwards :requirements); forward them so the goal is checked against
    # exactly what the problem file declares
    def requirements(self, args):  # type: ignore[no-untyped-def]
        self._domain_transformer.requirements(args)
        return super().requirements(args)


class _StrictProblemParser(ProblemParser):
    transformer_cls = _StrictProblemTransformer


def for_pddl_library(text: str) -> str:
    """`text` with :numeric-fluents declared beside :action-costs. The action costs are IPC-2008
    ones (static cost functions given in :init, which Fast Downward and unified_planning read as
    :action-costs); pddl 0.5.1 accepts only total-cost under :action-costs, and Fast Downward
    rejects :numeric-fluents, so only the copy given to the pddl library declares it."""
    assert ":action-costs" in text
    return text.replace(":action-costs", ":action-costs :numeric-fluents", 1)


def check_readers(task: CompiledTask, directory: Path, *, unified_planning: bool = True) -> None:
    """pddl (strict requirements), unified_planning and Fast Downward's translator accept it."""
    from unified_planning.io import PDDLReader

    task.write(directory)
    dom, prob = directory / "domain.pddl", directory / "problem.pddl"
    lib = directory / "pddl-library"
    lib.mkdir(exist_ok=True)
    (lib / "domain.pddl").write_text(for_pddl_library(dom.read_text()))
    pddl.parse_domain(str(lib / "domain.pddl"))
    _StrictProblemParser()(for_pddl_library(prob.read_text()))
    if unified_planning:
        up_problem = PDDLReader().parse_problem(str(dom), str(prob))
        assert up_problem.quality_metrics, "the problem minimises total-cost"
    r = subprocess.run([sys.executable, str(fd_driver()), "--translate", str(dom), str(prob)],
                       cwd=directory, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


def fd_plan(task: CompiledTask, directory: Path) -> list[tuple[str, ...]]:
    task.write(directory)
    r = subprocess.run(
        [sys.executable, str(fd_driver()), "--plan-file", "plan.txt", "--alias", "lama-first",
         "domain.pddl", "problem.pddl"], cwd=directory, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:]
    steps = []
    for line in (directory / "plan.txt").read_text().splitlines():
        if line.startswith("("):
            steps.append(tuple(line.strip("() ").split()))
    return steps


# --- every reader accepts the files ----------------------------------------------------------
GRID_OBJECTS = (("O0", (1, 1)), ("O1", (3, 2)), ("O2", (0, 3)))


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
@pytest.mark.parametrize("seed", range(4))
def test_sampled_goals_parse_everywhere(tmp_path, encoding, seed):
    scene = grid_scene(4, 4, blocked={(2, 2)}, objects=GRID_OBJECTS)
    g = sample_goal(scene, ["O0", "O1", "O2"], "P0_0", 3, 3, seed)
    task = compile_problem(problem(scene, format_goal(g), ["O0", "O1", "O2"], home=["P3_3"]), encoding,
                           objects="all" if seed % 2 else "goal")
    check_readers(task, tmp_path)


@pytest.mark.parametrize("encoding", ["relaxed", "direct"])
def test_imply_reported_and_feedback_parse_everywhere(tmp_path, encoding):
    scene = grid_scene(3, 3, objects=GRID_OBJECTS[:1])
    p = problem(scene, "(and (imply (VisitedPlace P2_2) (Safe O0)) (Reported) (not (VisitedPlace P1_2)))",
                ["O0"], home=["P2_0"])
    fb = Feedback(blocks=frozenset({("O0", "q0", "q-p2-5f-2")}), failed_motions=frozenset({("q0", "q-p2-5f-0")}))
    check_readers(compile_problem(p, encoding, feedback=fb), tmp_path)


def _problem_files() -> list[Path]:
    return sorted((ROOT / "problems").glob("*.problem.json"))


@pytest.mark.parametrize("path", _problem_files(), ids=lambda p: p.name)
def test_problem_files_relaxed(tmp_path, path):
    prob = load_problem(path)
    check_readers(compile_problem(prob, "relaxed"), tmp_path / "file_goal")
    g = sample_goal(prob.scene, prob.suspicious, prob.start_place.id, 3, 3, 7)
    import dataclasses

    check_readers(compile_problem(dataclasses.replace(prob, goal=format_goal(g)), "relaxed"), tmp_path / "sampled")


@pytest.mark.slow
@pytest.mark.parametrize("path", _problem_files(), ids=lambda p: p.name)
def test_problem_files_direct(tmp_path, path):
    task = compile_problem(load_problem(path), "direct")
    # unified_planning's reader is quadratic in the number of objects: hours on the city.
    check_readers(task, tmp_path, unified_planning=len(task.places) < 2000)


# --- pruning rules -----------------------------------------------------------------------------
def test_relaxed_keeps_start_and_goal_places_only():
    scene = grid_scene(4, 4)
    t = compile_problem(problem(scene, "(or (VisitedPlace P3_3) (VisitedPlace P2_1))"))
    assert t.places == ("P0_0", "P3_3", "P2_1")
    assert dict(t.place_reasons) == {"P0_0": "start", "P3_3": "goal", "P2_1": "goal"}
    assert set(t.poses) == {"q0", "q-p0-5f-0", "q-p3-5f-3", "q-p2-5f-1"}
    assert "(AtPose q0)" in t.problem_pddl and "(VisitedPlace p-p0-5f-0)" in t.problem_pddl
    assert "(PoseIn q0 p-p0-5f-0)" in t.problem_pddl


def test_negated_unit_clause_place_is_dropped():
    scene = grid_scene(4, 4)
    t = compile_problem(problem(scene, "(and (VisitedPlace P3_3) (not (VisitedPlace P1_1)))"))
    assert "P1_1" not in t.places
    assert dict(t.dropped_places) == {"P1_1": "negated unit clause"}
    assert "p-p1-5f-1" not in t.problem_pddl
    assert t.task_goal == parse_goal("(and (VisitedPlace P3_3))")
    assert t.goal == parse_goal("(and (VisitedPlace P3_3) (not (VisitedPlace P1_1)))")  # the true goal


def test_only_negated_unit_goal_becomes_trivial(tmp_path):
    t = compile_problem(problem(grid_scene(3, 3), "(not (VisitedPlace P2_2))"))
    assert dict(t.dropped_places) == {"P2_2": "negated unit clause"} and t.places == ("P0_0",)
    assert "(:goal (VisitedPlace p-p0-5f-0))" in t.problem_pddl
    check_readers(t, tmp_path)


def test_negated_place_inside_larger_clause_is_kept():
    scene = grid_scene(4, 4)
    t = compile_problem(problem(scene, "(and (VisitedPlace P3_3) (or (not (VisitedPlace P1_1)) (VisitedPlace P2_2)))"))
    assert "P1_1" in t.places and not t.dropped_places
    assert "(not (VisitedPlace p-p1-5f-1))" in t.problem_pddl


def test_negated_unit_place_also_in_another_clause_is_kept():
    t = compile_problem(problem(grid_scene(4, 4), "(and (not (VisitedPlace P1_1)) (or (VisitedPlace P1_1) (VisitedPlace P2_2)))"))
    assert "P1_1" in t.places and not t.dropped_places


def test_home_places_kept_by_static_fact_and_never_dropped():
    scene = grid_scene(4, 4)
    t = compile_problem(problem(scene, "(and (Reported) (not (VisitedPlace P3_0)))", home=["P3_0", "P0_3"]))
    assert t.place_reasons["P0_3"] == "static:HomeBase" and "P3_0" in t.places
    assert not t.dropped_places  # P3_0 stays: reportHome could otherwise lead the robot into it
    assert "(HomeBase p-p0-5f-3)" in t.problem_pddl and "(not (VisitedPlace p-p3-5f-0))" in t.problem_pddl


def test_direct_keeps_every_traversable_place_and_adjacent_motions():
    scene = grid_scene(3, 3, blocked={(1, 1)}, objects=(("O0", (2, 2)),))
    t = compile_problem(problem(scene, "(Safe O0)", ["O0"]), "direct")
    assert set(t.places) == {f"P{i}_{j}" for i in range(3) for j in range(3)} - {"P1_1"}
    assert "(Motion q-p0-5f-0 q-p1-5f-0)" in t.problem_pddl and "(Motion q-p1-5f-0 q-p0-5f-0)" in t.problem_pddl
    assert "(Motion q-p0-5f-0 q-p1-5f-1)" not in t.problem_pddl  # not adjacent / not traversable
    assert "(Motion q-p0-5f-0 q-p2-5f-2)" not in t.problem_pddl
    # inspection pose links to places within inspect_range (3 m) of the object at (10, 10)
    assert "(Motion qi-o0 q-p2-5f-2)" in t.problem_pddl and "(Motion q-p2-5f-1 qi-o0)" in t.problem_pddl
    assert "(Motion qi-o0 q-p0-5f-0)" not in t.problem_pddl
    assert "(Motion q0 q-p0-5f-0)" in t.problem_pddl and "(Motion q0 q-p1-5f-0)" in t.problem_pddl


def test_objects_selection_and_feedback_facts():
    scene = grid_scene(3, 3, objects=GRID_OBJECTS[:2] + (("O2", (0, 2)),))
    base = problem(scene, "(and (VisitedPlace P2_2) (Safe O0))", ["O0", "O1", "O2"])
    assert compile_problem(base).objects == ("O0",)
    assert set(compile_problem(base, objects="all").objects) == {"O0", "O1", "O2"}
    assert compile_problem(base, objects=["O2"]).objects == ("O0", "O2")  # goal objects always stay
    fb = Feedback(objects=frozenset({"O2"}), blocks=frozenset({("O1", "q0", "q-p2-5f-2")}),
                  failed_motions=frozenset({("q-p2-5f-2", "qi-o0")}))
    t = compile_problem(base, feedback=fb)
    assert set(t.objects) == {"O0", "O1", "O2"}
    assert "(Blocks o-o1 q0 q-p2-5f-2)" in t.problem_pddl
    assert "(MotionFailed q-p2-5f-2 qi-o0)" in t.problem_pddl
    assert "(Suspicious o-o2)" in t.problem_pddl and "(InspectPose o-o2 qi-o2)" in t.problem_pddl
    assert t.poses["qi-o2"].kind == "inspect" and t.poses["qi-o2"].object == "O2" and t.poses["qi-o2"].place is None
    d = compile_problem(base, "direct", feedback=Feedback(failed_motions=frozenset({("q-p0-5f-0", "q-p1-5f-0")})))
    assert "(Motion q-p0-5f-0 q-p1-5f-0)" not in d.problem_pddl and "(Motion q-p1-5f-0 q-p0-5f-0)" in d.problem_pddl
    with pytest.raises(InputError, match="not a pose"):
        compile_problem(base, feedback=Feedback(failed_motions=frozenset({("q0", "q-nowhere")})))
    with pytest.raises(InputError, match="unknown object id 'O9'"):
        compile_problem(base, objects=["O9"])


def test_object_at_place_is_static_in_the_inspection_domain():
    scene = grid_scene(3, 3, objects=(("O0", (1, 1)),))
    t = compile_problem(problem(scene, "(or (ObjectAtPlace O0 P2_2) (VisitedPlace P2_0))"))
    assert t.task_goal == parse_goal("(or (VisitedPlace P2_0))") and "P2_2" not in t.places


def test_symbols_map_back_and_write(tmp_path):
    t = compile_problem(problem(grid_scene(3, 3, objects=(("O0", (1, 1)),)), "(and (VisitedPlace P2_2) (Safe O0))", ["O0"]))
    assert t.place_of("p-p2-5f-2") == "P2_2" and t.place_of("P-P2-5F-2") == "P2_2"
    assert t.object_of("o-o0") == "O0"
    t.write(tmp_path / "out")
    data = json.loads((tmp_path / "out" / "symbols.json").read_text())
    assert SymbolMap.from_json(data["symbols"]) == t.symbols
    assert data["poses"]["q-p2-5f-2"] == {"kind": "place", "place": "P2_2", "object": None}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["domain.pddl", "problem.pddl", "symbols.json"]


# --- names ---------------------------------------------------------------------------------------
@given(st.lists(st.text(max_size=8), max_size=12, unique=True), st.sampled_from(["place", "object", "pose", "inspect-pose"]))
def test_names_valid_distinct_reversible(ids, kind):
    names = [pddl_name(kind, i) for i in ids]
    assert all(NAME_RE.fullmatch(n) for n in names)
    assert len({n.lower() for n in names}) == len(ids)  # distinct even case-insensitively
    assert [decode(n) for n in names] == [(kind, i) for i in ids]
    assert [decode(n.upper()) for n in names] == [(kind, i) for i in ids]


def test_awkward_labels_compile_with_the_same_meaning(tmp_path):
    ids = {(0, 0): "start here", (0, 1): "P1", (1, 0): "p1", (1, 1): "room (a); b", (0, 2): ")(", (1, 2): "x y"}
    scene = grid_scene(2, 3, pid=lambda i, j: ids[(i, j)], objects=(("O;(bad)", (1, 1)),))
    goal = '(or (and (VisitedPlace "room (a); b") (Safe "O;(bad)")) (and (VisitedPlace P1) (not (VisitedPlace p1))) (VisitedPlace ")("))'
    for enc in ("relaxed", "direct"):
        t = compile_problem(problem(scene, goal, ["O;(bad)"]), enc)
        check_readers(t, tmp_path / enc)
        parsed = _StrictProblemParser()(t.problem_pddl)
        names = {o.name for o in parsed.objects}
        assert {t.place_of(n) for n in names if n.startswith("p-")} >= {"room (a); b", "P1", "p1", ")("}
        assert t.object_of("o-o-3b--28-_b_a_d-29-") == "O;(bad)"
        assert len([n for n in names if n.startswith("p-")]) == len(t.places)


# --- relaxed plans carry over to the direct encoding -----------------------------------------------
def _join_on_direct(steps, relaxed: CompiledTask, direct: CompiledTask, prob: Problem) -> list[str]:
    """Replace each relaxed move by direct moves along shortest place-graph paths."""
    scene = prob.scene
    start = prob.start_place.id
    # the places the robot can walk to: an inspection place cut off from the start is no choice
    trav_all = scene.graph.subgraph([p.id for p in scene.places if p.traversable])
    trav = trav_all.subgraph(nx.node_connected_component(trav_all, start))
    out: list[str] = []
    here_pose, here_place = "q0", start

    def move(q1: str, q2: str) -> str:
        sym = direct.poses[q2]
        if sym.kind == "inspect":
            return f"(moveToInspect {q1} {q2} {direct.symbols.name('object', sym.object)})"
        return f"(move {q1} {q2} {direct.symbols.name('place', sym.place)})"

    def walk(frm: str, to: str) -> None:
        nonlocal here_pose, here_place
        path = nx.shortest_path(trav, frm, to, weight="weight")
        if here_pose != direct.pose_of_place(frm):
            out.append(move(here_pose, direct.pose_of_place(frm)))
        for a, b in zip(path, path[1:]):
            out.append(move(direct.pose_of_place(a), direct.pose_of_place(b)))
        here_pose, here_place = direct.pose_of_place(to), to

    def inspect_places(o: str) -> list[str]:
        motions = direct.problem_pddl
        return [p for p in direct.places if p in trav and f"(Motion {direct.pose_of_place(p)} {pddl_name('inspect-pose', o)})" in motions]

    for act in steps:
        name, args = act[0], act[1:]
        if name in ("moverelaxed", "moverelaxedtoinspect"):
            target = relaxed.poses[args[1]]
            if here_pose.startswith("qi-"):
                o = direct.poses[here_pose].object
                near = inspect_places(o)  # type: ignore[arg-type]
                goal_place = target.place if target.kind != "inspect" else None
                first = min(near, key=lambda p: nx.shortest_path_length(trav, p, goal_place or p, weight="weight"))
                out.append(move(here_pose, direct.pose_of_place(first)))
                here_pose, here_place = direct.pose_of_place(first), first
            if target.kind == "inspect":
                near = inspect_places(target.object)  # type: ignore[arg-type]
                best = min(near, key=lambda p: nx.shortest_path_length(trav, here_place, p, weight="weight"))
                walk(here_place, best)
                out.append(move(here_pose, args[1]))
                here_pose = args[1]
            elif target.kind == "start":
                walk(here_place, start)
                out.append(move(here_pose, "q0"))
                here_pose = "q0"
            else:
                walk(here_place, target.place)  # type: ignore[arg-type]
        else:
            out.append("(" + " ".join((name, *args)) + ")")
    return out


@st.composite
def _grid_cases(draw):  # type: ignore[no-untyped-def]
    n, m = draw(st.integers(2, 4)), draw(st.integers(2, 4))
    cells = [(i, j) for i in range(n) for j in range(m) if (i, j) != (0, 0)]
    blocked = set(draw(st.lists(st.sampled_from(cells), max_size=2, unique=True)))
    free = [c for c in cells if c not in blocked]
    objs = draw(st.lists(st.sampled_from(free), min_size=0, max_size=2, unique=True)) if free else []
    return n, m, blocked, tuple((f"O{k}", c) for k, c in enumerate(objs)), draw(st.integers(0, 10**6)), draw(st.integers(1, 2))


@given(_grid_cases())
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_relaxed_plan_joins_into_a_valid_direct_plan(tmp_path_factory, case):
    from unified_planning.engines.plan_validator import SequentialPlanValidator
    from unified_planning.io import PDDLReader

    n, m, blocked, objects, seed, clauses = case
    scene = grid_scene(n, m, blocked=blocked, objects=objects)
    reach = {p for p in nx.node_connected_component(scene.graph.subgraph([p.id for p in scene.places if p.traversable]), "P0_0")}
    if len(reach) < 3:
        return
    susp = [o for o, (i, j) in objects if f"P{i}_{j}" in reach]
    goal = sample_goal(scene, susp, "P0_0", clauses, 2, seed, kinds=("visit", "inspect"))  # no avoid literal
    # a place cut off from the start makes the direct task unsolvable: nothing to carry over
    assume(set(places_of(goal)) <= reach)
    prob = problem(scene, format_goal(goal), susp)
    relaxed = compile_problem(prob, "relaxed")
    direct = compile_problem(prob, "direct", objects=relaxed.objects)
    d = tmp_path_factory.mktemp("carry")
    steps = fd_plan(relaxed, d / "relaxed")
    joined = _join_on_direct(steps, relaxed, direct, prob)
    direct.write(d / "direct")
    (d / "direct" / "plan.txt").write_text("\n".join(joined) + "\n")
    reader = PDDLReader()
    up_problem = reader.parse_problem(str(d / "direct" / "domain.pddl"), str(d / "direct" / "problem.pddl"))
    plan = reader.parse_plan(up_problem, str(d / "direct" / "plan.txt"))
    result = SequentialPlanValidator().validate(with_all_costs(up_problem), plan)
    assert result.status.name == "VALID", (format_goal(goal), steps, joined, result.reason, result.inapplicable_action)


# --- command line ----------------------------------------------------------------------------------
def test_compile_command(tmp_path):
    from sgplan.cli import cli
    from sgplan.problem import problem_to_dict
    from sgplan.scene.native import write_scene

    scene = grid_scene(3, 3, objects=(("O0", (1, 1)),))
    write_scene(scene, tmp_path / "g.scene.json")
    prob = problem(scene, "(and (VisitedPlace P2_2) (not (VisitedPlace P1_0)))", ["O0"])
    doc = problem_to_dict(prob)
    doc["scene"] = "g.scene.json"
    (tmp_path / "g.problem.json").write_text(json.dumps(doc))
    runner = CliRunner()
    r = runner.invoke(cli, ["compile", str(tmp_path / "g.problem.json"), "--encoding", "relaxed", "-o", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "out" / "symbols.json").read_text())["dropped_places"] == {"P1_0": "negated unit clause"}
    r = runner.invoke(cli, ["compile", str(tmp_path / "g.problem.json"), "-e", "direct", "--objects", "all", "-o", "-"])
    assert r.exit_code == 0 and r.output.startswith("(define (problem") and "(Suspicious o-o0)" in r.output
    r = runner.invoke(cli, ["compile", str(tmp_path / "g.problem.json"), "--objects", "O7", "-o", "-"])
    assert r.exit_code == 2 and "unknown object id 'O7'" in r.output


def test_city_relaxed_task_has_at_most_start_plus_goal_places():
    """Issue acceptance: on the 17,921-place city a (3,3) goal keeps <= 1 + goal places."""
    import dataclasses
    import re

    from sgplan.goals import places_of

    prob = load_problem(ROOT / "problems" / "city.problem.json")
    for seed in range(5):
        g = sample_goal(prob.scene, prob.suspicious, prob.start_place.id, 3, 3, seed)
        task = compile_problem(dataclasses.replace(prob, goal=format_goal(g)), "relaxed")
        objects = re.search(r"\(:objects(.*?)\)", task.problem_pddl, re.S).group(1)
        declared_places = re.search(r"((?:\S+\s+)*?)-\s+place\b", objects).group(1).split()
        assert len(declared_places) == len(task.places) <= 1 + len(set(places_of(g)))
