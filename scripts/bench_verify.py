"""Benchmark the plan verifier on a long city-scale path; prints medians.

The path: a shortest place-graph route from the robot start across the scene, through place
centroids, over edges whose straight segment is clear of objects and hazards (checked here with
plain shapely, not with the verifier), so the verifier replays every segment.

    python scripts/bench_verify.py [problems/city.problem.json] [--repeat 7]
"""

from __future__ import annotations

import argparse
import math

import networkx as nx
from shapely.geometry import LineString, Point

from sgplan.bench.timing import Laps, in_process
from sgplan.plan import FollowPath, Plan
from sgplan.problem import load_problem
from sgplan.verify import verify_plan


def free_graph(problem) -> nx.Graph:
    scene, R = problem.scene, problem.robot.radius
    susp = dict(problem.suspicious)
    margin = max((o.radius for o in scene.objects), default=0) + R + max(susp.values(), default=0)
    g = nx.Graph()
    for a, b in scene.edges:
        pa, pb = scene.place(a), scene.place(b)
        if not (pa.traversable and pb.traversable):
            continue
        seg = LineString([pa.centroid, pb.centroid])
        if not pa.polygon.union(pb.polygon).buffer(1e-9).covers(seg):
            continue
        bad = False
        for o in scene.objects_intersecting(seg, margin):
            need = max(o.radius + R, susp.get(o.id, 0.0))
            if seg.distance(Point(o.xy)) < need + 1e-3:
                bad = True
                break
        if not bad:
            g.add_edge(a, b, weight=seg.length)
    return g


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("problem", nargs="?", default="problems/city.problem.json")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    laps = Laps()
    with laps("load"):
        problem = load_problem(args.problem)
    print(f"load: {laps.seconds['load']:.2f} s, {len(problem.scene.places):,} places")
    with laps("route"):
        g = free_graph(problem)
        start = problem.start_place
        lengths = nx.single_source_dijkstra_path_length(g, start.id)
        far = max(lengths, key=lengths.get)
        route = nx.shortest_path(g, start.id, far, weight="weight")
    print(f"route: {len(route)} places, {lengths[far]:.0f} m ({laps.seconds['route']:.1f} s to build)")
    sx, sy = problem.robot.start_xy
    first = problem.scene.place(route[0]).centroid
    path = [(sx, sy)]
    if math.dist(first, (sx, sy)) > 1e-9:
        path.append(first)
    path += [problem.scene.place(p).centroid for p in route[1:]]
    plan = Plan(status="solved", motion=(FollowPath(tuple(path)),))
    timing, verdicts = in_process(lambda: verify_plan(plan, problem), args.repeat)
    v = verdicts[-1]
    print(f"verdict: valid={v.valid} violation={v.violation!r} visited={len(v.visited)} places")
    print(timing.line(f"verify_plan, {len(path) - 1} segments", "ms"))


if __name__ == "__main__":
    main()
