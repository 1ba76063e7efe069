"""One option table: every `SolveOptions` field a user may set carries the values it accepts
(`sgplan.choices`), and `sgplan solve`'s options, a batch line's checks and a session request's
checks all take them from there. Each is run as a user runs it, on the same values just outside
what the table accepts, and each rejects them with exit code 2 naming the option."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import fields
from pathlib import Path
from typing import Any

from click.testing import CliRunner

from sgplan.choices import DEFAULTS, SPECS, USER_FIELDS, SolveOptions, Spec
from sgplan.cli import cli
from sgplan.commands.solve import command
from sgplan.motion.ompl_plan import STATE_SPACES
from sgplan.session import Session

ROOT = Path(__file__).resolve().parents[1]
ALLEY = ROOT / "problems" / "alley.problem.json"


def _outside(spec: Spec) -> list[Any]:
    """Values just outside what `spec` accepts (a bool is no number for a JSON line)."""
    if spec.choices:
        return ["nope"]
    low = [spec.low] if spec.low_open else [spec.low - 1]
    return [*low, spec.high + 1] + ([spec.low + 0.5] if spec.integer else [])


def test_every_user_option_is_a_solve_option_with_the_table_s_default() -> None:
    params = {p.name: p for p in command.params}
    user = [f.name for f in fields(SolveOptions) if f.metadata.get("user")]
    assert sorted(USER_FIELDS) == sorted(user) and {"time_limit", "seed", "encoding", "state_space"} <= set(SPECS)
    for name in user:
        assert params[name].default == DEFAULTS[name] == getattr(SolveOptions(), name), name
    assert STATE_SPACES == SPECS["state_space"].choices  # the motion level's list


def test_the_command_line_rejects_what_the_table_does_not_accept() -> None:
    for name, spec in SPECS.items():
        for v in _outside(spec):
            r = CliRunner().invoke(cli, ["solve", str(ALLEY), f"--{name.replace('_', '-')}", str(v)])
            assert r.exit_code == 2 and f"--{name.replace('_', '-')}" in r.output, (name, v, r.output)


def test_a_batch_line_and_a_session_request_reject_the_same_values(tmp_path: Path) -> None:
    bad = [(name, v) for name, spec in SPECS.items() for v in _outside(spec)]
    lines = [{"goal": "(VisitedPlace P2)", name: v} for name, v in bad] + [{"goal": "(VisitedPlace P2)"}]
    goals, out = tmp_path / "goals.jsonl", tmp_path / "plans.jsonl"
    goals.write_text("".join(json.dumps(line) + "\n" for line in lines))
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", "solve", str(ALLEY), "--goals", str(goals), "-o", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=600, check=False)
    assert r.returncode == 2, r.stderr
    plans = [json.loads(x) for x in out.read_text().splitlines()]
    for (name, v), p in zip(bad, plans):
        assert p["status"] == "error" and p["exit_code"] == 2 and p["message"].startswith(f"line {plans.index(p) + 1}: {name} must be"), (name, v, p)
    assert plans[-1]["status"] == "solved"
    with Session() as s:
        assert s.handle({"id": "l", "op": "load", "problem": str(ALLEY)})["ok"]
        for k, (name, v) in enumerate(bad):
            a = s.handle({"id": k, "op": "solve", name: v})
            assert a["ok"] is False and a["exit_code"] == 2 and f"{name} must be" in a["message"], (name, v, a)


def test_the_other_commands_time_limits_are_the_table_s(tmp_path: Path) -> None:
    """`repair` and `bench run` take a solve's time limit: the same values, NaN and inf rejected
    (click's FloatRange let NaN through to `repair`'s solve)."""
    plan = tmp_path / "plan.json"
    assert CliRunner().invoke(cli, ["solve", str(ALLEY), "-o", str(plan)]).exit_code == 0
    for v in ("nan", "inf", "0", "86401"):
        r = CliRunner().invoke(cli, ["repair", str(plan), str(ALLEY), "--done", "0", "-o", str(tmp_path / "r.json"), "--time-limit", v])
        assert r.exit_code == 2 and "--time-limit" in r.output and not (tmp_path / "r.json").exists(), (v, r.output)
        r = CliRunner().invoke(cli, ["bench", "run", "scale", "--db", str(tmp_path / "b.sqlite"), "--time-limit", v])
        assert r.exit_code == 2 and "--time-limit" in r.output and not (tmp_path / "b.sqlite").exists(), (v, r.output)
