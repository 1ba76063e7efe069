"""`sgplan bench` runs real solves in worker processes and keeps every record."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_office_records_each_run_and_a_summary(tmp_path: Path) -> None:
    results = tmp_path / "results"
    r = subprocess.run(
        [sys.executable, "-m", "sgplan.cli", "bench", "office", "--goals", "1", "--results", str(results),
         "--plot", str(tmp_path / "times.png")],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    (out,) = results.glob("office-*.jsonl")
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    runs, summary = lines[:-1], lines[-1]["summary"]
    assert {x["encoding"] for x in runs} == {"relaxed", "direct"}
    assert all(x["status"] == "solved" for x in runs)
    # The relaxed task keeps a handful of places; the direct one keeps the whole office.
    rel = next(x for x in runs if x["encoding"] == "relaxed")
    dire = next(x for x in runs if x["encoding"] == "direct")
    assert rel["kept_places"] < 12 < dire["kept_places"]
    assert summary["relaxed"]["solved"] == 1 and summary["direct_over_relaxed"] > 1
    assert (tmp_path / "times.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_never_overwrites_earlier_results(tmp_path: Path) -> None:
    results = tmp_path / "results"
    results.mkdir()
    keep = results / "office-20000101-000000.jsonl"
    keep.write_text('{"earlier": true}\n')
    r = subprocess.run(
        [sys.executable, "-m", "sgplan.cli", "bench", "office", "--goals", "1", "--encodings", "relaxed", "--results", str(results)],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert keep.read_text() == '{"earlier": true}\n'
    assert len(list(results.glob("office-*.jsonl"))) == 2
