"""The example every command's --help ends with runs as written, from a fresh copy of the
shipped files (`doc_examples.run_example`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from doc_examples import SLOW_TIMEOUT_S, TIMEOUT_S, Example, fresh_copy, run_example

# minutes each: a quick bench suite; diff's two generated cities (86 s at load 10, 2026-12-24)
SLOW_HELP = {"bench", "bench run", "bench report", "diff"}


def help_examples() -> list[Example]:
    """One block per command: the lines under its help's `Example:`, run in order."""
    import click

    from sgplan.cli import cli

    ctx = click.Context(cli)
    out = []
    stack = [(name, cli.get_command(ctx, name)) for name in cli.list_commands(ctx)]
    while stack:
        name, cmd = stack.pop(0)
        if isinstance(cmd, click.Group):
            stack += [(f"{name} {sub}", c) for sub, c in cmd.commands.items()]
        lines = (cmd.epilog or "").split("Example:", 1)[1:] if cmd is not None else []
        code = "".join(f"{line.strip()}\n" for line in "".join(lines).splitlines() if line.strip())
        if code:
            out.append(Example(f"sgplan {name} --help", 0, "sh", code, "slow" if name in SLOW_HELP else ""))
    return out


def test_every_command_has_a_help_example() -> None:
    from sgplan.cli import COMMANDS

    assert {e.page.split()[1] for e in help_examples()} >= set(COMMANDS)


@pytest.mark.parametrize("example", [pytest.param(e, id=e.page, marks=[pytest.mark.slow] if e.slow else [])
                                     for e in help_examples()])
def test_every_help_example_runs_as_written(example: Example, tmp_path: Path) -> None:
    digests = fresh_copy(tmp_path)
    assert run_example(example, tmp_path, digests, SLOW_TIMEOUT_S if example.slow else TIMEOUT_S) is None


OUTPUT_OPTIONS = ("-o", "--output", "--png", "--mesh", "--csv", "--plots", "--db")


def _output_cases() -> list[tuple[str, str]]:
    """(command, its help example with one output moved into a missing directory), for every
    example line that writes a file: new commands are covered by their own examples."""
    cases = []
    for e in help_examples():
        for line in e.code.splitlines():
            words = line.split()
            if "|" in words or "&&" in words:
                continue
            for i, w in enumerate(words[:-1]):
                if w in OUTPUT_OPTIONS and words[i + 1] != "-" and not (w == "--db" and words[1:3] != ["bench", "run"]):
                    moved = [*words[:i + 1], f"nodir/{words[i + 1]}", *words[i + 2:]]
                    cases.append((e.page, " ".join(moved)))
    return cases


@pytest.mark.parametrize("page, line", _output_cases(), ids=[c[1] for c in _output_cases()])
def test_every_help_example_refuses_an_output_in_a_missing_directory(page: str, line: str, tmp_path: Path) -> None:
    import shlex
    import subprocess
    import sys

    fresh_copy(tmp_path)
    moved = next(w for w in shlex.split(line) if w.startswith("nodir/"))
    if line.startswith("sgplan bench report"):  # its input, made by the example's line before
        from sgplan.bench.db import ResultsDB

        ResultsDB(tmp_path / "bench.sqlite")
    before = _listing(tmp_path)
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", *shlex.split(line)[1:]], cwd=tmp_path, capture_output=True, text=True,
                       timeout=TIMEOUT_S)
    assert r.returncode == 2, (line, r.stderr)
    assert r.stderr.splitlines() == [f"sgplan: error: {moved}: directory nodir does not exist"], (line, r.stderr)
    assert _listing(tmp_path) == before  # nothing made: no nodir, no plan, no database


def _listing(d: Path) -> list[str]:
    """Every path under `d`, the results database's WAL files aside (sqlite makes and drops them)."""
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if not p.name.startswith("bench.sqlite-"))
