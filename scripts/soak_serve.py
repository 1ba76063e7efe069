"""Drive `sgplan serve` through many mixed requests and check that the session lasts.

    python scripts/soak_serve.py --requests 10000 [--sigterm-at 5000] [--seed 0] [--json]

The mix: solves of random place goals, validations and repairs of held plans, unknown plan ids, updates that add
and remove an object far from the routes (and a new snapshot now and then), infos, diffs,
malformed lines, unknown ops, a missing file, and one 50 MB line. Requests go one at a time
(each answer read before the next request is sent), so an answer out of order or missing shows
at once. Checked: one answer per request, in order, with the expected outcome; the serve
process's resident memory after the first 1,000 requests and at the end (growth at most 10%);
with `--sigterm-at K`, SIGTERM after K requests ends the process and leaves none of its
descendants. Exit 0 when every check holds; the figures are printed (one JSON object with --json).
"""

from __future__ import annotations

import argparse
import json
import random
import signal
import subprocess
import sys
import time
from collections import OrderedDict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "office.problem.json"
SCENE = ROOT / "problems" / "scenes" / "office.scene.json"
BIG_LINE_BYTES = 50 * 1000 * 1000
MAX_PLANS = 64  # serve's default --max-plans
FAR_OBJECT = {"id": "SOAK1", "label": "crate", "position": [-300.0, -300.0, 0.0], "radius": 0.3, "place": None}


def descendants(pid: int) -> list[int]:
    """Every live process below `pid`, read from /proc."""
    from sgplan.procs import parent_pids

    parent = parent_pids()
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


class Mix:
    """The request stream: each item is (line bytes, expected id, expected ok or None: either)."""

    def __init__(self, seed: int, places: list[str]) -> None:
        self.rng = random.Random(seed)
        self.places = places
        self.held: OrderedDict[int, None] = OrderedDict()  # the session's held plans, as its LRU keeps them
        self.evicted: list[int] = []
        self.far_present = False
        self.big_sent = False

    def next(self, k: int, n: int) -> tuple[bytes, object, bool | None]:
        r = self.rng.random()
        if not self.big_sent and k >= n // 3:
            self.big_sent = True
            return b'{"id": "big", "op": "info", "pad": "' + b"x" * BIG_LINE_BYTES + b'"}\n', None, False
        if r < 0.15:
            goal = f"(VisitedPlace {self.rng.choice(self.places)})"
            return _line({"id": k, "op": "solve", "goal": goal, "start": [1.0, 1.0], "time_limit": 30}), k, True
        if r < 0.27 and self.held:
            ref = self.rng.choice(list(self.held))
            self.held.move_to_end(ref)
            return _line({"id": k, "op": "validate", "plan": ref}), k, True
        if r < 0.29 and self.held:  # done 0: the plan for the scene in force, kept, refined or replanned
            ref = self.rng.choice(list(self.held))
            self.held.move_to_end(ref)
            return _line({"id": k, "op": "repair", "plan": ref, "done": 0}), k, None
        if r < 0.30 and self.evicted:
            return _line({"id": k, "op": "validate", "plan": self.rng.choice(self.evicted)}), k, False
        if r < 0.40:
            self.far_present = not self.far_present
            body = {"objects": {"add": [FAR_OBJECT]}} if self.far_present else {"objects": {"remove": ["SOAK1"]}}
            return _line({"id": k, "op": "update", "changes": body}), k, True
        if r < 0.43:
            self.far_present = False
            return _line({"id": k, "op": "update", "scene": str(SCENE)}), k, True
        return self._other(k, r)

    def _other(self, k: int, r: float) -> tuple[bytes, object, bool | None]:
        if r < 0.55:
            return _line({"id": k, "op": "info"}), k, True
        if r < 0.62:
            return _line({"id": k, "op": "diff", "scene": str(SCENE)}), k, True
        if r < 0.72:
            return self.rng.choice([b"{not json\n", b"[1, 2]\n", b'{"id": [1], "op": "info"}\n', b"\xff\xfe\n"]), None, False
        if r < 0.80:
            return _line({"id": k, "op": self.rng.choice(["frobnicate", 7, None])}), k, False
        if r < 0.88:
            return _line({"id": k, "op": "validate", "plan": f"nope-{k}"}), k, False
        if r < 0.94:
            return _line({"id": k, "op": "solve", "problem": f"/nonexistent/soak-{k}.json"}), k, False
        return _line({"id": k, "op": "update", "changes": {"objects": {"remove": [f"GHOST{k}"]}}}), k, False


def _line(obj: object) -> bytes:
    return (json.dumps(obj) + "\n").encode()


def soak(n: int, seed: int, sigterm_at: int | None) -> dict:
    places = [p["id"] for p in json.loads(SCENE.read_text())["places"] if p["traversable"]]
    mix = Mix(seed, places)
    proc = subprocess.Popen([sys.executable, "-m", "sgplan.cli", "serve", str(PROBLEM)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=ROOT)
    assert proc.stdin is not None and proc.stdout is not None
    stats = {"requests": 0, "answers": 0, "mismatches": 0, "errors": 0, "solved": 0, "rss_kib_at_1000": None, "rss_kib_end": None}
    t0 = time.perf_counter()
    for k in range(n):
        if sigterm_at is not None and k == sigterm_at:
            return _terminate(proc, stats, t0)
        line, want_id, want_ok = mix.next(k, n)
        proc.stdin.write(line)
        proc.stdin.flush()
        stats["requests"] += 1
        answer = json.loads(proc.stdout.readline())
        stats["answers"] += 1
        _check(answer, want_id, want_ok, stats, mix, k)
        if k + 1 == min(1000, n):
            stats["rss_kib_at_1000"] = rss_kib(proc.pid)
        if (k + 1) % 1000 == 0:
            stats.setdefault("rss_kib_every_1000", []).append(rss_kib(proc.pid))
    stats["rss_kib_end"] = rss_kib(proc.pid)
    stats["seconds"] = round(time.perf_counter() - t0, 1)
    proc.stdin.write(_line({"id": "end", "op": "shutdown"}))
    proc.stdin.flush()
    stats["shutdown_answer"] = json.loads(proc.stdout.readline()).get("ok")
    stats["exit_code"] = proc.wait(timeout=60)
    return stats


def _check(answer: dict, want_id: object, want_ok: bool | None, stats: dict, mix: Mix, k: int) -> None:
    if answer.get("id") != want_id or (want_ok is not None and answer.get("ok") is not want_ok):
        stats["mismatches"] += 1
        if stats["mismatches"] <= 5:
            print(f"request {k}: expected id {want_id!r} ok {want_ok}, got {json.dumps(answer)[:300]}", file=sys.stderr)
    if answer.get("ok") is False:
        stats["errors"] += 1
    if answer.get("ok") and "plan" in answer:  # a solve or a repair: the session holds its plan
        stats["solved"] += answer.get("status") == "solved"
        stats["repaired"] = stats.get("repaired", 0) + ("repair" in answer["plan"])
        mix.held[k] = None
        while len(mix.held) > MAX_PLANS:
            mix.evicted.append(mix.held.popitem(last=False)[0])


def _terminate(proc: subprocess.Popen, stats: dict, t0: float) -> dict:
    """SIGTERM between requests (a solve's planner worker is alive): the process and every
    descendant must be gone."""
    below = descendants(proc.pid)
    stats["descendants_before_sigterm"] = len(below)
    proc.send_signal(signal.SIGTERM)
    stats["exit_code"] = proc.wait(timeout=60)
    time.sleep(0.5)
    alive = [p for p in below if Path(f"/proc/{p}").exists() and "Z" not in _state(p)]
    stats["left_after_sigterm"] = len(alive)
    stats["seconds"] = round(time.perf_counter() - t0, 1)
    return stats


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


def verdict(stats: dict, sigterm_at: int | None) -> list[str]:
    """The checks that failed (empty: all hold)."""
    bad = []
    if stats["answers"] != stats["requests"] or stats["mismatches"]:
        bad.append(f"{stats['mismatches']} answers out of order or unexpected, {stats['answers']}/{stats['requests']} answered")
    if sigterm_at is None:
        growth = stats["rss_kib_end"] / stats["rss_kib_at_1000"] - 1 if stats["rss_kib_at_1000"] else 0.0
        stats["rss_growth"] = round(growth, 4)
        if stats["requests"] > 1000 and growth > 0.10:
            bad.append(f"resident memory grew by {growth:.1%} after the first 1,000 requests")
        if stats.get("exit_code") != 0:
            bad.append(f"shutdown exit code {stats.get('exit_code')}")
    elif stats.get("left_after_sigterm"):
        bad.append(f"{stats['left_after_sigterm']} processes left after SIGTERM")
    return bad


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requests", type=int, default=10_000)
    ap.add_argument("--sigterm-at", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    stats = soak(args.requests, args.seed, args.sigterm_at)
    bad = verdict(stats, args.sigterm_at)
    stats["failed"] = bad
    print(json.dumps(stats) if args.json else "\n".join(f"{k}: {v}" for k, v in stats.items()))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
