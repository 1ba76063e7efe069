"""Problem files (`sgplan-problem/1`): a scene, a robot, suspicious objects and a goal formula."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from sgplan.errors import ProblemError, SceneError
from sgplan.io import read_json
from sgplan.scene.listing import id_hint
from sgplan.scene.load import load_scene
from sgplan.scene.native import MAX_COORD
from sgplan.scene.model import Place, SceneGraph
from sgplan.space import Robot, point_conflict

FORMAT = "sgplan-problem/1"
DOMAINS = ("inspection", "retrieval")


@dataclass(frozen=True)
class MeshRef:
    """The problem's mesh: a file (PLY, OBJ, GLB, STL) and the floor height it stands on."""

    path: Path
    floor: float = 0.0


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated planning problem; `scene` is the full scene graph it refers to."""

    scene: SceneGraph
    robot: Robot
    goal: str
    suspicious: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    home: tuple[str, ...] = ()
    domain: str = "inspection"
    movable: tuple[str, ...] = ()  # objects the retrieval domain may pick; the rest are fixed
    scene_path: Path | None = None
    path: Path | None = None
    name: str = "problem"
    mesh: MeshRef | None = None  # its obstacles are in `scene.mesh_obstacles`

    def __post_init__(self) -> None:
        object.__setattr__(self, "suspicious", MappingProxyType(dict(self.suspicious)))
        _validate(self)

    @property
    def start_place(self) -> Place:
        place = self.scene.place_at(*self.robot.start_xy)
        assert place is not None  # checked by _validate
        return place


def _validate(p: Problem) -> None:
    if p.domain not in DOMAINS:
        raise ProblemError(f"unknown domain {p.domain!r} (known: {', '.join(DOMAINS)})")
    r = p.robot
    for what, v in (("radius", r.radius), ("inspect_range", r.inspect_range), ("reach", r.reach)):
        if not (math.isfinite(v) and v >= 0):
            raise ProblemError(f"robot {what} must be a non-negative number, got {v!r}")
    if not (math.isfinite(r.height) and r.height > 0):
        raise ProblemError(f"robot height must be a positive number, got {r.height!r}")
    x, y = r.start_xy
    place = p.scene.place_at(x, y)
    if place is None or not place.traversable:
        raise ProblemError(f"robot start ({x:g}, {y:g}) lies outside every traversable place")
    for oid, hz in p.suspicious.items():
        if oid not in p.scene.object_index:
            raise ProblemError(f"suspicious object {oid!r} is not in the scene{id_hint(p.scene, 'object', oid)}")
        if not (math.isfinite(hz) and hz >= 0):
            raise ProblemError(f"suspicious object {oid!r}: hazard_radius must be >= 0, got {hz!r}")
        if hz >= r.inspect_range:
            raise ProblemError(
                f"suspicious object {oid!r}: hazard_radius {hz:g} must be below inspect_range {r.inspect_range:g}"
            )
    _check_start_clear(p)
    if p.movable and p.domain != "retrieval":
        raise ProblemError(f"movable objects need the retrieval domain, not {p.domain!r}")
    for oid in p.movable:
        if oid not in p.scene.object_index:
            raise ProblemError(f"movable object {oid!r} is not in the scene{id_hint(p.scene, 'object', oid)}")
    for h in p.home:
        if h not in p.scene.place_index:
            raise ProblemError(f"home place {h!r} is not in the scene{id_hint(p.scene, 'place', h)}")
    if not isinstance(p.goal, str) or not p.goal.strip():
        raise ProblemError("goal must be a non-empty formula string")
    from sgplan.goals import ground_goal

    ground_goal(p.goal, p.scene, p.suspicious)  # a GoalError: bad input, exit 2


def _check_start_clear(p: Problem) -> None:
    """The start is free by the motion level's own test (`sgplan.space`, with its planning
    margin): clear of every object footprint, the mesh and every hazard disk, so the planner
    can leave it."""
    why = point_conflict(p.scene, p.robot, p.robot.start_xy, hazards=p.suspicious)
    if why is not None:
        x, y = p.robot.start_xy
        raise ProblemError(f"robot start ({x:g}, {y:g}) {why}")


def _mesh_ref(data: dict[str, Any], base: Path) -> MeshRef | None:
    m = data.get("mesh")
    if m is None:
        return None
    if isinstance(m, str):
        m = {"path": m}
    if not isinstance(m, dict) or not isinstance(m.get("path"), str):
        raise ProblemError(f"mesh must be {{\"path\": FILE, \"floor\": Z}}, got {m!r}")
    floor = _float(m.get("floor", 0.0), "mesh.floor")  # finite: _float rejects the rest
    return MeshRef(path=(base / m["path"]).resolve(), floor=floor)


def _with_mesh(scene: SceneGraph, mesh: MeshRef | None, robot: Robot) -> SceneGraph:
    if mesh is None:
        return scene
    from sgplan.scene.mesh import mesh_footprint

    try:
        return scene.with_mesh_obstacles(mesh_footprint(mesh.path, mesh.floor, robot.height))
    except SceneError as e:
        raise ProblemError(f"mesh: {e}") from None


def _float(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ProblemError(f"{what}: expected a number, got {v!r}")
    try:
        x = float(v)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x) or abs(x) > MAX_COORD:
        raise ProblemError(f"{what}: {str(v)[:20]} is out of range (|value| <= {MAX_COORD:g})")
    return x


def _traversable(v: Any) -> list[str] | None:
    if v is None:
        return None
    if not isinstance(v, list) or not all(isinstance(t, str) for t in v):
        raise ProblemError(f"traversable must be a list of terrain names, got {str(v)[:40]}")
    return v


def problem_from_dict(data: dict[str, Any], base: Path, scene: SceneGraph | None = None) -> Problem:
    _check_document(data, scene)
    # abspath, not resolve(): a symlink loop or a NUL byte is then reported by the scene loader
    scene_path = Path(os.path.abspath(base / str(data["scene"]))) if "scene" in data else None
    if scene is None:
        assert scene_path is not None
        scene = _load_scene(scene_path, data)
    robot = read_robot(data.get("robot"))
    mesh = _mesh_ref(data, base)
    return Problem(
        scene=_with_mesh(scene, mesh, robot),
        robot=robot,
        suspicious=read_suspicious(data.get("suspicious", {})),  # checked in the file's order
        goal=read_goal(data.get("goal")),
        home=read_ids(data.get("home", []), "home", "place"),
        domain=str(data.get("domain", "inspection")),
        movable=tuple(dict.fromkeys(read_ids(data.get("movable", []), "movable", "object"))),
        scene_path=scene_path,
        name=str(data.get("name", "problem")),
        mesh=mesh,
    )


def _check_document(data: Any, scene: SceneGraph | None) -> None:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ProblemError(f"not a {FORMAT} document (format={data.get('format') if isinstance(data, dict) else None!r})")
    if "scene" not in data and scene is None:
        raise ProblemError("missing field 'scene'")


def _load_scene(scene_path: Path, data: dict[str, Any]) -> SceneGraph:
    try:
        return load_scene(scene_path, traversable=_traversable(data.get("traversable")))
    except SceneError as e:
        raise ProblemError(f"scene: {e}") from None


def read_start(start: Any, what: str = "robot.start") -> tuple[float, float, float]:
    """[x, y] or [x, y, z] in range; z defaults to 0."""
    if not isinstance(start, (list, tuple)) or len(start) not in (2, 3):
        raise ProblemError(f"{what} must be [x, y] or [x, y, z], got {start!r}")
    xyz = tuple(_float(c, what) for c in start)
    return (xyz[0], xyz[1], xyz[2] if len(xyz) == 3 else 0.0)


def read_robot(rd: Any) -> Robot:
    if not isinstance(rd, dict) or "start" not in rd:
        raise ProblemError("missing field 'robot.start'")
    return Robot(
        start=read_start(rd["start"]),
        radius=_float(rd.get("radius", 0.3), "robot.radius"),
        inspect_range=_float(rd.get("inspect_range", 3.0), "robot.inspect_range"),
        reach=_float(rd.get("reach", 1.0), "robot.reach"),
        height=_float(rd.get("height", 1.0), "robot.height"),
    )


def read_suspicious(raw: Any, hazard_radius: float = 1.0) -> dict[str, float]:
    """`{id: {"hazard_radius": r}}`, `{id: r}` or a list of ids (each with `hazard_radius`)."""
    if isinstance(raw, list):
        raw = {str(o): {} for o in raw}
    if not isinstance(raw, dict):
        raise ProblemError("suspicious must be an object mapping ids to {hazard_radius}")
    out = {}
    for oid, spec in raw.items():
        spec = spec if isinstance(spec, dict) else {"hazard_radius": spec}
        out[str(oid)] = _float(spec.get("hazard_radius", hazard_radius), f"suspicious {oid!r} hazard_radius")
    return out


def read_goal(goal: Any) -> str:
    if not isinstance(goal, str):
        raise ProblemError("missing or non-string field 'goal'")
    return goal


def read_ids(v: Any, what: str, kind: str) -> tuple[str, ...]:
    if not isinstance(v, list):
        raise ProblemError(f"{what} must be a list of {kind} ids")
    return tuple(str(i) for i in v)


def load_problem(path: str | Path, scene: SceneGraph | None = None, data: Any = None) -> Problem:
    """Read and validate a problem file (`-`: standard input, scene paths relative to the
    current directory); `data` is its already parsed JSON, if read; every error names the file."""
    path = Path(path)
    if data is None:
        data = read_json(path, ProblemError)
    try:
        prob = problem_from_dict(data, path.parent, scene)
    except ProblemError as e:
        msg = str(e)
        raise ProblemError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None
    object.__setattr__(prob, "path", path)
    return prob


def problem_to_dict(p: Problem, relative_to: Path | None = None) -> dict[str, Any]:
    scene_ref: str | None = None
    if p.scene_path is not None:
        scene_ref = str(p.scene_path)
        if relative_to is not None:
            scene_ref = os.path.relpath(p.scene_path, relative_to)
    out: dict[str, Any] = {"format": FORMAT, "name": p.name}
    if scene_ref is not None:
        out["scene"] = scene_ref
    out.update(
        {
            "domain": p.domain,
            "robot": {"start": list(p.robot.start), "radius": p.robot.radius, "inspect_range": p.robot.inspect_range, "reach": p.robot.reach},
            "suspicious": {o: {"hazard_radius": h} for o, h in p.suspicious.items()},
            "goal": p.goal,
        }
    )
    if p.robot.height != Robot.height:  # optional keys stay out of files that do not use them
        out["robot"]["height"] = p.robot.height
    if p.mesh is not None:
        path = str(p.mesh.path) if relative_to is None else os.path.relpath(p.mesh.path, relative_to)
        out["mesh"] = {"path": path, "floor": p.mesh.floor}
    if p.home:
        out["home"] = list(p.home)
    if p.movable:
        out["movable"] = list(p.movable)
    return out


def is_problem_document(data: object) -> bool:
    return isinstance(data, dict) and data.get("format") == FORMAT
