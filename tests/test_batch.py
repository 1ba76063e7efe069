"""Batch solving (`sgplan solve FILE --goals GOALS -o OUT.jsonl`, `solve_many`), run as users run it.

Batch plans are compared with separate `sgplan solve` processes given the same goals and seeds,
and checked again by the verifier on the full scene; bad lines, bad batch input, workers and a
batch stopped half way (SIGTERM, SIGKILL) are tried on real files with real planner calls.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from sgplan.plan import plan_from_dict
from sgplan.problem import load_problem
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parents[1]
ALLEY = ROOT / "problems" / "alley.problem.json"
# Goals whose plans pass the alley's barrel (P5, P13, P20, P36) and one that does not (P2);
# seeds differ per line, one line moves the start. The funnel's fast path passes the barrel
# without OMPL; the Reeds-Shepp line goes through the corridor windows, which repair with OMPL.
LINES = [
    {"id": "a", "goal": "(VisitedPlace P5)", "seed": 3, "state_space": "reedsshepp"},
    {"id": "b", "goal": "(VisitedPlace P13)", "seed": 11},
    {"id": "c", "goal": "(VisitedPlace P2)"},
    {"id": "d", "goal": "(VisitedPlace P36)", "seed": 7, "start": [2.0, 1.5]},
    {"id": "e", "goal": "(and (VisitedPlace P20) (not (VisitedPlace P9)))", "seed": 5},
]


def _sgplan(*args: str, stdin: str | None = None, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], check=False, capture_output=True, text=True, cwd=ROOT,
                          input=stdin, timeout=timeout)


def _jsonl(lines: list[Any]) -> str:
    return "".join((line if isinstance(line, str) else json.dumps(line)) + "\n" for line in lines)


def _read_out(path: Path) -> list[dict[str, Any]]:
    text = path.read_text()
    assert text == "" or text.endswith("\n")
    return [json.loads(line) for line in text.splitlines()]


def _separate(tmp_path: Path, line: dict[str, Any]) -> dict[str, Any]:
    """The plan one `sgplan solve` process gives for the line's goal, start and seed."""
    doc = json.loads(ALLEY.read_text())
    doc["scene"] = str((ALLEY.parent / doc["scene"]).resolve())
    doc["goal"] = line["goal"]
    if "start" in line:
        doc["robot"]["start"] = line["start"]
    problem, out = tmp_path / f"{line['id']}.problem.json", tmp_path / f"{line['id']}.plan.json"
    problem.write_text(json.dumps(doc))
    r = _sgplan("solve", str(problem), "--seed", str(line.get("seed", 0)), "--state-space", line.get("state_space", "rv2"), "-o", str(out))
    assert r.returncode == 0, r.stderr
    return json.loads(out.read_text())


def _assert_verified(plan_line: dict[str, Any], line: dict[str, Any]) -> None:
    """The verifier, run again here on the full scene, accepts the plan for the line's problem."""
    from dataclasses import replace

    base = load_problem(ALLEY)
    robot = replace(base.robot, start=(*line["start"], 0.0)) if "start" in line else base.robot
    problem = replace(base, goal=line["goal"], robot=robot)
    verdict = verify_plan(plan_from_dict(plan_line), problem)
    assert verdict.valid, verdict.violation


def test_batch_plans_equal_separate_solves_with_the_same_seeds(tmp_path: Path) -> None:
    goals, out = tmp_path / "goals.jsonl", tmp_path / "plans.jsonl"
    goals.write_text(_jsonl(LINES))
    r = _sgplan("solve", str(ALLEY), "--goals", str(goals), "-o", str(out))
    assert r.returncode == 0, r.stderr
    plans = _read_out(out)
    assert [p["id"] for p in plans] == [line["id"] for line in LINES]
    assert sum(p["stats"]["ompl_calls"] for p in plans) > 0  # the repairs' random numbers were drawn
    for plan, line in zip(plans, LINES):
        assert plan["format"] == "sgplan-plan/1" and plan["status"] == "solved"
        _assert_verified(plan, line)
        alone = _separate(tmp_path, line)
        assert (plan["actions"], plan["motion"]) == (alone["actions"], alone["motion"]), line


def test_workers_write_the_lines_of_one_process_in_input_order(tmp_path: Path) -> None:
    goals = tmp_path / "goals.jsonl"
    goals.write_text(_jsonl([*LINES, "{not json", {"goal": "(VisitedPlace P7)", "seed": 2}]))
    outs = {n: tmp_path / f"plans{n}.jsonl" for n in (1, 3)}
    for n, out in outs.items():
        r = _sgplan("solve", str(ALLEY), "--goals", str(goals), "-o", str(out), "--workers", str(n))
        assert r.returncode == 2, r.stderr  # the bad line's exit code, the worst met
    one, three = (_read_out(out) for out in outs.values())
    assert [p["id"] for p in three] == ["a", "b", "c", "d", "e", 6, 7]
    assert [(p.get("actions"), p.get("motion"), p["status"]) for p in one] == \
           [(p.get("actions"), p.get("motion"), p["status"]) for p in three]


def test_a_bad_line_gives_its_error_line_and_the_rest_still_solve(tmp_path: Path) -> None:
    bad = [
        ("{\"goal\": ", "malformed JSON"),
        ({"goal": "(VisitedPlace Nowhere)"}, "Nowhere"),
        ({"goal": "(VisitedPlace P2)", "tiem_limit": 5}, "unknown field 'tiem_limit'"),
        ({"goal": "(VisitedPlace P2)", "start": [-50, -50]}, "outside every traversable place"),
        ({"goal": "(VisitedPlace P2)", "time_limit": 0}, "time_limit"),
        ({"goal": "(VisitedPlace P2)", "seed": -1}, "seed"),
        ({"goal": "(VisitedPlace P2)", "objects": ["NOPE"]}, "NOPE"),
        ({"goal": "(VisitedPlace P2)", "search": "lama-fist"}, "unknown alias 'lama-fist'"),
        ({"goal": "(VisitedPlace P2)", "search": "astar(nonsense())"}, "Fast Downward rejects it"),
        ({"goal": "(VisitedPlace P2)", "suspicious": ["NOPE"]}, "NOPE"),
        ({"id": True, "goal": "(VisitedPlace P2)"}, "id must be"),
        ({"goal": 5}, "non-string field 'goal'"),
        ({"id": "a", "goal": "(VisitedPlace P3)"}, "used by an earlier line"),
        ("[1, 2]", "expected a JSON object"),
    ]
    lines: list[Any] = [LINES[0]]
    for line, _ in bad:
        lines += [line, {"goal": "(VisitedPlace P3)"}]
    goals, out = tmp_path / "goals.jsonl", tmp_path / "plans.jsonl"
    goals.write_bytes(_jsonl(lines).encode() + b"\xff\xfe\n" + b'{"goal": "(VisitedPlace P4)"}')  # no final newline
    r = _sgplan("solve", str(ALLEY), "--goals", str(goals), "-o", str(out))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and r.stderr.strip().splitlines()[-1].startswith("sgplan: error: ")
    plans = _read_out(out)
    assert len(plans) == len(lines) + 2
    errors, solved = plans[1:-2:2], [plans[0], *plans[2:-2:2], plans[-1]]
    for err, (line, needle) in zip(errors, bad):
        assert set(err) == {"id", "status", "exit_code", "message"} and err["status"] == "error", err
        assert err["exit_code"] == 2 and needle in err["message"], (line, err)
    assert errors[-2]["id"] == "a" and errors[0]["id"] == 2  # its own id, else its line number
    assert plans[-2] == {"id": len(lines) + 1, "status": "error", "exit_code": 2, "message": f"line {len(lines) + 1}: not UTF-8 text (byte 0)"}
    assert all(p["status"] == "solved" for p in solved)


def test_the_exit_code_is_the_worst_outcome_met(tmp_path: Path) -> None:
    lines = [{"goal": "(VisitedPlace P2)"}, {"goal": "(VisitedPlace Nowhere)"},
             {"goal": "(and (VisitedPlace P36) (not (VisitedPlace P1)) (not (VisitedPlace P8)))"}]  # the start's ways out
    r = _sgplan("solve", str(ALLEY), "--goals", "-", "-o", "-", stdin=_jsonl(lines))
    assert r.returncode == 5, r.stderr  # infeasible (5) beats bad input (2)
    assert [json.loads(s)["status"] for s in r.stdout.splitlines()] == ["solved", "error", "infeasible"]  # stdout: lines only
    assert "3 goals: 1 solved, 1 infeasible, 1 error" in r.stderr


def test_a_bare_scene_takes_the_command_line_defaults(tmp_path: Path) -> None:
    scene = ROOT / "problems" / "scenes" / "alley.scene.json"
    lines = [{"goal": "(VisitedPlace P5)"}, {"goal": "(VisitedPlace P5)", "start": [2.0, 1.5]},
             {"goal": "(Safe O0)", "suspicious": {"O0": {"hazard_radius": 1.0}}}]
    r = _sgplan("solve", str(scene), "--goals", "-", "-o", "-", stdin=_jsonl(lines))
    assert r.returncode == 2  # no --start: every line must give one
    assert [json.loads(s)["status"] for s in r.stdout.splitlines()] == ["error", "solved", "error"]
    r = _sgplan("solve", str(scene), "--start", "1,1", "--suspicious", "O0", "--goals", "-", "-o", "-", stdin=_jsonl(lines))
    assert r.returncode == 0, r.stderr
    plans = [json.loads(s) for s in r.stdout.splitlines()]
    assert [p["status"] for p in plans] == ["solved"] * 3
    assert any(m["type"] == "InspectObject" for m in plans[2]["motion"])


@pytest.mark.parametrize("args, needle", [
    (("--goals", "{missing}", "-o", "{out}"), "no such file"),
    (("--goals", "{dir}", "-o", "{out}"), "is a directory"),
    (("--goals", "{goals}",), "needs -o"),
    (("--goals", "{goals}", "-o", "{out}", "--png", "x.png"), "--png"),
    (("--goals", "{goals}", "-o", "{out}", "--goal", "(VisitedPlace P2)"), "--goal"),
    (("--workers", "2", "-o", "{out}"), "--goals"),
    (("--goals", "{goals}", "-o", "{dir}"), "is a directory"),
])
def test_bad_batch_input_is_one_line_exit_2_and_no_output(tmp_path: Path, args: tuple[str, ...], needle: str) -> None:
    (tmp_path / "goals.jsonl").write_text(_jsonl(LINES[:1]))
    (tmp_path / "dir").mkdir()
    names = {"{missing}": "nope.jsonl", "{dir}": "dir", "{goals}": "goals.jsonl", "{out}": "out.jsonl"}
    r = _sgplan("solve", str(ALLEY), *(str(tmp_path / names[a]) if a in names else a for a in args))
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("sgplan: error: ") and needle in r.stderr, r.stderr
    assert not (tmp_path / "out.jsonl").exists()


def _descendants(pid: int) -> set[int]:
    """Every living process below `pid` (from /proc), the planner workers included."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def _alive(pids: set[int]) -> set[int]:
    out = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            out.add(p)
    return out


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
@pytest.mark.parametrize("sig, workers", [(signal.SIGTERM, 1), (signal.SIGKILL, 1), (signal.SIGKILL, 2), (signal.SIGTERM, 2)])
def test_a_batch_stopped_half_way_leaves_whole_lines_and_no_process(tmp_path: Path, sig: int, workers: int) -> None:
    goals, out = tmp_path / "goals.jsonl", tmp_path / "plans.jsonl"
    lines = [{"id": i, "goal": f"(VisitedPlace P{5 + i % 30})", "seed": i} for i in range(200)]
    goals.write_text(_jsonl(lines))
    proc = subprocess.Popen([sys.executable, "-m", "sgplan.cli", "solve", str(ALLEY), "--goals", str(goals), "-o", str(out),
                             "--workers", str(workers)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while (not out.exists() or out.read_text().count("\n") < 3) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    below = _descendants(proc.pid)
    assert proc.poll() is None and below, "the batch ended before it could be stopped"
    os.kill(proc.pid, sig)
    proc.wait(timeout=60)
    assert proc.returncode in (-sig, 128 + sig)
    plans = _read_out(out)  # every line whole, the file ending with a newline
    assert 3 <= len(plans) < len(lines)
    assert [p["id"] for p in plans] == list(range(len(plans)))  # in input order, none missing
    deadline = time.monotonic() + 30
    while _alive(below) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(below)  # the workers and their planner workers are gone too


def test_solve_many_yields_verified_plans_in_input_order() -> None:
    from sgplan.solve import SolveOptions
    from sgplan.solve.batch import solve_many

    problem = load_problem(ALLEY)
    lines = [LINES[0], '{"goal": "(VisitedPlace Nowhere)", "id": "bad"}', "", LINES[2]]
    items = list(solve_many(problem, lines, SolveOptions(time_limit=30)))
    assert [i.id for i in items] == ["a", "bad", "c"]
    assert [i.exit_code for i in items] == [0, 2, 0]
    assert items[1].plan is None and "Nowhere" in str(items[1].error)
    for item, line in zip((items[0], items[2]), (LINES[0], LINES[2])):
        assert item.plan is not None and item.problem is not None
        assert item.problem.goal == line["goal"]
        assert verify_plan(item.plan, item.problem).valid


def test_the_shipped_goals_file_solves_and_each_plan_validates(tmp_path: Path) -> None:
    out = tmp_path / "plans.jsonl"
    r = _sgplan("solve", str(ALLEY), "--goals", "problems/alley.goals.jsonl", "-o", str(out))
    assert r.returncode == 0, r.stderr
    plans = _read_out(out)
    assert [p["status"] for p in plans] == ["solved"] * 4
    shipped = [json.loads(s) for s in (ROOT / "problems" / "alley.goals.jsonl").read_text().splitlines()]
    assert [p["id"] for p in plans] == [s["id"] for s in shipped]
    inspect = next(p for p in plans if p["id"] == "inspect")
    assert any(m["type"] == "InspectObject" for m in inspect["motion"])
    doc = {**json.loads(ALLEY.read_text()), "goal": shipped[1]["goal"]}  # `sgplan validate`, as a user would
    doc["scene"] = str((ALLEY.parent / doc["scene"]).resolve())
    (tmp_path / "p.json").write_text(json.dumps(doc))
    (tmp_path / "plan.json").write_text(json.dumps({k: v for k, v in plans[1].items() if k != "id"}))
    v = _sgplan("validate", str(tmp_path / "plan.json"), str(tmp_path / "p.json"))
    assert v.returncode == 0, v.stdout + v.stderr


def test_plan_statuses_have_the_exit_codes_docs_cli_md_gives() -> None:
    """One table (sgplan.errors) for the batch's lines and the bench's trials: solved 0,
    timeout 4, infeasible 5; a status no solve makes is an internal error, in both (the two
    tables it replaced said 0 and 1)."""
    from sgplan.errors import EXIT_INTERNAL, status_exit_code

    assert [status_exit_code(s) for s in ("solved", "timeout", "infeasible", "error")] == [0, 4, 5, EXIT_INTERNAL]
