"""`--encoding auto`: relaxed for goals over few symbols, direct for goals over many, chosen
before planning; the plan says which one it planned with."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

from sgplan.goals import format_goal, parse_goal
from sgplan.bench.sampler import sample_goal
from sgplan.problem import load_problem
from sgplan.solve import SolveOptions, solve
from sgplan.solve.auto import choose_encoding, task_sizes
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parents[1]
GRID = ROOT / "problems" / "grid10.problem.json"


def test_few_symbols_relaxed_many_symbols_direct() -> None:
    prob = load_problem(GRID)
    start = prob.start_place.id
    small = sample_goal(prob.scene, {}, start, 1, 3, seed=1, kinds=("visit",))
    large = sample_goal(prob.scene, {}, start, 10, 10, seed=1, kinds=("visit",))
    assert choose_encoding(prob, small) == "relaxed"
    assert choose_encoding(prob, large) == "direct"
    rel, dire = task_sizes(prob, small)
    assert rel < dire


def test_auto_plans_with_its_choice_and_the_plan_is_valid() -> None:
    prob = load_problem(GRID)
    goal = sample_goal(prob.scene, {}, prob.start_place.id, 10, 10, seed=2, kinds=("visit", "avoid"))
    p = dataclasses.replace(prob, goal=format_goal(goal))
    res = solve(p, SolveOptions(encoding="auto", time_limit=60))
    assert res.plan.status == "solved" and res.plan.stats["encoding"] == choose_encoding(p, parse_goal(p.goal)) == "direct"
    assert res.plan.stats["kept_places"] == len(prob.scene.places)
    assert verify_plan(res.plan, p).valid


def test_solve_command_accepts_auto(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", "solve", str(GRID), "--encoding", "auto", "-o", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["stats"]["encoding"] == "relaxed"
    v = subprocess.run([sys.executable, "-m", "sgplan.cli", "validate", str(out), str(GRID)], capture_output=True, text=True, cwd=ROOT)
    assert v.returncode == 0, v.stderr
