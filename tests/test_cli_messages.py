"""What a new user reads: missing output directories, help texts that say what is written,
one error-line format (Ctrl-C included), a refusal said once, failing batch lines named, and
suggestions for mistyped ids, labels and predicates. Every test runs `sgplan` as a user does
(a subprocess, from a copy of the shipped files)."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sgplan.scene.generators import KINDS

ROOT = Path(__file__).resolve().parents[1]
B45 = "problems/scenes/b45_mesh_places.json"


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the shipped problems and scenes: a run writes nothing into the repository."""
    d = tmp_path_factory.mktemp("shipped")
    shutil.copytree(ROOT / "problems", d / "problems")
    return d


def sgplan(cwd: Path, *args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", *args], capture_output=True, text=True, cwd=cwd,
                          input=stdin, timeout=300)


def error_lines(r: subprocess.CompletedProcess[str]) -> list[str]:
    return [line for line in r.stderr.splitlines() if line.startswith("sgplan: error: ")]


# --- outputs in a directory that does not exist ------------------------------------------------
# Every help example's outputs are moved into a missing directory by tests/test_help_examples.py;
# these are the outputs no help example names.
MISSING = {
    "generate --mesh": ["generate", "office", "-o", "office.json", "--mesh", "nodir/walls.ply"],
    "bench run --maps-dir": ["bench", "run", "scale", "--quick", "--db", "b.sqlite", "--maps-dir", "nodir/maps"],
    "solve --goals -o": ["solve", "problems/alley.problem.json", "--goals", "problems/alley.goals.jsonl", "-o", "nodir/out.jsonl"],
}


@pytest.mark.parametrize("args", MISSING.values(), ids=MISSING.keys())
def test_an_output_in_a_missing_directory_is_exit_2_naming_it_before_any_work(tmp_path: Path, shipped: Path, args: list[str]) -> None:
    shutil.copytree(shipped / "problems", tmp_path / "problems")
    before = sorted(p.name for p in tmp_path.iterdir())
    r = sgplan(tmp_path, *args)
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == [next(line for line in r.stderr.splitlines() if line.startswith("sgplan: error: "))]
    assert "directory nodir does not exist" in r.stderr and "nodir/" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing made: no nodir, no plan, no database


def test_compile_makes_its_directory_but_not_its_parents(tmp_path: Path, shipped: Path) -> None:
    r = sgplan(shipped, "compile", "problems/alley.problem.json", "-o", str(tmp_path / "pddl"))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "pddl").iterdir()) == ["domain.pddl", "problem.pddl", "symbols.json"]
    r = sgplan(shipped, "compile", "problems/alley.problem.json", "-o", str(tmp_path / "a" / "b"))
    assert r.returncode == 2 and not (tmp_path / "a").exists()
    assert error_lines(r) == [f"sgplan: error: {tmp_path / 'a' / 'b'}: directory {tmp_path / 'a'} does not exist"]


def test_an_output_under_a_file_is_exit_2(tmp_path: Path, shipped: Path) -> None:
    (tmp_path / "plan.json").write_text("{}")
    r = sgplan(shipped, "solve", "problems/alley.problem.json", "-o", str(tmp_path / "plan.json" / "x.json"))
    assert r.returncode == 2
    assert error_lines(r) == [f"sgplan: error: {tmp_path / 'plan.json' / 'x.json'}: {tmp_path / 'plan.json'} is not a directory"]


def test_bench_report_makes_its_plots_directory_but_not_its_parents(tmp_path: Path) -> None:
    from sgplan.bench.db import ResultsDB

    ResultsDB(tmp_path / "b.sqlite")
    r = sgplan(tmp_path, "bench", "report", "--db", "b.sqlite", "--csv", "t.csv", "--plots", "no/figs")
    assert r.returncode == 2 and "directory no does not exist" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith("b.sqlite")) == []


# --- help texts that say what is written ------------------------------------------------------
def test_solve_help_says_only_o_writes_and_solve_without_o_writes_nothing(tmp_path: Path, shipped: Path) -> None:
    text = " ".join(sgplan(shipped, "solve", "--help").stdout.split())
    assert "written in every case" not in text and "Without -o nothing is written" in text
    shutil.copytree(shipped / "problems", tmp_path / "problems")
    r = sgplan(tmp_path, "solve", "problems/alley.problem.json")
    assert r.returncode == 0 and "wrote" not in r.stderr and "nothing written (-o FILE saves the plan)" in " ".join(r.stderr.split())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["problems"]


def test_the_top_level_help_lists_every_kind_generate_makes(shipped: Path) -> None:
    line = next(line for line in sgplan(shipped, "--help").stdout.splitlines() if line.strip().startswith("generate"))
    assert all(kind in line for kind in KINDS), line


def test_info_help_near_example_lists_objects(shipped: Path) -> None:
    help_text = sgplan(shipped, "info", "--help").stdout
    example = next(line.strip() for line in help_text.splitlines() if "--near" in line and line.strip().startswith("sgplan "))
    r = sgplan(shipped, *example.split()[1:], "--json")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert rows and all(row["distance"] <= 3 for row in rows)


# --- one error-line format, Ctrl-C included ------------------------------------------------------
def test_ctrl_c_is_one_error_line_and_exit_130(shipped: Path) -> None:
    # Ctrl-C as at a terminal, also when the tests run in the background (which ignores SIGINT)
    proc = subprocess.Popen([sys.executable, "-m", "sgplan.cli", "solve", "problems/alley.problem.json", "--goals", "-", "-o", "-"],
                            cwd=shipped, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert proc.stdin is not None and proc.stdout is not None
        proc.stdin.write('{"goal": "(VisitedPlace P6)"}\n')
        proc.stdin.flush()
        assert json.loads(proc.stdout.readline())["status"] == "solved"  # the batch now waits for its next line
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130
    assert err.splitlines()[-1] == "sgplan: error: interrupted by SIGINT (Ctrl-C)"
    assert "Traceback" not in err


def test_the_signals_table_names_sigint() -> None:
    signals = (ROOT / "docs" / "cli.md").read_text().split("## Signals", 1)[1].split("\n## ", 1)[0]
    assert "SIGINT" in signals and "130" in signals and "sgplan: error: interrupted by SIGINT (Ctrl-C)" in signals


# --- a refusal said once; the summary names every file ------------------------------------------
def test_an_infeasible_solve_says_its_reason_once_and_names_both_files(tmp_path: Path, shipped: Path) -> None:
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    r = sgplan(shipped, "solve", B45, "--start", "P3095", "--goal", "(ObjectAtPlace O27 P1424)", "-o", str(out), "--png", str(png))
    assert r.returncode == 5
    assert r.stderr.count("O27 cannot be moved") == 1, r.stderr
    assert any(line.endswith(f"; wrote {out} and {png}") for line in r.stderr.splitlines()), r.stderr
    assert error_lines(r) == [r.stderr.splitlines()[-1]] and out.is_file() and png.is_file()


def test_a_refusal_with_reasons_of_its_own_lists_each_once_under_the_error_line(tmp_path: Path, shipped: Path) -> None:
    # two clauses, each cut off by the avoided alley: the message sums them up, a reason each
    goal = "(or (and (VisitedPlace P36) (not (VisitedPlace P20))) (and (VisitedPlace P35) (not (VisitedPlace P20))))"
    r = sgplan(shipped, "solve", "problems/alley.problem.json", "--goal", goal, "--suspicious", "", "-o", str(tmp_path / "p.json"))
    assert r.returncode == 5
    lines = r.stderr.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("sgplan: error: no plan: no goal clause can hold"))
    assert lines[at + 1:] == ["  cut: clause 0: the avoided P20 separate the start from P36",
                              "  cut: clause 1: the avoided P20 separate the start from P35"]
    assert not any("separate" in line for line in lines[:at])  # nothing said before the error line


# --- batch: the failing lines named on stderr ---------------------------------------------------
def test_a_batch_names_each_failing_line_and_its_reason_on_stderr(tmp_path: Path, shipped: Path) -> None:
    goals = tmp_path / "goals.jsonl"
    goals.write_text('{"goal": "(VisitedPlace P6)"}\nnot json\n{"id": "far", "goal": "(VisitedPlace P99)"}\n')
    r = sgplan(shipped, "solve", "problems/alley.problem.json", "--goals", str(goals), "-o", str(tmp_path / "out.jsonl"))
    assert r.returncode == 2
    lines = r.stderr.splitlines()
    assert any(line.startswith("line 2: error: malformed JSON") for line in lines), r.stderr
    assert any(line.startswith('line 3 (id "far"): error: unknown place id \'P99\'') for line in lines), r.stderr
    assert not any(line.startswith("line 1") for line in lines)
    assert len((tmp_path / "out.jsonl").read_text().splitlines()) == 3


# --- suggestions ---------------------------------------------------------------------------------
@pytest.mark.parametrize("goal, expected", [
    ("(VisitedPlace P66)", "unknown place id 'P66' in (VisitedPlace P66) (nearest place ids: P6, P16, P26)"),
    ("(VisitedPlace O0)", "unknown place id 'O0' in (VisitedPlace O0) (it is an object id; nearest place ids: P0, P1, P2)"),
    ("(VisitedPlac P6)", "unknown predicate 'VisitedPlac' at position 2 (did you mean VisitedPlace? known: VisitedPlace, Safe, "
                         "ObjectAtPlace, Reported, VisitedRegion, ObjectInRegion, and, or, not, imply, exists, forall)"),
])
def test_a_mistyped_name_gets_the_nearest_ones(shipped: Path, goal: str, expected: str) -> None:
    r = sgplan(shipped, "solve", "problems/alley.problem.json", "--goal", goal)
    assert r.returncode == 2
    assert error_lines(r)[0].endswith(expected), r.stderr


def test_a_mistyped_label_among_many_gets_the_nearest_labels(shipped: Path) -> None:
    mp3d = str(ROOT / "tests" / "data" / "real" / "mp3d_x8F5xyUWy9e_places3d.json")  # 16 object labels
    r = sgplan(shipped, "solve", mp3d, "--start", "0,0", "--goal", "(exists (?o - clas_3) (Safe ?o))")
    assert r.returncode == 2
    assert error_lines(r)[0].endswith("(16 object labels; nearest: class_3, class_23, class_30)"), r.stderr


def test_a_mistyped_start_id_gets_the_nearest_ids(shipped: Path) -> None:
    r = sgplan(shipped, "solve", "problems/alley.problem.json", "--start", "P666")
    assert r.returncode == 2
    assert error_lines(r) == ["sgplan: error: --start: expected X,Y or a place or object id, got 'P666'; nearest place and object ids: P6, P16, P26"]


def test_a_hydra_file_with_another_extension_is_one_message_quoted_once(tmp_path: Path) -> None:
    shutil.copy(ROOT / "tests" / "data" / "real" / "uhumans_apartment_places3d.json", tmp_path / "apartment.txt")
    r = sgplan(tmp_path, "info", "apartment.txt")
    assert r.returncode == 2
    assert error_lines(r) == ["sgplan: error: apartment.txt: a Hydra JSON scene graph must be named *.json "
                              "(spark_dsg reads it by its extension); rename it"]


# --- the edit distance behind the suggestions ----------------------------------------------------
def _levenshtein(a: str, b: str) -> int:
    row = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        prev, row[0] = row[:], i
        for j, cb in enumerate(b, 1):
            row[j] = min(prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (ca != cb))
    return row[-1]


names = st.text(alphabet="aAbP1é_", max_size=8)


@given(word=names, candidates=st.lists(names, min_size=1, max_size=12))
def test_edit_distances_are_the_levenshtein_distances(word: str, candidates: list[str]) -> None:
    from sgplan.suggest import edit_distances

    got = edit_distances(word, candidates).tolist()
    assert got == [_levenshtein(word.casefold(), c.casefold()) for c in candidates]


def test_every_command_has_its_row_in_the_readme_and_in_cli_md() -> None:
    from sgplan.cli import COMMANDS

    for page in (ROOT / "README.md", ROOT / "docs" / "cli.md"):
        text = page.read_text()
        assert [c for c in COMMANDS if f"| `sgplan {c}" not in text] == [], page.name
