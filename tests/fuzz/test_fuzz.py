"""Fuzz suite: every command against the generated corpus of hostile inputs (corpus.py), run as a
user runs it (click's CliRunner in-process; subprocesses where a hang would block the test run).

Each case asserts: the documented exit code; exactly one line on stderr, starting
`sgplan: error:`; no traceback; no hang (a per-case alarm); no output changed or left behind
(the working directory is identical afterwards, sentinel outputs byte for byte); no temporary
folder left. The slow part adds random structural mutations of the three formats (hypothesis).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from corpus import BAD_INPUT, Case, build
from sgplan.cli import cli

ROOT = Path(__file__).resolve().parents[2]
SCENE = json.loads((ROOT / "problems/scenes/alley.scene.json").read_text())
PROBLEM = {**json.loads((ROOT / "problems/alley.problem.json").read_text()), "scene": "scene.json"}
CASE_SECONDS = 30
SENTINELS = {"out.json": b"old output\n", "outdir/domain.pddl": b"old domain\n", "outdir/problem.pddl": b"old problem\n",
             "outdir/symbols.json": b"old symbols\n", "setdir/domain.pddl": b"old domain\n", "setdir/symbols.json": b"old symbols\n",
             "old.ply": b"old mesh\n"}


@pytest.fixture(scope="module")
def solved_plan(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A real plan for the alley problem (Fast Downward, refinement, verification)."""
    d = tmp_path_factory.mktemp("plan")
    (d / "scene.json").write_text(json.dumps(SCENE))
    (d / "problem.json").write_text(json.dumps(PROBLEM))
    r = CliRunner().invoke(cli, ["solve", str(d / "problem.json"), "-o", str(d / "plan.json")])
    assert r.exit_code == 0, r.output
    return json.loads((d / "plan.json").read_text())


CASES = build(SCENE, PROBLEM, {"format": "sgplan-plan/1", "status": "solved", "actions": [], "motion": []})


def _workdir(d: Path, plan: dict[str, Any]) -> dict[str, str]:
    """The files every case may name, and the placeholder map."""
    (d / "scene.json").write_text(json.dumps(SCENE))
    (d / "problem.json").write_text(json.dumps(PROBLEM))
    (d / "plan.json").write_text(json.dumps(plan))
    (d / "dir").mkdir()
    (d / "outdir").mkdir()
    (d / "setdir" / "problem.pddl").mkdir(parents=True)  # one target of the set cannot be replaced
    for name, data in SENTINELS.items():
        (d / name).write_bytes(data)
    os.symlink("loop.json", d / "loop.json")
    return {"scene": "scene.json", "problem": "problem.json", "plan": "plan.json", "bad": "bad.json", "out": "out.json",
            "outdir": "outdir", "dir": "dir", "loop": "loop.json", "nul": "a\0b.json", "missing": "missing.json",
            "zero": "/dev/zero", "under_file": "out.json/x.json", "sparkdsg_missing": "missing.sparkdsg",
            "setdir": "setdir", "mesh": "old.ply"}


def _snapshot(d: Path) -> dict[str, bytes | str]:
    out: dict[str, bytes | str] = {}
    for p in sorted(d.rglob("*")):
        rel = str(p.relative_to(d))
        if p.is_symlink():
            out[rel] = "->" + os.readlink(p)
        else:
            out[rel] = p.read_bytes() if p.is_file() else "dir" if p.is_dir() else "special"  # never open a FIFO
    return out


@contextlib.contextmanager
def _alarm(seconds: int) -> Iterator[None]:
    def fire(signum: int, frame: Any) -> None:
        raise TimeoutError(f"case took more than {seconds} s (a hang)")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run_case(case: Case, d: Path, plan: dict[str, Any], monkeypatch: pytest.MonkeyPatch) -> None:
    names = _workdir(d, plan)
    if case.document is not None:
        (d / "bad.json").write_bytes(case.document)
    tmp = d.parent / f"{d.name}-tmp"
    tmp.mkdir()
    monkeypatch.chdir(d)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    before = _snapshot(d)
    args = [a.format(**names) if "{" in a and not a.startswith("(") else a for a in case.args]
    with _alarm(CASE_SECONDS):
        r = CliRunner().invoke(cli, args, input=case.stdin)
    assert r.exit_code == case.code, f"{case.name}: exit {r.exit_code}, stderr {r.stderr!r}"
    assert r.exception is None or isinstance(r.exception, SystemExit), f"{case.name}: {r.exception!r}"
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sgplan: error: "), f"{case.name}: stderr {r.stderr!r}"
    assert "Traceback" not in r.stdout + r.stderr
    assert _snapshot(d) == before, f"{case.name}: the working directory changed"
    assert not list(tmp.iterdir()), f"{case.name}: left {list(tmp.iterdir())}"


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_corpus_case(case: Case, solved_plan: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "w"
    d.mkdir()
    run_case(case, d, solved_plan, monkeypatch)


def test_corpus_size() -> None:
    assert len(CASES) >= 500
    assert len({c.name for c in CASES}) == len(CASES)  # names are unique, so failures are findable


# --- cases that need a real process: a FIFO would block an in-process run forever ------------
FIFO_LINES = [
    ["info", "fifo.json"],
    ["show", "fifo.json", "-o", "out.png"],
    ["validate", "fifo.json", "problem.json"],
    ["solve", "fifo-problem.json", "-o", "out.json"],
    ["solve", "problem.json", "--goals", "fifo.json", "-o", "out.json"],
    ["compile", "fifo-problem.json", "-o", "outdir"],
]


@pytest.mark.parametrize("line", FIFO_LINES, ids=[" ".join(x) for x in FIFO_LINES])
def test_fifo_input_is_bad_input_not_a_hang(line: list[str], tmp_path: Path, solved_plan: dict[str, Any]) -> None:
    _workdir(tmp_path, solved_plan)
    os.mkfifo(tmp_path / "fifo.json")
    (tmp_path / "fifo-problem.json").write_text(json.dumps({**PROBLEM, "scene": "fifo.json"}))
    before = _snapshot(tmp_path)
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", *line], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == BAD_INPUT
    assert r.stderr.splitlines() == [r.stderr.strip()] and "is a FIFO, not a regular file" in r.stderr
    assert _snapshot(tmp_path) == before


# --- the slow corpus: random mutations of the three formats ---------------------------------
LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**40, 10**40), st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=8), st.lists(st.integers(-3, 3), max_size=3), st.just([[0, 0], [1, 0]]), st.just({}),
    st.just("(VisitedPlace NOPE)"), st.just("/dev/zero"), st.just("loop.json"),
)


@st.composite
def mutated(draw: Any, doc: Any, depth: int = 0) -> Any:
    if isinstance(doc, dict) and doc and depth < 6 and draw(st.integers(0, 5)):
        key = draw(st.sampled_from(sorted(doc)))
        return {**doc, key: draw(mutated(doc[key], depth + 1))}
    if isinstance(doc, list) and doc and depth < 6 and draw(st.integers(0, 5)):
        i = draw(st.integers(0, len(doc) - 1))
        return [*doc[:i], draw(mutated(doc[i], depth + 1)), *doc[i + 1:]]
    return draw(LEAVES)


def _random_case(role: str, doc: Any) -> Case:
    args = {"scene": ("info", "{bad}"), "problem": ("compile", "{bad}", "-o", "{outdir}"),
            "plan": ("validate", "{bad}", "{problem}")}[role]
    return Case(f"random-{role}", args, BAD_INPUT, document=json.dumps(doc).encode())


@pytest.mark.slow
@pytest.mark.parametrize("role", ["scene", "problem", "plan"])
@settings(max_examples=1000, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_random_mutations(role: str, data: Any, solved_plan: dict[str, Any], tmp_path: Path,
                          monkeypatch: pytest.MonkeyPatch) -> None:
    """A mutated document is accepted (0; `validate`: 0 or 1) or rejected as bad input (2),
    always in sgplan's one-line form; never an internal error, a traceback or a hang."""
    base = {"scene": SCENE, "problem": PROBLEM, "plan": solved_plan}[role]
    case = _random_case(role, data.draw(mutated(base)))
    d = Path(tempfile.mkdtemp(dir=tmp_path)) / "w"
    d.mkdir()
    try:
        with monkeypatch.context() as m:
            run_case(case, d, solved_plan, m)
    except AssertionError as e:
        # A harmless mutation (exit 0) or, for a plan, an invalid one (exit 1): documented answers.
        if not ("exit 0," in str(e) or (role == "plan" and "exit 1," in str(e))):
            raise
    finally:
        shutil.rmtree(d.parent, ignore_errors=True)
