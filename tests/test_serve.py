"""`sgplan serve` as a robot stack runs it: a subprocess with JSON lines on its standard input
and output; answers one per request, in order, flushed; long lines refused; EOF and SIGTERM
end it with no process left; the soak client (scripts/soak_serve.py) in a short run."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
OFFICE = ROOT / "problems" / "office.problem.json"
CITY = ROOT / "problems" / "city.problem.json"
sys.path.insert(0, str(ROOT / "scripts"))
from soak_serve import descendants  # noqa: E402  (the soak client's own /proc reading)


def serve(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sgplan.cli", "serve", *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)


def ask(proc: subprocess.Popen, line: str | bytes) -> dict:
    """Send one line and read its answer before anything else is sent: the answer must be flushed."""
    proc.stdin.write(line if isinstance(line, bytes) else (line + "\n").encode())
    proc.stdin.flush()
    return json.loads(proc.stdout.readline())


def gone(pids: list[int]) -> bool:
    def state(p: int) -> str:
        try:
            return Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return "gone"
    return all(state(p) in ("gone", "Z") for p in pids)


def test_each_request_is_answered_in_order_and_flushed():
    p = serve(str(OFFICE))
    try:
        a = ask(p, '{"id": "s1", "op": "solve"}')
        assert a["id"] == "s1" and a["ok"] and a["status"] == "solved"
        assert ask(p, "{broken")["ok"] is False
        assert ask(p, '{"id": 2, "op": "validate", "plan": "s1"}')["valid"] is True
        assert ask(p, b"\xff\n")["message"].startswith("line 4: not UTF-8")
        assert ask(p, '{"id": 4, "op": "info"}')["plans"] == ["s1"]
        assert ask(p, '{"id": 5, "op": "shutdown"}') == {"id": 5, "ok": True, "shutdown": True}
        assert p.wait(timeout=30) == 0
    finally:
        p.kill()


def test_a_line_past_the_limit_is_refused_without_ending_the_session():
    p = serve(str(OFFICE), "--max-line-bytes", "4096")
    try:
        big = ('{"id": 1, "op": "info", "pad": "' + "x" * 100_000 + '"}\n').encode()
        a = ask(p, big)
        assert a["ok"] is False and a["id"] is None and "longer than 4096 bytes" in a["message"]
        assert ask(p, '{"id": 2, "op": "info"}')["ok"] is True
    finally:
        p.kill()


def test_end_of_input_ends_the_session_and_its_planner_worker():
    p = serve(str(OFFICE))
    assert ask(p, '{"id": 1, "op": "solve"}')["ok"]
    below = descendants(p.pid)
    assert below, "the session keeps its planner worker between solves"
    p.stdin.close()
    assert p.wait(timeout=30) == 0
    time.sleep(0.3)
    assert gone(below)


def test_sigterm_during_a_solve_leaves_no_process():
    p = serve(str(CITY))
    try:
        assert ask(p, '{"id": 0, "op": "info"}')["ok"]
        p.stdin.write(b'{"id": 1, "op": "solve", "objects": "all", "encoding": "direct"}\n')
        p.stdin.flush()
        deadline = time.monotonic() + 20
        while not descendants(p.pid) and time.monotonic() < deadline:
            time.sleep(0.02)
        below = descendants(p.pid)
        assert below
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=30) == 128 + signal.SIGTERM
        time.sleep(0.5)
        assert gone(below + descendants(p.pid))
        assert "stopped by SIGTERM" in p.stderr.read().decode()
    finally:
        p.kill()


def test_a_bad_file_to_load_first_is_a_one_line_error():
    r = subprocess.run([sys.executable, "-m", "sgplan.cli", "serve", "/nonexistent/p.json"], capture_output=True, text=True,
                       input="", cwd=ROOT, timeout=60)
    assert r.returncode == 2 and "/nonexistent/p.json" in r.stderr and "Traceback" not in r.stderr


def run_soak(*args: str) -> dict:
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "soak_serve.py"), "--json", *args], capture_output=True,
                       text=True, cwd=ROOT, timeout=3000)
    stats = json.loads(r.stdout)
    assert r.returncode == 0 and stats["failed"] == [], (stats, r.stderr[-2000:])
    return stats


def test_a_short_soak_with_malformed_lines_unknown_ids_a_50_mb_line_and_a_missing_file():
    stats = run_soak("--requests", "250", "--seed", "1")
    assert stats["answers"] == 250 and stats["mismatches"] == 0 and stats["solved"] > 0 and stats["errors"] > 0


def test_a_short_soak_ended_by_sigterm_half_way_leaves_no_process():
    stats = run_soak("--requests", "200", "--sigterm-at", "100", "--seed", "2")
    assert stats["exit_code"] == 128 + signal.SIGTERM and stats["left_after_sigterm"] == 0


@pytest.mark.slow
def test_the_soak_of_10000_requests_keeps_memory_flat():
    stats = run_soak("--requests", "10000")
    assert stats["answers"] == 10000 and stats["rss_growth"] <= 0.10


@pytest.mark.slow
def test_the_soak_of_10000_requests_ended_by_sigterm_half_way():
    stats = run_soak("--requests", "10000", "--sigterm-at", "5000", "--seed", "3")
    assert stats["left_after_sigterm"] == 0
