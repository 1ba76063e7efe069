"""Every example of README.md and docs/*.md runs on its own, as written (`doc_examples` says how
blocks are found, marked and run), and this test fails when one breaks."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from doc_examples import (
    FENCE, NOT_RUN_ALLOWED, ROOT, SLOW_TIMEOUT_S, TIMEOUT_S, Example, all_examples, digest, examples_of, fresh_copy, pages,
    run_example,
)


def _params() -> list[object]:
    out = []
    for e in all_examples():
        marks = [pytest.mark.slow] if e.slow else []
        if e.not_run:
            marks.append(pytest.mark.skip(reason=f"not runnable here: {e.not_run}"))
        out.append(pytest.param(e, id=e.id, marks=marks))
    return out


@pytest.mark.parametrize("example", _params())
def test_every_doc_example_runs_as_written(example: Example, tmp_path: Path) -> None:
    digests = fresh_copy(tmp_path)
    failure = run_example(example, tmp_path, digests, SLOW_TIMEOUT_S if example.slow else TIMEOUT_S)
    assert failure is None, failure


# --- the rules the pages follow --------------------------------------------------------------------
def test_every_fenced_block_names_its_language() -> None:
    bare = []
    for p in pages():
        inside = False
        for n, line in enumerate(p.read_text().splitlines(), 1):
            if line.startswith("```"):
                if not inside and not FENCE.match(line).group(1):  # type: ignore[union-attr]
                    bare.append(f"{p.relative_to(ROOT)}:{n}")
                inside = not inside
    assert bare == [], f"tag these blocks: sh/python are run, text/json/pddl are not: {bare}"


def test_few_examples_are_marked_not_runnable_and_each_says_why() -> None:
    skipped = [e for e in all_examples() if "not run" in e.marker]
    assert all(e.not_run for e in skipped), [e.id for e in skipped if not e.not_run]
    assert len(skipped) <= NOT_RUN_ALLOWED, [f"{e.id}: {e.not_run}" for e in skipped]


def test_every_documented_solve_saves_what_it_shows() -> None:
    """A `sgplan solve` example with a shipped file (in a block or a code span) writes with -o."""
    unsaved = []
    for p in pages():
        text = p.read_text()
        spans = re.findall(r"`(sgplan solve problems/[^`]+)`", text)
        spans += [line.strip() for e in examples_of(text, "") for line in e.code.splitlines() if "sgplan solve " in line]
        unsaved += [f"{p.relative_to(ROOT)}: {s}" for s in spans if not re.search(r"(^|\s)-o\s", s)]
    assert unsaved == []


# --- the test fails when an example breaks ---------------------------------------------------------
BROKEN_PAGE = '''# A page with examples

    sgplan info problems/alley.problem.json
    sgplan solve problems/alley.problem.json --goal '(VisitedPlace Nowhere)' -o plan.json

```python
print(result.plan)
```

<!-- example: exit 0,1 -->
```sh
python -c "import sys; sys.exit(1)"
```

```sh
sgplan generate grid --seed 7 -o problems/scenes/grid10.scene.json
```

<!-- example: overwrites problems/scenes -->
```sh
sgplan generate grid --seed 8 -o problems/scenes/grid10.scene.json
```

```console
$ sgplan info problems/alley.problem.json --json
{"places": ...}
```
'''


def test_the_doc_examples_test_fails_when_an_example_breaks(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "broken.md").write_text(BROKEN_PAGE)
    found = examples_of(BROKEN_PAGE, "docs/broken.md")
    assert [(e.line, e.lang) for e in found] == [(3, "sh"), (7, "python"), (12, "sh"), (16, "sh"), (21, "sh"), (25, "sh")]
    copy = tmp_path / "copy"
    copy.mkdir()
    digests = fresh_copy(copy)
    results = []
    for e in found:  # each judged against the files as the blocks before it left them
        results.append(run_example(e, copy, {n: digest(copy / n) for n in digests}))
    unknown, name_error, silent, overwrite, said, console = results
    assert unknown is not None and "exit 2" in unknown and "unknown place id 'Nowhere'" in unknown
    assert name_error is not None and "NameError" in name_error
    assert silent is not None and "without a line on stderr" in silent
    assert overwrite is not None and "problems/scenes/grid10.scene.json" in overwrite
    assert said is None  # its marker says it rewrites that file
    assert console is None


def test_bench_decided_says_which_target_a_scene_missed() -> None:
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import bench_decided
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    missed = {"decided_pct": 96.7, "invalid": 0, "infeasible_unexplained": 1, "infeasible_solved_direct": 0}
    assert bench_decided.shortfalls(missed) == ["96.7% decided (target 97%)", "1 infeasible unexplained"]
    assert bench_decided.shortfalls({**missed, "decided_pct": 100.0, "infeasible_unexplained": 0}) == []


def test_bench_decided_below_its_target_exits_1_with_a_line_saying_why() -> None:
    import subprocess

    # 1 ms per solve: every goal times out (a planner call alone takes longer), so mp3d decides 0% of its 3
    r = subprocess.run([sys.executable, "scripts/bench_decided.py", "--goals", "3", "--scenes", "mp3d", "--direct-limit", "0",
                        "--time-limit", "0.001"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 1
    assert r.stderr.splitlines() == ["bench_decided: below target: mp3d: 0.0% decided (target 97%)"]

