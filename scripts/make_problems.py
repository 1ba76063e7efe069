"""Regenerate the shipped scenes (problems/scenes/) and problems (problems/*.problem.json).

    python scripts/make_problems.py [--only KIND ...]

Scenes come from `sgplan.scene.generators` with fixed seeds; problem goals are chosen from the
generated scene (ids, metadata) so they always name places and objects that exist.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from sgplan.io import atomic_write_text
from sgplan.scene.generators import generate
from sgplan.scene.model import SceneGraph
from sgplan.scene.native import write_scene

ROOT = Path(__file__).resolve().parent.parent / "problems"
ROBOT = {"radius": 0.3, "inspect_range": 3.0, "reach": 1.0}


def _problem(name: str, scene_file: str, start: tuple[float, float], goal: str, suspicious: dict[str, float]) -> dict:
    return {
        "format": "sgplan-problem/1",
        "name": name,
        "scene": f"scenes/{scene_file}",
        "domain": "inspection",
        "robot": {"start": [round(start[0], 6), round(start[1], 6), 0.0], **ROBOT},
        "suspicious": {o: {"hazard_radius": h} for o, h in suspicious.items()},
        "goal": goal,
    }


def _clear_places(scene: SceneGraph, terrain: str | None = None, clearance: float = 2.5) -> list:
    """Places of `terrain` whose centroid is at least `clearance` from every object footprint."""
    from shapely.geometry import Point

    return [
        p for p in scene.places
        if (terrain is None or p.terrain == terrain) and not scene.objects_intersecting(Point(p.centroid), clearance)
    ]


def city(scene: SceneGraph) -> dict:
    rng = np.random.default_rng(7)
    meta = dict(scene.metadata)
    lanes = [entry.split(":") for entry in meta["narrow_lanes"].split()]
    hz = float(meta["lane_hazard_radius"])
    suspicious = {o: hz for o, _ in lanes[:6]}
    bins = [o.id for o in scene.objects if o.label == "trash_bin"]
    for o in rng.choice(bins, size=6, replace=False).tolist():
        suspicious[o] = 1.0
    sidewalks = _clear_places(scene, "sidewalk")
    start = sidewalks[int(rng.integers(len(sidewalks)))]
    picks = rng.choice(len(sidewalks), size=9, replace=False).tolist()
    lits = [f"(VisitedPlace {sidewalks[i].id})" for i in picks]
    clauses = [f"(or {' '.join(lits[3 * k:3 * k + 3])})" for k in range(3)]
    return _problem("city", "city.scene.json", start.centroid, f"(and {' '.join(clauses)})", suspicious)


def alley(scene: SceneGraph) -> dict:
    meta = dict(scene.metadata)
    west = tuple(float(v) for v in meta["west_point"].split(","))
    # the barrel is suspicious but not in the goal: it must be discovered by the motion level
    return _problem("alley", "alley.scene.json", west, f"(VisitedPlace {meta['east_place']})", {meta["blocker"]: float(meta["hazard_radius"])})


def grid10(scene: SceneGraph) -> dict:
    n = int(round(len(scene.places) ** 0.5))
    far = f"P{n * n - 1}"
    # a middle cell: never a cut vertex of a 4-connected grid, and the start is cell 0
    avoid = f"P{(n // 2) * n + n // 2}"
    start = scene.place("P0").centroid
    return _problem("grid10", "grid10.scene.json", start, f"(and (VisitedPlace {far}) (not (VisitedPlace {avoid})))", {})


def office(scene: SceneGraph) -> dict:
    """Inspect two suspicious objects and visit a far room; hazards never close a door."""
    from shapely.geometry import Point

    rng = np.random.default_rng(3)
    doors = [p for p in scene.places if p.terrain == "door"]

    def door_dist(o) -> float:  # type: ignore[no-untyped-def]
        return min(Point(o.xy).distance(d.polygon) for d in doors)

    hazard = 1.2
    ok = [o for o in scene.objects if door_dist(o) > hazard + 0.5]
    picks = rng.choice(len(ok), size=4, replace=False).tolist()
    suspicious = {ok[i].id: hazard for i in picks}
    goal_objs = [ok[i].id for i in picks[:2]]
    start = _clear_places(scene)[0]  # the spine corridor's first cell, clear of objects
    rooms = [p for p in scene.places if p.terrain == "floor" and (scene.region_index[p.region].label.startswith("room"))]
    far = max(rooms, key=lambda p: (Point(p.centroid).distance(Point(start.centroid)), p.id))
    goal = f"(and (VisitedPlace {far.id}) {' '.join(f'(Safe {o})' for o in goal_objs)})"
    return _problem("office", "office.scene.json", start.centroid, goal, suspicious)


MAKERS = {"city": (0, None, city), "alley": (0, None, alley), "grid": (0, 10, grid10), "office": (0, None, office)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=sorted(MAKERS))
    args = ap.parse_args()
    for kind in args.only or MAKERS:
        seed, size, maker = MAKERS[kind]
        name = "grid10" if kind == "grid" else kind
        scene = generate(kind, seed=seed, size=size)
        write_scene(scene, ROOT / "scenes" / f"{name}.scene.json")
        problem = maker(scene)
        atomic_write_text(ROOT / f"{name}.problem.json", json.dumps(problem, indent=1) + "\n")
        print(f"{name}: {len(scene.places)} places, {len(scene.objects)} objects")


if __name__ == "__main__":
    main()
