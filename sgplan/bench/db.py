"""The benchmark results database: one SQLite file, one row per trial.

A trial is identified by its parameters (`key`, a hash of them), so a row is written once: a
re-run skips trials that have a row, and two benches writing one file at once never duplicate a
trial (INSERT OR IGNORE on the key). WAL journaling and one short transaction per row let
several writers and readers share the file; a bench killed with SIGKILL loses at most the
trials that were still running.
"""

from __future__ import annotations

import hashlib
import json
import platform
import socket
import sqlite3
import time
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from sgplan.errors import InputError

# column -> SQL type; the order is the CSV's column order
COLUMNS: dict[str, str] = {
    "key": "TEXT PRIMARY KEY",
    "suite": "TEXT NOT NULL",
    "map": "TEXT NOT NULL",
    "encoding": "TEXT NOT NULL",
    "setting": "TEXT NOT NULL",
    "seed": "INTEGER NOT NULL",
    "goal": "TEXT NOT NULL",
    "status": "TEXT NOT NULL",
    "exit_code": "INTEGER",
    "chosen_encoding": "TEXT",
    "clauses": "INTEGER",
    "literals": "INTEGER",
    "goal_symbols": "INTEGER",
    "time_limit": "REAL",
    "time_total": "REAL",
    "time_compile": "REAL",
    "time_task": "REAL",
    "time_mid": "REAL",
    "time_low": "REAL",
    "time_verify": "REAL",
    "wall_s": "REAL",
    "planner_calls": "INTEGER",
    "skeletons": "INTEGER",
    "objects_added": "INTEGER",
    "inspections": "INTEGER",
    "kept_places": "INTEGER",
    "path_m": "REAL",  # metres the plan drives (its stats.path_length)
    "peak_mb": "REAL",
    "message": "TEXT",
    "sgplan_version": "TEXT",
    "machine": "TEXT",
    "finished_at": "TEXT",
    "params": "TEXT",  # every parameter of the trial, JSON
    "metrics": "TEXT",  # measurements without a column of their own (components), JSON
    "plan": "TEXT",  # the plan JSON, when the solve returned one
}
IDENTITY = ("suite", "map", "encoding", "setting", "seed", "goal")


def trial_key(params: Mapping[str, Any]) -> str:
    """The identity of a trial: a hash of its parameters (canonical JSON)."""
    return hashlib.sha256(json.dumps(dict(params), sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:32]


def sgplan_version() -> str:
    try:
        return version("sgplan")
    except PackageNotFoundError:
        return "unknown"


def machine() -> str:
    """Where a row was measured: host, CPU count, OS and Python."""
    import os

    return f"{socket.gethostname()}; {os.cpu_count()} cpus; {platform.system()} {platform.machine()}; Python {platform.python_version()}"


class ResultsDB:
    """A results file; every method opens its own short connection (safe across threads/processes)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"{self.path}: is a directory, not a results database")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as con:
            con.execute("PRAGMA journal_mode=WAL")
            cols = ", ".join(f"{c} {t}" for c, t in COLUMNS.items())
            con.execute(f"CREATE TABLE IF NOT EXISTS trials ({cols})")
            have = {r[1] for r in con.execute("PRAGMA table_info(trials)")}
            for c in (c for c in COLUMNS if c not in have):  # a file written before the column existed
                con.execute(f"ALTER TABLE trials ADD COLUMN {c} {COLUMNS[c]}")

    @contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        try:
            con = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        except sqlite3.Error as e:
            raise InputError(f"{self.path}: cannot open the results database ({e})") from None
        try:
            con.execute("PRAGMA busy_timeout=60000")
            yield con
        except sqlite3.DatabaseError as e:
            raise InputError(f"{self.path}: not a usable results database ({e})") from None
        finally:
            con.close()

    def finished_keys(self) -> set[str]:
        with self._connect() as con:
            return {k for (k,) in con.execute("SELECT key FROM trials")}

    def insert(self, row: Mapping[str, Any], replace: bool = False) -> bool:
        """Write one row in its own transaction; False when the trial already had one."""
        data = {c: row.get(c) for c in COLUMNS if c in row}
        data.setdefault("sgplan_version", sgplan_version())
        data.setdefault("machine", machine())
        data.setdefault("finished_at", time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
        for c in ("params", "metrics", "plan"):
            if c in data and not isinstance(data[c], (str, type(None))):
                data[c] = json.dumps(data[c], sort_keys=True)
        verb = "INSERT OR REPLACE" if replace else "INSERT OR IGNORE"
        sql = f"{verb} INTO trials ({', '.join(data)}) VALUES ({', '.join('?' for _ in data)})"
        with self._connect() as con:
            return con.execute(sql, tuple(data.values())).rowcount == 1

    def rows(self, suite: str | None = None) -> list[dict[str, Any]]:
        where, args = ("WHERE suite = ?", (suite,)) if suite else ("", ())
        with self._connect() as con:
            con.row_factory = sqlite3.Row
            cur = con.execute(f"SELECT * FROM trials {where} ORDER BY suite, map, setting, encoding, seed, goal", args)
            return [dict(r) for r in cur]


def record_component(db: str | Path, name: str, params: Mapping[str, Any], metrics: Mapping[str, Any],
                     peak_mb: float | None = None, status: str = "ok") -> None:
    """Store one measurement of a component script as a row of suite `components`.

    `name` is the script's measurement (e.g. "scene-load"), `params` what identifies it (map,
    sizes, ...: a new measurement with the same params replaces the old one), `metrics` the
    numbers (JSON-serialisable)."""
    p = {"suite": "components", "name": name, **params}
    row = {
        "key": trial_key({**p, "sgplan_version": sgplan_version(), "machine": machine()}),
        "suite": "components", "map": str(params.get("map", "")), "encoding": str(params.get("encoding", "")),
        "setting": name, "seed": int(params.get("seed", 0)), "goal": str(params.get("goal", "")),
        "status": status, "peak_mb": peak_mb, "params": p, "metrics": dict(metrics),
    }
    ResultsDB(db).insert(row, replace=True)


def iter_csv_rows(rows: Iterable[Mapping[str, Any]]) -> Iterator[list[Any]]:
    """The CSV's header, then one list per row (the plan JSON left out: it has its own column)."""
    cols = [c for c in COLUMNS if c != "plan"]
    yield cols
    for r in rows:
        yield [r.get(c) for c in cols]
