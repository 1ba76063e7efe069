"""`sgplan bench report` piped, as in `sgplan bench report > report.md`: every number of every
table printed whole, in each `--format`. The rows are the shipped full-size results
(docs/bench/trials.csv), loaded into a results database."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sgplan.bench.db import COLUMNS, ResultsDB
from sgplan.bench.report import Table, _fmt, summary

ROOT = Path(__file__).resolve().parents[1]
_TYPES = {"INTEGER": int, "REAL": float}


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("report") / "bench.sqlite"
    results = ResultsDB(path)
    with (ROOT / "docs" / "bench" / "trials.csv").open() as f:
        for row in csv.DictReader(f):
            results.insert({c: None if v == "" else _TYPES.get(COLUMNS[c].split()[0], str)(v) for c, v in row.items()})
    return path


def _tables(db: Path) -> list[Table]:
    return [t for t in summary(ResultsDB(db).rows()) if isinstance(t, Table)]


def _report(db: Path, *args: str) -> str:
    """stdout of the command with stdout a pipe, in a 60-column environment."""
    env = {**os.environ, "COLUMNS": "60"}
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", "bench", "report", "--db", str(db), *args],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=120, check=False)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "…" not in r.stdout
    return r.stdout


def test_the_shipped_results_have_wide_tables(db: Path) -> None:
    tables = _tables(db)
    assert {t.title.split(":")[0] for t in tables} == {"scale", "real", "complexity", "obstruction"}
    assert max(len(" | ".join(t.rows[0])) for t in tables) > 60  # wider than the environment


def test_piped_report_is_markdown_with_every_cell_whole(db: Path) -> None:
    lines = _report(db).splitlines()
    for t in _tables(db):
        at = lines.index(f"### {t.title}")
        header, _rule, *body = lines[at + 2: at + 4 + len(t.rows)]
        assert header == "| " + " | ".join(t.rows[0]) + " |"
        for line, row in zip(body, t.rows):
            assert line.strip("| ").split(" | ") == [_fmt(v) for v in row.values()]


def test_csv_report_has_every_value_unrounded(db: Path) -> None:
    blocks = [b for b in _report(db, "--format", "csv").split("\n\n") if not b.startswith("note")]
    tables = _tables(db)
    assert len(blocks) == len(tables)
    for block, t in zip(blocks, tables):
        header, *body = list(csv.reader(block.splitlines()))
        assert header == ["table", *t.rows[0]]
        for cells, row in zip(body, t.rows, strict=True):
            assert cells[0] == t.title
            for cell, v in zip(cells[1:], row.values(), strict=True):
                assert cell == ("" if v is None else str(v))
                if isinstance(v, float):
                    assert float(cell) == v


def test_table_format_in_a_narrow_pipe_cuts_no_number(db: Path) -> None:
    out = _report(db, "--format", "table")
    cells = {c.strip() for line in out.splitlines() for c in line.split("│")}
    for t in _tables(db):
        for row in t.rows:
            assert {_fmt(v) for v in row.values()} <= cells, row
