"""Stress trials: sampled problems on the real Hydra scenes and the generated maps, solved under a
time limit (Python API or the CLI) and checked against the verifier and an independent oracle.

Each trial draws a clear start and a goal (visit/avoid, Safe, or retrieval `ObjectAtPlace`), is
written as a problem file and solved in a fresh process: `child` mode (the Python API, the plan
verified in memory and again after a write/read round trip) or `sgplan solve` then `sgplan
validate`. Outcomes flagged as defects, by severity:

1. `invalid`: a `solved` plan the verifier or `sgplan validate` rejects, or (`disagree`) one
   they accept that the independent shapely check (`scripts/independent_check.py`) rejects;
2. `error`: exit 6, a traceback, or a bad-input exit on input this script made legitimately;
3. `suspect`: `infeasible` although the place-graph oracle (networkx, traversable places and
   edges only) says the visit/avoid goal is satisfiable, or infeasible under one encoding
   where another solves the same trial;
4. slow: solve times are in the summary's median column.

    python scripts/stress_trials.py --trials 300 --time-limit 25 --out /tmp/stress
    python scripts/stress_trials.py --maps b45,mp3d,apartment,uhumans2 --encodings relaxed,direct,auto

Goal kinds: visit/avoid DNF goals, the same with `Safe` literals (maps with suspicious objects),
region goals (`VisitedRegion`, negated or in a disjunction, on scenes with rooms) and retrieval
(`ObjectAtPlace` of one or two movable objects, sometimes with a visit). `--encodings mixed`
(the default) draws one encoding per trial and re-runs relaxed infeasible trials with direct;
a list solves every trial with each encoding, and the summary compares them on the same goals.

writes `DIR/results.jsonl` (one row per trial) and prints the summary table.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import time
import traceback
from collections import defaultdict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ("alley", "grid10", "office", "office-mesh", "kitti-small", "city")
REAL = ("b45", "mp3d", "apartment", "uhumans2")
GRACE_S = 30.0  # the child process is killed this long after its own time limit


@dataclass(frozen=True)
class Spec:
    name: str
    map: str
    problem: str  # problem file
    encoding: str
    via: str  # api | cli
    kind: str  # visit_avoid | inspect | region | retrieval
    goal: str
    oracle: str  # sat | unsat | unknown (visit/avoid literals only are decided)
    time_limit: float
    seed: int


# --- sampling (parent) ------------------------------------------------------------------------
def clear_start(prob: Any, rng: random.Random) -> tuple[float, float] | None:
    from sgplan.bench.realcases import clear_start as draw_start
    from sgplan.errors import GoalError

    try:
        return draw_start(prob.scene, prob.robot, rng, hazards=prob.suspicious, tries=2000)
    except GoalError:
        return None


def has_free_point(prob: Any, place: str, n: int = 25) -> bool:
    """Whether some point of an n x n grid over the place is free for the robot (objects and
    hazards can cover a small place entirely: then it cannot be visited at all)."""
    from shapely.geometry import Point

    from sgplan.space import point_free

    poly = prob.scene.place_index[place].polygon
    x0, y0, x1, y1 = poly.bounds
    return any(poly.contains(Point(x0 + (x1 - x0) * (i + 0.5) / n, y0 + (y1 - y0) * (j + 0.5) / n))
               and point_free(prob.scene, prob.robot, (x0 + (x1 - x0) * (i + 0.5) / n, y0 + (y1 - y0) * (j + 0.5) / n),
                              hazards=prob.suspicious) for i in range(n) for j in range(n))


def oracle(prob: Any, start: tuple[float, float], goal: Any) -> str:
    """Whether some DNF term of visit/avoid literals can be met by a walk on the place graph:
    no avoided place holds the start, and every visited place is connected to a start place
    through traversable, non-avoided places. Terms with other atoms, or visiting a place with no
    free grid point, make the answer unknown unless another term is satisfiable."""
    import networkx as nx

    from sgplan.goals import VISITED_PLACE, to_dnf

    scene = prob.scene
    starts = {p.id for p in scene.places_at(*start) if p.traversable}
    trav = [p.id for p in scene.places if p.traversable]
    unknown = False
    for term in to_dnf(goal):
        if any(lit.atom.pred != VISITED_PLACE for lit in term):
            unknown = True
            continue
        avoid = {lit.atom.args[0] for lit in term if not lit.positive}
        visit = {lit.atom.args[0] for lit in term if lit.positive}
        if starts & avoid or not starts:
            continue
        g = scene.graph.subgraph(p for p in trav if p not in avoid)
        reach: set[str] = set()
        for s in starts:
            reach |= nx.node_connected_component(g, s)
        if visit <= reach:
            if all(has_free_point(prob, v) for v in visit):
                return "sat"
            unknown = True
    return "unknown" if unknown else "unsat"


def _retrieval_goal(prob: Any, rng: random.Random, places: list[str]) -> tuple[str, tuple[str, ...]] | None:
    from sgplan.goals import And, format_goal, object_at, visited

    reach = set(prob.scene.reachable(prob.start_place.id))
    objs = [o.id for o in prob.scene.objects if o.place in reach and o.id not in prob.suspicious]
    if not objs or not places:
        return None
    movable = tuple(sorted(rng.sample(objs, min(len(objs), rng.choice((1, 2))))))
    lits = [object_at(movable[0], rng.choice(places))]
    if rng.random() < 0.5:
        lits.append(visited(rng.choice(places)))
    return format_goal(And(tuple(lits))), movable


def sample_spec(prob: Any, map_name: str, i: int, rng: random.Random, args: argparse.Namespace, out: Path) -> Spec | None:
    from sgplan.errors import SgplanError
    from sgplan.goals import format_goal
    from sgplan.bench.sampler import sample_goal
    from sgplan.problem import problem_to_dict

    xy = clear_start(prob, rng)
    if xy is None:
        return None
    robot = replace(prob.robot, start=(xy[0], xy[1], 0.0))
    try:
        base = replace(prob, robot=robot, name=f"{map_name}-{i}")
    except SgplanError:
        return None
    kinds = ["visit_avoid"] * 5 + (["inspect"] * 2 if prob.suspicious else []) + ["retrieval"] * 2
    kinds += ["region"] * 2 if len(prob.scene.regions) > 1 else []
    kind = rng.choice(kinds)
    places = [p for p in prob.scene.reachable(base.start_place.id) if p != base.start_place.id]
    domain, movable = "inspection", ()
    try:
        if kind == "retrieval":
            r = _retrieval_goal(base, rng, places)
            if r is None:
                return None
            goal, movable = r
            domain = "retrieval"
        elif kind == "region":
            goal = _region_goal(base, rng, places)
        else:
            lk = ("visit", "avoid", "inspect") if kind == "inspect" else ("visit", "avoid")
            goal = format_goal(sample_goal(prob.scene, prob.suspicious, base.start_place.id, rng.randint(1, 3),
                                           rng.randint(1, 3), rng.randrange(2**31), kinds=lk))
        problem = replace(base, goal=goal, domain=domain, movable=movable)
    except SgplanError:
        return None
    name = f"{map_name}-{i:04d}"
    path = out / "trials" / f"{name}.problem.json"
    path.write_text(json.dumps(problem_to_dict(problem, relative_to=path.parent), indent=1) + "\n")
    heavy = map_name in ("city", "uhumans2")
    enc = rng.choices(("relaxed", "direct", "auto"), weights=(6, 1 if heavy else 3, 1))[0]
    via = "cli" if rng.random() < 0.25 else "api"
    return Spec(name, map_name, str(path), enc, via, kind, goal, _oracle(problem, xy, goal),
                args.time_limit, rng.randrange(2**31))


def _oracle(problem: Any, xy: tuple[float, float], goal: str) -> str:
    from sgplan.errors import NormalFormTooLarge
    from sgplan.goals import read_goal

    try:
        return oracle(problem, xy, read_goal(goal, problem.scene, problem.suspicious))
    except NormalFormTooLarge:
        return "unknown"


def _region_goal(prob: Any, rng: random.Random, places: list[str]) -> str:
    """A region atom (visited, or avoided: the start's region never) with a place literal, as a
    conjunction or a disjunction."""
    from sgplan.goals import VISITED_REGION, And, Atom, Formula, Not, Or, format_goal, visited

    start_region = prob.start_place.region
    regions = [r.id for r in prob.scene.regions if any(p.region == r.id for p in prob.scene.places)]
    r = rng.choice(regions)
    region: Formula = Atom(VISITED_REGION, (r,))
    if not (r == start_region or rng.random() < 0.6):
        region = Not(region)
    lit = visited(rng.choice(places))
    op = rng.choice(("and", "or"))
    return format_goal(And((region, lit)) if op == "and" else Or((region, lit)))


def prepare_map(name: str, out: Path) -> Path:
    """The bench suites' map, or the office with its mesh (walls, lintels, tables) as obstacles."""
    from sgplan.bench.maps import prepare, problem_dict
    from sgplan.scene.load import load_scene

    if name != "office-mesh":
        return prepare(name, out, ROOT / "tests" / "data" / "real")
    prob = out / "office-mesh.problem.json"
    if not prob.is_file():
        subprocess.run(["sgplan", "generate", "office", "--seed", "0", "-o", str(out / "office-mesh.scene.json"),
                        "--mesh", str(out / "office-mesh.ply")], check=True)
        doc = problem_dict("office", load_scene(out / "office-mesh.scene.json"), "office-mesh.scene.json")
        prob.write_text(json.dumps({**doc, "mesh": {"path": "office-mesh.ply"}}))
    return prob


def make_specs(args: argparse.Namespace, out: Path) -> list[Spec]:
    from sgplan.problem import load_problem

    (out / "trials").mkdir(parents=True, exist_ok=True)
    maps = [m for m in (*GENERATED, *REAL) if not args.maps or m in args.maps.split(",")]
    per = max(1, args.trials // len(maps))
    specs: list[Spec] = []
    for m in maps:
        prob = load_problem(prepare_map(m, out / "maps"))
        rng = random.Random(f"{args.seed}:{m}")
        n = tries = 0
        while n < per and tries < 10 * per:
            tries += 1
            s = sample_spec(prob, m, tries, rng, args, out)
            if s is not None:
                specs.append(s)
                n += 1
    return specs


# --- running (child / CLI) --------------------------------------------------------------------
def child(spec_file: str) -> dict[str, Any]:
    """Solve in this process, verify the plan in memory and after a file round trip."""
    from sgplan.errors import SgplanError
    from sgplan.plan import load_plan, write_plan
    from sgplan.problem import load_problem
    from sgplan.solve import SolveOptions, solve
    from sgplan.verify import verify_plan

    spec = Spec(**json.loads(Path(spec_file).read_text()))
    try:
        prob = load_problem(spec.problem)
        res = solve(prob, SolveOptions(encoding=spec.encoding, time_limit=spec.time_limit, seed=spec.seed))
    except SgplanError as e:
        return {"status": "exit", "exit_code": e.exit_code, "message": str(e)}
    plan = res.plan
    row: dict[str, Any] = {"status": plan.status, "message": plan.message[:300], "time": plan.stats.get("time_total")}
    if plan.status == "solved":
        v = verify_plan(plan, prob)
        plan_file = Path(spec_file).with_suffix(".plan.json")
        write_plan(plan, plan_file)
        v2 = verify_plan(load_plan(plan_file), prob)
        if not (v.valid and v2.valid):
            row.update(status="invalid", message=f"memory: {v.to_dict()} file: {v2.to_dict()}"[:600])
        else:
            row.update(_second_opinion(plan, prob))
    return row


def _second_opinion(plan: Any, prob: Any) -> dict[str, Any]:
    """`disagree` when the independent shapely check rejects a plan the verifier accepted."""
    from independent_check import check

    bad = check(plan, prob)
    return {} if bad is None else {"status": "disagree", "message": f"verifier: valid; independent check: {bad}"}


def run_cli(spec: Spec, out: Path) -> dict[str, Any]:
    plan_file = out / "trials" / f"{spec.name}.cli.plan.json"
    cmd = ["sgplan", "solve", spec.problem, "-o", str(plan_file), "--encoding", spec.encoding,
           "--time-limit", str(spec.time_limit), "--seed", str(spec.seed)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=spec.time_limit + GRACE_S)
    wall = time.perf_counter() - t0
    status = {0: "solved", 4: "timeout", 5: "infeasible"}.get(p.returncode, "exit")
    row: dict[str, Any] = {"status": status, "exit_code": p.returncode, "message": p.stderr.strip()[-300:], "wall": wall}
    if plan_file.is_file():
        row["time"] = json.loads(plan_file.read_text()).get("stats", {}).get("time_total")
    if status == "solved":
        v = subprocess.run(["sgplan", "validate", str(plan_file), spec.problem, "--json"], capture_output=True, text=True, timeout=300)
        if v.returncode != 0:
            row.update(status="invalid", message=(v.stdout + v.stderr)[-600:])
        else:
            from sgplan.plan import load_plan
            from sgplan.problem import load_problem

            row.update(_second_opinion(load_plan(plan_file), load_problem(spec.problem)))
    return row


def run_api(spec: Spec, out: Path) -> dict[str, Any]:
    spec_file = out / "trials" / f"{spec.name}.spec.json"
    spec_file.write_text(json.dumps(asdict(spec)))
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, __file__, "child", str(spec_file)], capture_output=True, text=True,
                           timeout=spec.time_limit + GRACE_S)
    except subprocess.TimeoutExpired:
        return {"status": "hang", "message": f"killed {GRACE_S:g} s after the time limit", "wall": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    try:
        row = json.loads(p.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        row = {"status": "crash", "exit_code": p.returncode, "message": p.stderr.strip()[-600:]}
    row["wall"] = wall
    return row


def classify(spec: Spec, row: dict[str, Any]) -> str:
    """The defect class of a finished trial, or '' when it is none."""
    st = row["status"]
    if st in ("invalid", "disagree"):
        return st
    if st in ("crash", "hang") or (st == "exit" and row.get("exit_code") != 3):
        return "error"
    if st == "infeasible" and spec.oracle == "sat":
        return "suspect"
    return ""


def run_one(spec: Spec, out: Path) -> dict[str, Any]:
    row = run_cli(spec, out) if spec.via == "cli" else run_api(spec, out)
    row = {**asdict(spec), **row}
    row["defect"] = classify(spec, row)
    return row


def per_encoding(specs: list[Spec], encodings: list[str]) -> list[Spec]:
    """Every trial once per encoding, named `<trial>~<encoding>` (the same goal, start and seed)."""
    return [replace(s, encoding=e, name=f"{s.name}~{e}") for s in specs for e in encodings]


def compare_encodings(rows: list[dict[str, Any]]) -> None:
    """A trial infeasible under one encoding that another solves is `suspect`."""
    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        by[r["name"].split("~")[0]].append(r)
    for group in by.values():
        solved = [r["encoding"] for r in group if r["status"] == "solved"]
        for r in group:
            if solved and r["status"] == "infeasible":
                r["defect"] = r["defect"] or "suspect"
                r["message"] = f"{'/'.join(solved)} solves it; {r['message']}"


def cross_check(rows: list[dict[str, Any]], run: Any, workers: int) -> list[dict[str, Any]]:
    """Relaxed infeasible trials re-run with the direct encoding; solved there is a defect."""
    redo = [Spec(**{**{k: r[k] for k in Spec.__dataclass_fields__}, "encoding": "direct", "via": "api",
                    "name": r["name"] + "-direct"}) for r in rows if r["status"] == "infeasible" and r["encoding"] == "relaxed"]
    with ThreadPoolExecutor(workers) as ex:
        extra = list(ex.map(run, redo))
    by = {r["name"]: r for r in extra}
    for r in rows:
        d = by.get(r["name"] + "-direct")
        if d is not None and d["status"] == "solved":
            r["defect"] = r["defect"] or "suspect"
            r["message"] = f"direct solves it; {r['message']}"
    return extra


# --- report -----------------------------------------------------------------------------------
def summary(rows: list[dict[str, Any]]) -> str:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[(r["map"], r["encoding"])].append(r)
    head = "| map | encoding | trials | solved | infeasible | timeout | invalid | errors | suspect | median s |"
    lines = [head, "|" + "---|" * 10]
    for (m, e), rs in sorted(groups.items()):
        c = defaultdict(int)
        for r in rs:
            c[r["status"]] += 1
        times = [r["time"] for r in rs if r.get("time") is not None and r["status"] == "solved"]
        med = f"{statistics.median(times):.2f}" if times else "-"
        err = sum(r["defect"] == "error" for r in rs)
        sus = sum(r["defect"] == "suspect" for r in rs)
        lines.append(f"| {m} | {e} | {len(rs)} | {c['solved']} | {c['infeasible']} | {c['timeout']} | {c['invalid'] + c['disagree']} | {err} | {sus} | {med} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["child"]:
        try:
            row = child(argv[1])
        except Exception:  # noqa: BLE001 - the stress harness records any crash as a defect
            row = {"status": "crash", "message": traceback.format_exc()[-1500:]}
        print(json.dumps(row))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--time-limit", type=float, default=25.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--maps", default="", help="comma-separated subset of " + ",".join((*GENERATED, *REAL)))
    ap.add_argument("--out", default="stress-out")
    ap.add_argument("--encodings", default="mixed", help="'mixed' (one drawn per trial) or a list of relaxed,direct,auto")
    args = ap.parse_args(argv)
    out = Path(args.out).resolve()
    specs = make_specs(args, out)
    encodings = [] if args.encodings == "mixed" else args.encodings.split(",")
    if encodings:
        specs = per_encoding(specs, encodings)
    print(f"{len(specs)} trials", file=sys.stderr)
    log = open(out / "results.jsonl", "w")

    def run_logged(s: Spec) -> dict[str, Any]:
        r = run_one(s, out)
        log.write(json.dumps(r) + "\n")
        log.flush()
        return r

    with ThreadPoolExecutor(args.workers) as ex:
        rows = list(ex.map(run_logged, specs))
    if encodings:
        compare_encodings(rows)
    else:
        cross_check(rows, run_logged, args.workers)
    log.close()
    print(summary(rows))
    bad = [r for r in rows if r["defect"]]
    for r in bad:
        print(f"{r['defect']}: {r['name']} {r['encoding']} {r['via']} {r['kind']} oracle={r['oracle']} {r['goal']}\n    {r['message'][:300]}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
