"""Benchmark how far plans drive: visiting order and driven length against a reference route.

For each map, ``--goals`` visit goals ``(and (VisitedPlace P1) ... (VisitedPlace Pk))`` with
k = 3, 4, 5 in turn, from random clear starts (a free point of traversable space, away from every
object and hazard), with goal places whose centroid lies within ``--radius`` metres of driving
from the start. Each goal is solved with the relaxed encoding, then measured against a reference
computed here, independently of the planner:

- free space is rebuilt from the scene (traversable places minus every obstacle disk or footprint
  grown by the robot's radius, minus the hazard disks of the suspicious objects), rasterised on a
  grid; Dijkstra over the 8-connected free cells gives a path between two points, which is then
  pulled taut against the exact free-space polygon (each vertex jumps to the farthest one a
  straight free segment reaches). That is the free-space distance d(a, b) (an upper bound on the
  true shortest distance, a little above it);
- the reference route is the best visiting order of the goal places' centroids from the start
  under d (all k! orders), and its length;
- the plan's order is the order in which its path first enters each goal place (the verifier's
  V_place); its order ratio is the length of that order under d over the best order's; the
  driven ratio is the plan's polyline length over the reference route's length.
``order_pg`` repeats the order ratio with shortest place-graph paths between place centroids
(the measure the issue quoted).

    python scripts/bench_route.py [--maps office,city] [--goals 20] [--search cost|fast] [--csv FILE]
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import random
import statistics
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Point, box

from sgplan.problem import Problem, load_problem
from sgplan.solve import SolveOptions, solve
from sgplan.verify import verify_plan, visited_places

ROOT = Path(__file__).resolve().parents[1]
RADIUS = {"office": 80.0, "city": 150.0}
RESOLUTION = {"office": 0.1, "city": 0.4}
XY = tuple[float, float]


@dataclass(frozen=True)
class Grid:
    """Free cells of a box of the map, and the exact free-space geometry they were cut from."""

    free: object  # shapely geometry (prepared)
    x0: float
    y0: float
    res: float
    shape: tuple[int, int]  # rows (y), columns (x)
    mask: np.ndarray  # flat, True where the cell centre is free
    graph: object  # scipy CSR matrix over all cells

    def cell(self, xy: XY) -> int:
        c = int(round((xy[0] - self.x0) / self.res))
        r = int(round((xy[1] - self.y0) / self.res))
        return r * self.shape[1] + c

    def centre(self, k: int) -> XY:
        r, c = divmod(k, self.shape[1])
        return (self.x0 + c * self.res, self.y0 + r * self.res)


def free_space(problem: Problem, region) -> object:
    """Traversable space minus obstacles grown by the robot's radius and the hazard disks."""
    scene, robot = problem.scene, problem.robot
    ground = shapely.union_all([p.polygon for p in scene.places_intersecting(region) if p.traversable])
    obs = [o.shape_at().buffer(o.clearance(robot.radius), 16) for o in scene.objects if o.blocks_below(robot.height)]
    obs += [m.buffer(robot.radius) for m in scene.mesh_obstacles]
    obs += [Point(scene.object(o).xy).buffer(r, 16) for o, r in problem.suspicious.items()]
    free = ground.intersection(region).difference(shapely.union_all(obs)) if obs else ground.intersection(region)
    shapely.prepare(free)
    return free


def build_grid(problem: Problem, centre: XY, reach: float, res: float) -> Grid:
    bx0, by0, bx1, by1 = problem.scene.bounds
    x0, y0 = max(bx0, centre[0] - reach), max(by0, centre[1] - reach)
    x1, y1 = min(bx1, centre[0] + reach), min(by1, centre[1] + reach)
    free = free_space(problem, box(x0, y0, x1, y1))
    nx, ny = int((x1 - x0) / res) + 1, int((y1 - y0) / res) + 1
    xs, ys = np.meshgrid(x0 + res * np.arange(nx), y0 + res * np.arange(ny))
    mask = shapely.contains_xy(free, xs.ravel(), ys.ravel())
    return Grid(free, x0, y0, res, (ny, nx), mask, _graph(mask.reshape(ny, nx), res))


def _graph(m: np.ndarray, res: float):
    """8-connected free cells; a diagonal step needs both cells beside it free (no corner cut)."""
    ny, nx = m.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []

    def link(a: np.ndarray, b: np.ndarray, ok: np.ndarray, length: float) -> None:
        rows.append(a[ok]), cols.append(b[ok]), w.append(np.full(int(ok.sum()), length))

    link(idx[:, :-1], idx[:, 1:], m[:, :-1] & m[:, 1:], res)
    link(idx[:-1, :], idx[1:, :], m[:-1, :] & m[1:, :], res)
    d = res * math.sqrt(2)
    link(idx[:-1, :-1], idx[1:, 1:], m[:-1, :-1] & m[1:, 1:] & m[:-1, 1:] & m[1:, :-1], d)
    link(idx[:-1, 1:], idx[1:, :-1], m[:-1, 1:] & m[1:, :-1] & m[:-1, :-1] & m[1:, 1:], d)
    r, c, ww = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    n = ny * nx
    return coo_matrix((ww, (r, c)), shape=(n, n)).tocsr()


def taut(free, pts: list[XY]) -> list[XY]:
    """Pull a free polyline taut: from each vertex jump to the farthest vertex a free straight
    segment reaches."""
    out, i = [pts[0]], 0
    arr = np.asarray(pts, dtype=float)
    while i < len(pts) - 1:
        js = np.arange(i + 1, len(pts))
        segs = shapely.linestrings(np.stack([np.repeat(arr[i][None, :], len(js), 0), arr[js]], axis=1))
        ok = js[shapely.covers(free, segs)]
        i = int(ok.max()) if len(ok) else i + 1
        out.append(pts[i])
    return out


def length(pts) -> float:
    return sum(math.dist(a, b) for a, b in zip(pts[:-1], pts[1:]))


def distances(grid: Grid, points: list[XY]) -> np.ndarray:
    """d(points[i], points[j]): grid Dijkstra, then the path pulled taut; inf when cut off."""
    cells = [grid.cell(p) for p in points]
    _dist, pred = dijkstra(grid.graph, directed=False, indices=cells, return_predecessors=True)
    n = len(points)
    out = np.full((n, n), math.inf)
    for i, j in itertools.product(range(n), range(n)):
        if i == j:
            out[i, j] = 0.0
            continue
        if j < i:
            out[i, j] = out[j, i]
            continue
        chain, k = [], cells[j]
        while k >= 0 and k != cells[i]:
            chain.append(grid.centre(k))
            k = pred[i, k]
        if k != cells[i]:
            continue
        pts = [points[i], *reversed(chain[1:]), points[j]]
        out[i, j] = length(taut(grid.free, pts))
    return out


def route_length(order: tuple[int, ...], d: np.ndarray) -> float:
    """Start (index 0) then the goal places in `order` (indices 1..k)."""
    stops = (0, *order)
    return float(sum(d[a, b] for a, b in zip(stops[:-1], stops[1:])))


def best_order(k: int, d: np.ndarray) -> tuple[tuple[int, ...], float]:
    return min(((o, route_length(o, d)) for o in itertools.permutations(range(1, k + 1))), key=lambda t: t[1])


def place_graph_distances(problem: Problem, ids: list[str]) -> np.ndarray:
    """Shortest place-graph paths between centroids (edges: centroid to centroid)."""
    scene = problem.scene
    pos = {p.id: i for i, p in enumerate(scene.places)}
    xy = [p.centroid for p in scene.places]
    r, c, w = [], [], []
    for a, b in scene.edges:
        if scene.place_index[a].traversable and scene.place_index[b].traversable:
            r.append(pos[a]), c.append(pos[b]), w.append(math.dist(xy[pos[a]], xy[pos[b]]))
    n = len(scene.places)
    g = coo_matrix((w, (r, c)), shape=(n, n)).tocsr()
    rows = dijkstra(g, directed=False, indices=[pos[i] for i in ids])
    return rows[:, [pos[i] for i in ids]]


@dataclass(frozen=True)
class Case:
    start: XY
    places: tuple[str, ...]


def sample_case(problem: Problem, grid: Grid, centre: XY, rng: random.Random, k: int, radius: float) -> Case | None:
    """A clear start at the grid's centre and k goal places within `radius` of driving from it."""
    scene = problem.scene
    start = grid.centre(grid.cell(centre))
    if not grid.mask[grid.cell(start)] or scene.place_at(*start) is None:
        return None
    here = {p.id for p in scene.places_at(*start)}
    cand = [p for p in scene.places_intersecting(Point(start).buffer(radius))
            if p.traversable and p.id not in here and math.dist(p.centroid, start) <= radius]
    cand = [p for p in cand if grid.free.contains(Point(p.centroid)) and scene.place_at(*p.centroid) is p]
    dist = dijkstra(grid.graph, directed=False, indices=grid.cell(start), limit=radius)
    near = [p.id for p in cand if dist[grid.cell(p.centroid)] <= radius]
    if len(near) < k:
        return None
    return Case(start, tuple(rng.sample(sorted(near), k)))


def plan_path(plan) -> list[XY]:
    pts: list[XY] = []
    for step in plan.motion:
        path = getattr(step, "path", None)
        if path:
            pts.extend(tuple(p) for p in (path if not pts else path[1:]))
    return pts


def run_case(problem: Problem, case: Case, grid: Grid, options: SolveOptions, pg: bool) -> dict:
    goal = "(and " + " ".join(f"(VisitedPlace {p})" for p in case.places) + ")"
    robot = replace(problem.robot, start=(case.start[0], case.start[1], 0.0))
    prob = replace(problem, robot=robot, goal=goal, name=f"{problem.name}-route")
    t = time.perf_counter()
    res = solve(prob, options)
    wall = time.perf_counter() - t
    row = {"places": " ".join(case.places), "start": f"{case.start[0]:.2f},{case.start[1]:.2f}",
           "status": res.plan.status, "time_s": round(wall, 3)}
    if res.plan.status != "solved":
        return row
    row["valid"] = verify_plan(res.plan, prob).valid
    path = plan_path(res.plan)
    seen = [p for p in dict.fromkeys(visited_places(prob.scene, path)) if p in case.places]
    order = tuple(1 + case.places.index(p) for p in seen)
    d = distances(grid, [case.start, *(prob.scene.place(p).centroid for p in case.places)])
    best, ref = best_order(len(case.places), d)
    row.update(order_ratio=route_length(order, d) / ref, driven_m=length(path), ref_m=ref,
               driven_ratio=length(path) / ref, best=" ".join(case.places[i - 1] for i in best),
               plan_order=" ".join(seen), cost_optimal=res.plan.stats.get("cost_optimal"))
    if res.plan.stats.get("plan_cost") is not None:  # visits only: the cost is the estimated drive
        row["estimate_ratio"] = res.plan.stats["plan_cost"] / 100 / length(path)
    if pg:
        start_place = prob.start_place.id
        dpg = place_graph_distances(prob, [start_place, *case.places])
        row["order_pg"] = route_length(order, dpg) / best_order(len(case.places), dpg)[1]
    return row


def bench_map(name: str, goals: int, seed: int, options: SolveOptions, pg: bool) -> list[dict]:
    problem = load_problem(ROOT / "problems" / f"{name}.problem.json")
    rng = random.Random(seed)
    rows: list[dict] = []
    tries = 0
    while len(rows) < goals and tries < 20 * goals:
        tries += 1
        k = 3 + len(rows) % 3
        place = problem.scene.places[rng.randrange(len(problem.scene.places))]
        if not place.traversable:
            continue
        x0, y0, x1, y1 = place.polygon.bounds
        centre = (rng.uniform(x0, x1), rng.uniform(y0, y1))
        if not place.polygon.contains(Point(centre)):
            continue
        grid = build_grid(problem, centre, 1.3 * RADIUS[name], RESOLUTION[name])
        case = sample_case(problem, grid, centre, rng, k, RADIUS[name])
        if case is None or not grid.mask.any():
            continue
        row = {"map": name, "k": k, **run_case(problem, case, grid, options, pg)}
        rows.append(row)
        print(" ".join(f"{k}={_fmt(v)}" for k, v in row.items()), file=sys.stderr, flush=True)
    return rows


def _fmt(v: object) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def summary(name: str, rows: list[dict]) -> str:
    ok = [r for r in rows if r["status"] == "solved"]
    if not ok:
        return f"| {name} | {len(rows)} | 0 | | | | | | |"
    o = [r["order_ratio"] for r in ok]
    dr = sorted(r["driven_ratio"] for r in ok)
    p90 = dr[min(len(dr) - 1, math.ceil(0.9 * len(dr)) - 1)]
    pg = [r["order_pg"] for r in ok if "order_pg" in r]
    pgs = f"{statistics.median(pg):.3f} / {max(pg):.3f}" if pg else "-"
    valid = sum(bool(r.get("valid")) for r in ok)
    return (f"| {name} | {len(rows)} | {len(ok)} ({valid} valid) | {statistics.median(o):.3f} | {max(o):.3f} | {pgs} | "
            f"{statistics.median(dr):.3f} | {p90:.3f} | {statistics.median(r['time_s'] for r in rows):.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maps", default="office,city")
    ap.add_argument("--goals", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--search", default=None, help="solve's --search (default: the solver's default)")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--no-place-graph", action="store_true", help="skip the place-graph order ratio")
    ap.add_argument("--csv", default=None, help="write one row per goal")
    args = ap.parse_args()
    options = SolveOptions(time_limit=args.time_limit)
    if args.search is not None:
        options = replace(options, search=args.search)
    rows: list[dict] = []
    lines = ["| map | goals | solved | order median | order worst | order (place graph) median / worst | "
             "driven / reference median | p90 | solve s median |", "|---|---|---|---|---|---|---|---|---|"]
    for name in args.maps.split(","):
        got = bench_map(name, args.goals, args.seed, options, not args.no_place_graph)
        rows += got
        lines.append(summary(name, got))
    print("\n".join(lines))
    est = sorted(r["estimate_ratio"] for r in rows if "estimate_ratio" in r)
    if est:
        print(f"skeleton cost (estimated drive) / driven length: median {statistics.median(est):.3f}, "
              f"min {est[0]:.3f}, max {est[-1]:.3f}")
    if args.csv:
        keys = list(dict.fromkeys(k for r in rows for k in r))
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, keys)
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
