"""The maps of the benchmark suites, as problem files: a generated (or real) scene, its robot,
its suspicious objects and a start. Trials override the start and the goal.

`problem_dict(kind, scene)` is also what `scripts/make_problems.py` ships under `problems/`.
`prepare(name, directory)` writes a map's scene and problem once (deterministic, atomic) and
returns the problem file; worker processes read that file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sgplan.errors import InputError
from sgplan.goals import And, Not, Or, format_goal, safe, visited
from sgplan.io import atomic_write_text
from sgplan.scene.model import Place, SceneGraph

ROBOT = {"radius": 0.3, "inspect_range": 3.0, "reach": 1.0}


@dataclass(frozen=True)
class MapSpec:
    kind: str  # a generator kind, or "real" (a scene file under the real directory)
    seed: int = 0
    size: int | None = None
    file: str | None = None  # real scenes: file name


MAPS: dict[str, MapSpec] = {
    "alley": MapSpec("alley"),
    "grid10": MapSpec("grid", size=10),
    "office": MapSpec("office"),
    "city": MapSpec("city"),
    "kitti": MapSpec("kitti", size=10),
    "kitti-small": MapSpec("kitti", size=4),
    **{f"kitti{n}": MapSpec("kitti", size=n) for n in (10, 25, 50, 100, 160)},  # the scale-xl suite
    "apartment": MapSpec("real", file="uhumans_apartment_places3d.json"),
    "mp3d": MapSpec("real", file="mp3d_x8F5xyUWy9e_places3d.json"),
    "b45": MapSpec("real", file="b45_mesh_places.json"),
    "uhumans2": MapSpec("real", file="uhumans2_places3d_only.json"),
}


def _problem(name: str, scene_file: str, start: tuple[float, float], goal: str, suspicious: dict[str, float]) -> dict[str, Any]:
    return {
        "format": "sgplan-problem/1",
        "name": name,
        "scene": scene_file,
        "domain": "inspection",
        "robot": {"start": [round(start[0], 6), round(start[1], 6), 0.0], **ROBOT},
        "suspicious": {o: {"hazard_radius": h} for o, h in suspicious.items()},
        "goal": goal,
    }


def clear_places(scene: SceneGraph, terrain: str | None = None, clearance: float = 2.5) -> list[Place]:
    """Places of `terrain` whose centroid is at least `clearance` from every object footprint."""
    from shapely.geometry import Point

    return [
        p for p in scene.places
        if (terrain is None or p.terrain == terrain) and not scene.objects_intersecting(Point(p.centroid), clearance)
    ]


def city(scene: SceneGraph, scene_file: str) -> dict[str, Any]:
    rng = np.random.default_rng(7)
    meta = dict(scene.metadata)
    lanes = [entry.split(":") for entry in meta["narrow_lanes"].split()]
    hz = float(meta["lane_hazard_radius"])
    suspicious = {o: hz for o, _ in lanes[:6]}
    bins = [o.id for o in scene.objects if o.label == "trash_bin"]
    for o in rng.choice(bins, size=6, replace=False).tolist():
        suspicious[o] = 1.0
    sidewalks = clear_places(scene, "sidewalk")
    start = sidewalks[int(rng.integers(len(sidewalks)))]
    picks = rng.choice(len(sidewalks), size=9, replace=False).tolist()
    lits = [visited(sidewalks[i].id) for i in picks]
    goal = And(tuple(Or(tuple(lits[3 * k:3 * k + 3])) for k in range(3)))
    return _problem("city", scene_file, start.centroid, format_goal(goal), suspicious)


def alley(scene: SceneGraph, scene_file: str) -> dict[str, Any]:
    meta = dict(scene.metadata)
    west = tuple(float(v) for v in meta["west_point"].split(","))
    # the barrel is suspicious but not in the goal: it must be discovered by the motion level
    return _problem("alley", scene_file, west, format_goal(visited(meta["east_place"])), {meta["blocker"]: float(meta["hazard_radius"])})  # type: ignore[arg-type]


def grid10(scene: SceneGraph, scene_file: str) -> dict[str, Any]:
    n = int(round(len(scene.places) ** 0.5))
    far = f"P{n * n - 1}"
    # a middle cell: never a cut vertex of a 4-connected grid, and the start is cell 0
    avoid = f"P{(n // 2) * n + n // 2}"
    start = scene.place("P0").centroid
    return _problem("grid10", scene_file, start, format_goal(And((visited(far), Not(visited(avoid))))), {})


def office(scene: SceneGraph, scene_file: str) -> dict[str, Any]:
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
    start = clear_places(scene)[0]  # the spine corridor's first cell, clear of objects
    rooms = [p for p in scene.places if p.terrain == "floor" and (scene.region_index[p.region].label.startswith("room"))]  # type: ignore[index]
    far = max(rooms, key=lambda p: (Point(p.centroid).distance(Point(start.centroid)), p.id))
    goal = And((visited(far.id), *(safe(o) for o in goal_objs)))
    return _problem("office", scene_file, start.centroid, format_goal(goal), suspicious)


def kitti(scene: SceneGraph, scene_file: str) -> dict[str, Any]:
    """Every barrel suspicious; start at the central junction; the goal a placeholder."""
    meta = dict(scene.metadata)
    hz = float(meta["hazard_radius"])
    x, y = (float(v) for v in meta["start_point"].split(","))
    start = scene.place_at(x, y)
    assert start is not None  # the generator puts the start point on a junction
    return _problem("kitti", scene_file, (x, y), format_goal(visited(start.id)), {o: hz for o in meta["suspicious"].split()})


def real(scene: SceneGraph, scene_file: str) -> dict[str, Any]:
    """No suspicious objects (none are marked in perception data); start at the first place
    clear of every object by half a metre that owns its own centroid."""
    start = next(p for p in scene.places if p.traversable and scene.place_at(*p.centroid) is p
                 and all(math.dist(o.xy, p.centroid) > o.radius + ROBOT["radius"] + 0.5 for o in scene.objects))
    return _problem(Path(scene_file).stem, scene_file, start.centroid, format_goal(visited(start.id)), {})


MAKERS: dict[str, Callable[[SceneGraph, str], dict[str, Any]]] = {
    "city": city, "alley": alley, "grid": grid10, "office": office, "kitti": kitti, "real": real,
}


def problem_dict(kind: str, scene: SceneGraph, scene_file: str) -> dict[str, Any]:
    """The problem document of a map of `kind` whose scene is (or will be) at `scene_file`."""
    return MAKERS[kind](scene, scene_file)


def prepare(name: str, directory: str | Path, real_dir: str | Path = "tests/data/real") -> Path:
    """Write map `name`'s problem file (and generated scene) under `directory` unless it exists."""
    if name not in MAPS:
        raise InputError(f"unknown map {name!r} (known: {', '.join(MAPS)})")
    spec = MAPS[name]
    directory = Path(directory)
    out = directory / f"{name}.problem.json"
    if out.is_file():
        return out
    directory.mkdir(parents=True, exist_ok=True)  # the bench's own map cache (`sgplan bench run` checked its parent)
    if spec.kind == "real":
        from sgplan.scene.load import load_scene

        scene_path = (Path(real_dir) / str(spec.file)).resolve()
        if not scene_path.is_file():
            raise InputError(f"{scene_path}: no such real scene (run from the repository root or pass --real-dir)")
        scene, ref = load_scene(scene_path), str(scene_path)
    else:
        from sgplan.scene.generators import generate
        from sgplan.scene.native import write_scene

        scene = generate(spec.kind, seed=spec.seed, size=spec.size)
        ref = f"{name}.scene.json"
        write_scene(scene, directory / ref)
    atomic_write_text(out, json.dumps(problem_dict(spec.kind, scene, ref), indent=1) + "\n")
    return out


def start_points(scene: SceneGraph, suspicious: dict[str, float] | Any, count: int, seed: int, clearance: float = 1.0) -> list[tuple[float, float]]:
    """`count` distinct start points, reproducible from `seed`: centroids of traversable places in
    the start place's component, clear of every footprint and hazard disk by `clearance`."""
    import networkx as nx
    from shapely.geometry import Point

    def clear(p: Place) -> bool:
        return p.traversable and scene.place_at(*p.centroid) is p and all(
            math.dist(o.xy, p.centroid) > o.radius + ROBOT["radius"] + clearance + float(suspicious.get(o.id, 0.0))
            for o in scene.objects_intersecting(Point(p.centroid), 10.0))

    big = max(nx.connected_components(scene.graph), key=len)
    cands = sorted((p for p in scene.places if p.id in big and clear(p)), key=lambda p: p.id)
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(cands), size=min(count, len(cands)), replace=False).tolist()
    return [cands[i].centroid for i in picks]
