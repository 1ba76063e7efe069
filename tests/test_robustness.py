"""Robustness as users meet it: outputs through devices, symlinks and pipes; bad input never an
internal error; a verifier that cannot be fooled; bounded work. The broad corpus is tests/fuzz."""

from __future__ import annotations

import json
import os
import re
import shlex
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from sgplan.cli import COMMANDS, cli
from sgplan.errors import EXIT_CODES, EXIT_INTERNAL, InputError
from sgplan.goals import And, Not, NormalFormTooLarge, Or, format_goal, to_cnf, visited
from sgplan.io import write_file_set
from sgplan.plan import FollowPath, Plan
from sgplan.problem import load_problem
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parents[1]
ALLEY = ROOT / "problems/alley.problem.json"


def sgplan(*args: str, cwd: Path = ROOT, stdin: bytes | None = None) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], cwd=cwd, input=stdin, capture_output=True, timeout=120)


# --- outputs -------------------------------------------------------------------------------
def test_dash_is_stdout_and_stdin_in_a_pipeline() -> None:
    gen = sgplan("generate", "grid", "--seed", "1", "-o", "-")
    assert gen.returncode == 0 and gen.stdout.startswith(b'{"format":"sgplan-scene/1"')
    info = sgplan("info", "-", "--json", stdin=gen.stdout)
    assert info.returncode == 0, info.stderr
    assert json.loads(info.stdout)["places"] == 100


def test_dev_null_stays_a_device_and_dev_full_fails(tmp_path: Path) -> None:
    r = sgplan("generate", "alley", "-o", "/dev/null")
    assert r.returncode == 0 and stat.S_ISCHR(os.stat("/dev/null").st_mode)
    r = sgplan("generate", "alley", "-o", "/dev/full")
    assert r.returncode == 2 and r.stderr.decode().strip() == "sgplan: error: /dev/full: No space left on device"


def test_symlink_output_writes_its_target(tmp_path: Path) -> None:
    (tmp_path / "link.json").symlink_to("target.json")
    r = CliRunner().invoke(cli, ["generate", "alley", "-o", str(tmp_path / "link.json")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "link.json").is_symlink()
    assert json.loads((tmp_path / "target.json").read_text())["name"] == "alley"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "target.json"]  # no temp file left


def test_failed_compile_keeps_the_old_set(tmp_path: Path) -> None:
    out = tmp_path / "pddl"
    assert CliRunner().invoke(cli, ["compile", str(ALLEY), "-o", str(out)]).exit_code == 0
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    r = CliRunner().invoke(cli, ["compile", str(ALLEY), "--goal", "(VisitedPlace NOPE)", "-o", str(out)])
    assert r.exit_code == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old


def test_file_set_is_written_in_full_before_any_rename(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_text("old a")
    (tmp_path / "b.txt").write_text("old b")
    with pytest.raises(TypeError):  # the second file cannot be written: nothing is replaced
        write_file_set(tmp_path, {"a.txt": b"new a", "b.txt": "not bytes"})  # type: ignore[dict-item]
    assert (tmp_path / "a.txt").read_text() == "old a" and (tmp_path / "b.txt").read_text() == "old b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
    write_file_set(tmp_path, {"a.txt": b"new a", "b.txt": b"new b"})
    assert (tmp_path / "a.txt").read_text() == "new a" and (tmp_path / "b.txt").read_text() == "new b"


def test_compile_to_an_empty_name_is_bad_input(tmp_path: Path) -> None:
    r = CliRunner().invoke(cli, ["compile", str(ALLEY), "-o", ""])
    assert r.exit_code == 2 and r.stderr.startswith("sgplan: error: ")


# --- exit codes and the error form ---------------------------------------------------------
def test_internal_errors_have_their_own_code() -> None:
    assert EXIT_INTERNAL not in (0, 1, 2, 3, 4, 5) and EXIT_CODES[1].startswith("plan invalid")
    readme = (ROOT / "README.md").read_text()
    table = dict(re.findall(r"^\| (\d) \| (.+) \|$", readme, flags=re.M))
    assert sorted(int(k) for k in table) == sorted(EXIT_CODES)
    assert "internal error" in table[str(EXIT_INTERNAL)] and "internal" not in table["1"]


def test_usage_errors_are_one_line() -> None:
    r = sgplan("validate", "plan.json")
    lines = r.stderr.decode().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("sgplan: error: Missing argument")
    assert "Usage:" not in r.stderr.decode() and "Try" not in r.stderr.decode()


def test_deep_json_and_huge_numbers_are_bad_input(tmp_path: Path) -> None:
    for text in ("[" * 10_000, "1" + "0" * 400, "9" * 5000, '{"x": 1e400}'):
        (tmp_path / "x.json").write_text(text)
        r = sgplan("info", str(tmp_path / "x.json"))
        assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, (text[:10], r.stderr)


# --- validate cannot be fooled ------------------------------------------------------------
TELEPORT = Plan(status="solved", motion=(FollowPath(((1.0, 1.0), (25.0, 7.0))),))


@pytest.mark.parametrize("tolerance", ["nan", "inf", "1e9", "-0.001", "0.011"])
def test_tolerance_outside_its_range_is_bad_input(tolerance: str, tmp_path: Path) -> None:
    (tmp_path / "p.json").write_text(TELEPORT.to_json())
    r = CliRunner().invoke(cli, ["validate", str(tmp_path / "p.json"), str(ALLEY), "--tolerance", tolerance])
    assert r.exit_code == 2 and r.stderr.startswith("sgplan: error: Invalid value for '--tolerance'")
    with pytest.raises(InputError):
        verify_plan(TELEPORT, load_problem(ALLEY), tolerance=float(tolerance))


def test_teleport_is_invalid_at_the_largest_tolerance(tmp_path: Path) -> None:
    (tmp_path / "p.json").write_text(TELEPORT.to_json())
    r = CliRunner().invoke(cli, ["validate", str(tmp_path / "p.json"), str(ALLEY), "--tolerance", "0.01"])
    assert r.exit_code == 1 and "leaves traversable space" in r.stderr


def test_a_solved_plan_validates_once_written(tmp_path: Path) -> None:
    r = CliRunner().invoke(cli, ["solve", str(ALLEY), "-o", str(tmp_path / "plan.json")])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(cli, ["validate", str(tmp_path / "plan.json"), str(ALLEY), "--tolerance", "0"])
    assert r.exit_code == 0, r.output


# --- pictures -------------------------------------------------------------------------------
def test_names_in_pictures_are_plain_text(tmp_path: Path) -> None:
    scene = json.loads((ROOT / "problems/scenes/alley.scene.json").read_text())
    scene["name"] = "$\\frac{$"
    scene["places"][0]["terrain"] = "$x^$"
    (tmp_path / "s.json").write_text(json.dumps(scene))
    r = CliRunner().invoke(cli, ["show", str(tmp_path / "s.json"), "-o", str(tmp_path / "s.png"), "--title", "$\\sqrt{$"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "s.png").read_bytes().startswith(b"\x89PNG")


# --- bounded work -------------------------------------------------------------------------
def test_a_34_term_dnf_hits_the_work_limit_and_still_compiles() -> None:
    """The CNF of 34 three-literal terms is too large: the bounded conversion says so, and the
    compiler falls back to entailed literals (how long that takes: scripts/bench_normal_forms.py)."""
    places = [f"P{i}" for i in range(1, 37)]
    terms = [And(tuple(visited(places[(3 * i + j) % 36]) if (i + j) % 2 else Not(visited(places[(5 * i + j) % 36]))
                       for j in range(3))) for i in range(34)]
    goal = Or(tuple(terms))
    with pytest.raises(NormalFormTooLarge, match="normal form"):
        to_cnf(goal, limit=20_000)
    r = CliRunner().invoke(cli, ["compile", str(ALLEY), "--goal", format_goal(goal), "-o", "-"])
    assert r.exit_code == 0, r.output


def test_goal_sampling_is_bounded() -> None:
    r = CliRunner().invoke(cli, ["goal", str(ALLEY), "-n", "100000000"])
    assert r.exit_code == 2 and "1<=x<=1000" in r.stderr


@pytest.mark.slow
def test_time_limit_holds_with_many_samples() -> None:
    t = time.perf_counter()
    r = sgplan("solve", "problems/city.problem.json", "--samples", "100", "--time-limit", "5", "-o", "/dev/null")
    assert r.returncode in (0, 4), r.stderr
    assert time.perf_counter() - t < 5 + 15  # + loading the city and starting Python on a shared machine


# --- help -----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(COMMANDS))
def test_help_ends_with_an_example_on_shipped_files(name: str) -> None:
    r = CliRunner().invoke(cli, [name, "--help"])
    lines = r.output.rstrip().splitlines()
    i = max(k for k, line in enumerate(lines) if line.strip() == "Example:")
    examples = [line.strip() for line in lines[i + 1:]]
    assert examples and all(e.startswith("sgplan ") or " | sgplan " in e for e in examples)  # a pipeline into sgplan too
    for e in examples:
        for part in e.split(" | "):
            for word in shlex.split(part):
                if "/" in word and not word.startswith(("(", "{")):
                    assert (ROOT / word).is_file(), f"{name}: {word} is not shipped"


@pytest.mark.parametrize("attr,value", [("distance", 1e300), ("position", [1e308, 1e308, 0.0])])
def test_hydra_numbers_out_of_range_are_bad_input(attr: str, value: object, tmp_path: Path) -> None:
    doc = json.loads((ROOT / "tests/data/real/mp3d_x8F5xyUWy9e_places3d.json").read_text())
    node = next(n for n in doc["nodes"] if "distance" in n.get("attributes", {}))
    node["attributes"][attr] = value
    (tmp_path / "h.json").write_text(json.dumps(doc))
    r = CliRunner().invoke(cli, ["show", str(tmp_path / "h.json"), "-o", str(tmp_path / "h.png")])
    assert r.exit_code == 2 and re.search("out.of.range", r.stderr)
    assert r.stderr.count("\n") == 1
    assert not (tmp_path / "h.png").exists()


def test_unreadable_spark_dsg_file_is_bad_input(tmp_path: Path) -> None:
    (tmp_path / "g.sparkdsg").write_bytes(b"not a scene graph")
    r = CliRunner().invoke(cli, ["info", str(tmp_path / "g.sparkdsg")])
    assert r.exit_code == 2 and r.stderr.startswith("sgplan: error: ") and "cannot read scene graph" in r.stderr
