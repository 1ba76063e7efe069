"""`sgplan bench run SUITE --quick` and `sgplan bench report`, as users run them: real solves in
fresh processes, rows in the SQLite database, the CSV and the paper's figures; resume after
SIGKILL; the same rows through a Dask cluster as through local workers."""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sgplan.plan import plan_from_dict
from sgplan.problem import load_problem
from sgplan.verify import verify_plan

ROOT = Path(__file__).resolve().parents[1]
STATUSES = {"solved", "infeasible", "timeout", "memout", "crash", "error"}


def bench(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sgplan.cli", "bench", *args], capture_output=True, text=True, cwd=ROOT, timeout=timeout)


def rows(db: Path, suite: str | None = None) -> list[dict]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    sql = "SELECT * FROM trials" + (" WHERE suite = ?" if suite else "")
    return [dict(r) for r in con.execute(sql, (suite,) if suite else ())]


@pytest.fixture(scope="module")
def quick_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every suite's quick size in one database (the time limit keeps the obstruction suite's
    all-objects setting, which times out, short)."""
    db = tmp_path_factory.mktemp("bench") / "bench.sqlite"
    for suite, limit in (("scale", "60"), ("complexity", "60"), ("obstruction", "12"), ("real", "60")):
        r = bench("run", suite, "--quick", "--db", str(db), "--workers", "2", "--time-limit", limit)
        assert r.returncode == 0, r.stderr
    return db


def _check_plan(row: dict, maps: Path) -> None:
    """A solved row's plan is valid on the trial's own problem (start and goal of the trial)."""
    import dataclasses

    params = json.loads(row["params"])
    prob = load_problem(maps / f"{row['map']}.problem.json")
    robot = prob.robot if params["start"] is None else dataclasses.replace(prob.robot, start=(*params["start"], 0.0))
    prob = dataclasses.replace(prob, robot=robot, goal=row["goal"], suspicious=prob.suspicious if params["suspicious"] else {})
    verdict = verify_plan(plan_from_dict(json.loads(row["plan"])), prob)
    assert verdict.valid, verdict.violation


def test_scale_quick_compares_both_encodings_on_every_map(quick_db: Path) -> None:
    rs = rows(quick_db, "scale")
    assert {r["map"] for r in rs} == {"alley", "grid10", "office"}
    assert {(r["setting"], r["encoding"]) for r in rs} >= {("visit-avoid", "relaxed"), ("visit-avoid", "direct"),
                                                           ("inspection", "relaxed"), ("inspection", "direct")}
    assert all(r["status"] in STATUSES and r["sgplan_version"] and r["machine"] and r["peak_mb"] > 0 for r in rs)
    solved = [r for r in rs if r["status"] == "solved"]
    assert solved and all(r["exit_code"] == 0 and r["time_total"] > 0 and r["planner_calls"] >= 1 for r in solved)
    for r in solved:
        _check_plan(r, quick_db.parent / "bench-maps")
    # the relaxed task keeps a handful of places, the direct one the whole map
    office = {r["encoding"]: r for r in solved if r["map"] == "office" and r["setting"] == "visit-avoid"}
    assert office["relaxed"]["kept_places"] < 12 < office["direct"]["kept_places"]


def test_complexity_quick_records_goal_symbols_and_what_auto_chose(quick_db: Path) -> None:
    rs = rows(quick_db, "complexity")
    assert {r["encoding"] for r in rs} == {"relaxed", "direct", "auto"}
    assert {(r["clauses"], r["literals"]) for r in rs} == {(1, 5), (3, 5)}
    assert all(1 <= r["goal_symbols"] <= r["clauses"] * r["literals"] for r in rs)
    auto = [r for r in rs if r["encoding"] == "auto" and r["status"] == "solved"]
    assert auto and all(r["chosen_encoding"] in ("relaxed", "direct") for r in auto)


def test_obstruction_quick_needs_inspections_only_when_objects_are_suspicious(quick_db: Path) -> None:
    rs = rows(quick_db, "obstruction")
    by = {s: [r for r in rs if r["setting"] == s] for s in ("none", "all", "incremental")}
    assert all(len(v) == 3 for v in by.values())
    assert all(r["status"] == "solved" and r["inspections"] == 0 for r in by["none"])
    inc = [r for r in by["incremental"] if r["status"] == "solved"]
    # barrels close roads with no way round: some goal is reached only after an inspection,
    # and the incremental solver brought the barrel into the task itself
    assert any(r["inspections"] >= 1 and r["objects_added"] >= 1 for r in inc)
    for r in inc:
        _check_plan(r, quick_db.parent / "bench-maps")


def test_real_quick_runs_both_encodings_on_a_perception_scene(quick_db: Path) -> None:
    rs = rows(quick_db, "real")
    assert {(r["map"], r["encoding"]) for r in rs} == {("apartment", "relaxed"), ("apartment", "direct")}
    assert all(r["status"] == "solved" for r in rs)


def test_report_writes_csv_and_non_trivial_figures(quick_db: Path, tmp_path: Path) -> None:
    out_csv, plots = tmp_path / "trials.csv", tmp_path / "plots"
    r = bench("report", "--db", str(quick_db), "--csv", str(out_csv), "--plots", str(plots))
    assert r.returncode == 0, r.stderr
    assert "obstruction" in r.stdout and "crossover" in r.stdout
    with out_csv.open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == len(rows(quick_db))
    assert {"suite", "map", "encoding", "setting", "seed", "goal", "status"} <= set(table[0])
    names = {"panel_a_scale.png", "panel_a_real.png", "panel_b_complexity.png", "obstruction.png"}
    assert {p.name for p in plots.iterdir()} == names
    for p in plots.iterdir():
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 15_000, p


def test_rerun_skips_finished_trials(quick_db: Path) -> None:
    before = rows(quick_db, "real")
    r = bench("run", "real", "--quick", "--db", str(quick_db))
    assert r.returncode == 0, r.stderr
    assert "0 trials to run, 2 already" in r.stderr
    assert rows(quick_db, "real") == before


def _count(db: Path) -> int:
    """Rows so far; 0 while the bench has not created the file or its table yet."""
    try:
        return len(rows(db)) if db.exists() else 0
    except sqlite3.OperationalError:
        return 0


def test_sigkill_then_resume_keeps_every_finished_trial_exactly_once(tmp_path: Path) -> None:
    db = tmp_path / "b.sqlite"
    scratch = tmp_path / "tmp"  # the bench's temporary directories, to see that none outlives it
    scratch.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "sgplan.cli", "bench", "run", "complexity", "--quick", "--db", str(db)],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "TMPDIR": str(scratch)})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and _count(db) < 2:
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    gone = time.monotonic() + 10
    while time.monotonic() < gone and any(scratch.iterdir()):
        time.sleep(0.1)
    assert not any(scratch.iterdir()), sorted(p.name for p in scratch.iterdir())
    finished = {r["key"]: r for r in rows(db)}
    assert 2 <= len(finished) < 6, "the kill should land mid-run"
    r = bench("run", "complexity", "--quick", "--db", str(db))
    assert r.returncode == 0, r.stderr
    after = rows(db)
    keys = [row["key"] for row in after]
    assert len(keys) == len(set(keys)) == 6
    # finished rows were not run again
    assert all(next(a for a in after if a["key"] == k)["finished_at"] == row["finished_at"] for k, row in finished.items())


def test_dask_local_cluster_gives_the_rows_of_two_local_workers(tmp_path: Path) -> None:
    from distributed import LocalCluster

    same = ("key", "suite", "map", "encoding", "setting", "seed", "goal", "status", "kept_places", "goal_symbols")
    local = bench("run", "real", "--quick", "--db", str(tmp_path / "local.sqlite"), "--workers", "2")
    assert local.returncode == 0, local.stderr
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp", dashboard_address=None) as cluster:
        dask = bench("run", "real", "--quick", "--db", str(tmp_path / "dask.sqlite"), "--scheduler", cluster.scheduler_address)
    assert dask.returncode == 0, dask.stderr
    a = sorted(tuple(r[c] for c in same) for r in rows(tmp_path / "local.sqlite"))
    b = sorted(tuple(r[c] for c in same) for r in rows(tmp_path / "dask.sqlite"))
    assert a == b and len(a) == 2


def test_a_scheduler_without_dask_installed_is_exit_2_naming_the_extra(tmp_path: Path) -> None:
    """Dask is the optional extra `sgplan[dask]`: an install without it (here `distributed`
    made unimportable before sgplan starts) says so in one line, before any file is made."""
    db = tmp_path / "x.sqlite"
    argv = ["sgplan", "bench", "run", "real", "--quick", "--db", str(db), "--scheduler", "tcp://127.0.0.1:1"]
    code = f"import sys; sys.modules['distributed'] = None; sys.argv = {argv!r}; from sgplan.cli import main; main()"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == "sgplan: error: --scheduler needs Dask's distributed, not installed: pip install 'sgplan[dask]'"
    assert not db.exists()


def test_bad_input_is_one_line_with_exit_2(tmp_path: Path) -> None:
    missing = bench("report", "--db", str(tmp_path / "none.sqlite"))
    assert missing.returncode == 2 and missing.stderr.strip().count("\n") == 0 and "sgplan: error:" in missing.stderr
    not_db = tmp_path / "x.sqlite"
    not_db.write_text("not a database")
    bad = bench("report", "--db", str(not_db))
    assert bad.returncode == 2 and bad.stderr.startswith("sgplan: error:"), bad.stderr
    workers = bench("run", "real", "--quick", "--db", str(tmp_path / "w.sqlite"), "--workers", "0")
    assert workers.returncode == 2 and "--workers" in workers.stderr
    unreachable = bench("run", "real", "--quick", "--db", str(tmp_path / "u.sqlite"), "--scheduler", "tcp://127.0.0.1:9")
    assert unreachable.returncode == 2 and "cannot connect" in unreachable.stderr, unreachable.stderr
