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


@dataclass(frozen=True)
class Progress:
    """What the robot has already done (the problem's `"progress"`): goal atoms hold over this
    history and the plan's. `placed`: objects put down, standing at that position whatever the
    scene says; `holding`: the object in the hand when the plan starts."""

    visited: tuple[str, ...] = ()
    inspected: tuple[str, ...] = ()
    holding: str | None = None
    placed: Mapping[str, tuple[float, float]] = field(default_factory=lambda: MappingProxyType({}))
    reported: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "visited", tuple(dict.fromkeys(self.visited)))
        object.__setattr__(self, "inspected", tuple(dict.fromkeys(self.inspected)))
        object.__setattr__(self, "placed", MappingProxyType(dict(self.placed)))

    @property
    def empty(self) -> bool:
        return not (self.visited or self.inspected or self.holding or self.placed or self.reported)

    @property
    def carried(self) -> frozenset[str]:
        """Objects no longer at their scene position: the held one and those put down."""
        return frozenset([*self.placed, *([self.holding] if self.holding else [])])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Progress):
            return NotImplemented
        return (self.visited, self.inspected, self.holding, dict(self.placed), self.reported) == (
            other.visited, other.inspected, other.holding, dict(other.placed), other.reported)

    def __hash__(self) -> int:
        return hash((self.visited, self.inspected, self.holding, tuple(sorted(self.placed.items())), self.reported))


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
    progress: Progress = field(default_factory=Progress)  # what is already done (sgplan.progress)

    def __post_init__(self) -> None:
        object.__setattr__(self, "suspicious", MappingProxyType(dict(self.suspicious)))
        _validate(self)

    @property
    def hazards(self) -> dict[str, float]:
        """The hazard radius of each suspicious object not yet inspected."""
        done = set(self.progress.inspected)
        return {o: h for o, h in self.suspicious.items() if o not in done}

    def object_xy(self, oid: str) -> tuple[float, float]:
        """Where object `oid` stands at the start: where the progress put it down, else its scene
        position (a held object's is the scene's: ask `progress.holding` first)."""
        xy = self.progress.placed.get(oid)
        return xy if xy is not None else self.scene.object_index[oid].xy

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
    if p.movable and p.domain != "retrieval":
        raise ProblemError(f"movable objects need the retrieval domain, not {p.domain!r}")
    for oid in p.movable:
        if oid not in p.scene.object_index:
            raise ProblemError(f"movable object {oid!r} is not in the scene{id_hint(p.scene, 'object', oid)}")
    _check_progress(p)
    _check_start_clear(p)
    for h in p.home:
        if h not in p.scene.place_index:
            raise ProblemError(f"home place {h!r} is not in the scene{id_hint(p.scene, 'place', h)}")
    if not isinstance(p.goal, str) or not p.goal.strip():
        raise ProblemError("goal must be a non-empty formula string")
    from sgplan.goals import ground_goal

    ground_goal(p.goal, p.scene, p.suspicious)  # a GoalError: bad input, exit 2


def _check_progress(p: Problem) -> None:
    """Every id of the progress is the scene's; what is held or put down is movable."""
    pr, scene = p.progress, p.scene
    unknown = [f"place {i!r}" for i in pr.visited if i not in scene.place_index]
    unknown += [f"object {i!r}" for i in (*pr.inspected, *([pr.holding] if pr.holding else []), *pr.placed)
                if i not in scene.object_index]
    if unknown:
        raise ProblemError(f"progress names ids the scene does not have: {', '.join(dict.fromkeys(unknown))}")
    fixed = [o for o in (*([pr.holding] if pr.holding else []), *pr.placed) if o not in p.movable]
    if fixed:
        raise ProblemError(f"progress: object {fixed[0]!r} is held or put down but is not a movable object of the problem")
    risky = [o for o in (*([pr.holding] if pr.holding else []), *pr.placed) if o in p.suspicious and o not in pr.inspected]
    if risky:  # a Pick needs a suspicious object inspected
        raise ProblemError(f"progress: object {risky[0]!r} is held or put down but is suspicious and not inspected")
    if pr.holding is not None and pr.holding in pr.placed:
        raise ProblemError(f"progress: object {pr.holding!r} is both held and put down")


def _check_start_clear(p: Problem) -> None:
    """The start is free by the motion level's own test (`sgplan.space`, with its planning
    margin): clear of every object footprint, the mesh and every hazard disk not yet inspected
    (an object held is none; one put down stands where it was put), so the planner can leave it."""
    held = p.progress.holding
    why = point_conflict(p.scene, p.robot, p.robot.start_xy, hazards=p.hazards, carried=frozenset([held] if held else []),
                         moved=dict(p.progress.placed))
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
        progress=read_progress(data.get("progress", {})),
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


def scene_as_seen(problem: Problem, path: str | Path | None = None) -> SceneGraph:
    """Scene file `path` (default: the problem's own, read again) as `problem` sees it: with the
    problem file's `traversable` terrains and the mesh's obstacles."""
    target = Path(path) if path is not None else problem.scene_path
    if target is None:
        raise ProblemError("the problem names no scene file to read")
    data = read_json(problem.path, ProblemError) if problem.path is not None else {}
    scene = _load_scene(target, data if isinstance(data, dict) else {})
    return with_obstacles_of(problem, scene)


def with_obstacles_of(problem: Problem, scene: SceneGraph) -> SceneGraph:
    """`scene` with `problem`'s mesh obstacles (they come with the problem, not the scene)."""
    mesh = problem.scene.mesh_obstacles
    if scene.mesh_obstacles is mesh or not (mesh or scene.mesh_obstacles):
        return scene
    return scene.with_mesh_obstacles(mesh)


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


def read_progress(raw: Any) -> Progress:
    """`{"visited": [...], "inspected": [...], "holding": id | null, "placed": {id: [x, y]},
    "reported": bool}`, every key optional."""
    if not isinstance(raw, dict):
        raise ProblemError(f"progress must be an object, got {str(raw)[:40]}")
    extra = sorted(set(raw) - {"visited", "inspected", "holding", "placed", "reported"})
    if extra:
        raise ProblemError(f"progress: unknown key {extra[0]!r} (known: visited, inspected, holding, placed, reported)")
    holding, placed, reported = raw.get("holding"), raw.get("placed", {}), raw.get("reported", False)
    if holding is not None and (not isinstance(holding, (str, int)) or isinstance(holding, bool)):
        raise ProblemError(f"progress.holding must be an object id or null, got {str(holding)[:40]}")
    if not isinstance(placed, dict):
        raise ProblemError(f"progress.placed must map object ids to [x, y], got {str(placed)[:40]}")
    if not isinstance(reported, bool):
        raise ProblemError(f"progress.reported must be true or false, got {str(reported)[:40]}")
    return Progress(
        visited=read_ids(raw.get("visited", []), "progress.visited", "place"),
        inspected=read_ids(raw.get("inspected", []), "progress.inspected", "object"),
        holding=None if holding is None else str(holding),
        placed={str(o): _xy(v, f"progress.placed {o!r}") for o, v in placed.items()},
        reported=reported,
    )


def _xy(v: Any, what: str) -> tuple[float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ProblemError(f"{what} must be [x, y], got {str(v)[:40]}")
    return (_float(v[0], what), _float(v[1], what))


def progress_to_dict(pr: Progress) -> dict[str, Any]:
    return {"visited": list(pr.visited), "inspected": list(pr.inspected), "holding": pr.holding,
            "placed": {o: list(xy) for o, xy in pr.placed.items()}, "reported": pr.reported}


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
    if not p.progress.empty:
        out["progress"] = progress_to_dict(p.progress)
    return out


_WRITTEN = frozenset({"format", "name", "scene", "domain", "robot", "suspicious", "goal", "mesh", "home", "movable", "progress"})


def problem_document(p: Problem, relative_to: Path | None = None, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """`problem_to_dict`, keeping the keys of `base` (the document `p` was read from) that the
    Problem does not hold, such as `traversable`, so a rewritten problem means what it meant."""
    out = {k: v for k, v in (base or {}).items() if k not in _WRITTEN}
    return {**problem_to_dict(p, relative_to), **out}


def problem_bytes(p: Problem, path: str | Path, base: dict[str, Any] | None = None) -> bytes:
    """The problem file `p` written at `path` (its file paths relative to that file's directory;
    `-`, standard output: absolute)."""
    import json

    from sgplan.io import is_stdio

    where = None if is_stdio(path) else Path(os.path.abspath(Path(path).parent))
    return (json.dumps(problem_document(p, where, base), indent=1) + "\n").encode("utf-8")


def is_problem_document(data: object) -> bool:
    return isinstance(data, dict) and data.get("format") == FORMAT
