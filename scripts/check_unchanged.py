"""Record what sgplan produces for the shipped problems, to show a refactoring changed nothing.

    python scripts/check_unchanged.py record OUT      # compiled PDDL, plans, generated maps
    python scripts/check_unchanged.py compare A B     # exit 1 and list the files that differ

Every shipped problem is compiled in both encodings and solved with seed 0, the alley's goal
lines solved as a batch (the timings dropped, nothing else); every generator writes its map
with seed 0 (kitti at size 3).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.problem.json"))
MAPS = (("alley", ()), ("grid", ()), ("office", ()), ("city", ()), ("kitti", ("--size", "3")))


def _sgplan(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "sgplan.cli", *args], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _untimed_plan(plan: dict) -> dict:
    """The plan without its timings (the only part of a plan that changes from run to run)."""
    plan = dict(plan)
    plan["stats"] = {k: v for k, v in plan.get("stats", {}).items() if not k.startswith("time_")}
    if isinstance(plan.get("plan"), dict):  # a batch line holds its plan
        plan["plan"] = _untimed_plan(plan["plan"])
    return {k: v for k, v in plan.items() if not k.startswith("time")}


def _untimed(plan_file: Path, lines: bool = False) -> None:
    text = plan_file.read_text()
    plans = [json.loads(t) for t in text.splitlines() if t.strip()] if lines else [json.loads(text)]
    plan_file.write_text("\n".join(json.dumps(_untimed_plan(p), indent=1, sort_keys=True) for p in plans))


def record(out: Path) -> None:
    for problem in PROBLEMS:
        name = problem.name.removesuffix(".problem.json")
        (out / "pddl" / name).mkdir(parents=True, exist_ok=True)  # compile makes only the last directory
        for encoding in ("relaxed", "direct"):
            _sgplan("compile", str(problem), "--encoding", encoding, "-o", str(out / "pddl" / name / encoding))
        plan = out / "plans" / f"{name}.json"
        plan.parent.mkdir(parents=True, exist_ok=True)
        _sgplan("solve", str(problem), "--seed", "0", "-o", str(plan))
        _untimed(plan)
    batch = out / "plans" / "alley.goals.jsonl"
    _sgplan("solve", str(ROOT / "problems" / "alley.problem.json"), "--goals", str(ROOT / "problems" / "alley.goals.jsonl"),
            "-o", str(batch))
    _untimed(batch, lines=True)
    (out / "maps").mkdir(exist_ok=True)
    for kind, extra in MAPS:
        _sgplan("generate", kind, "--seed", "0", *extra, "-o", str(out / "maps" / f"{kind}.scene.json"))


def compare(a: Path, b: Path) -> int:
    names = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    names |= {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    differ = sorted(n for n in names if not ((a / n).is_file() and (b / n).is_file()
                                              and (a / n).read_bytes() == (b / n).read_bytes()))
    for name in differ:
        print(f"differs: {name}")
    print(f"{len(names) - len(differ)} of {len(names)} files identical")
    return 1 if differ else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "record":
        record(Path(sys.argv[2]))
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    else:
        sys.exit(__doc__)
