"""The command-line inputs `sgplan solve` and its batch share: `--start`, `--suspicious`,
`--movable` and the robot's sizes (`SceneInputs`), read against a scene, laid over a problem
file's own fields (`override`), or made into a problem on a bare scene (`build_problem`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sgplan.errors import InputError, ProblemError

if TYPE_CHECKING:
    from sgplan.problem import Problem, Robot
    from sgplan.scene.model import SceneGraph


@dataclass(frozen=True)
class SceneInputs:
    """The command line's robot and objects, the defaults of every line on a bare scene."""

    start: str | None
    suspicious: str | None
    hazard_radius: float
    radius: float
    inspect_range: float
    movable: str | None = None



def parse_xy(text: str) -> tuple[float, float, float]:
    from sgplan.scene.native import MAX_COORD

    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--start: expected X,Y or a place or object id, got {text!r}") from None
    if not all(abs(v) <= MAX_COORD for v in vals):  # NaN fails this too
        raise InputError(f"--start: coordinates must be finite, |value| <= {MAX_COORD:g}, got {text!r}")
    if len(vals) not in (2, 3):
        raise InputError(f"--start: expected X,Y, got {text!r}")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def start_xyz(text: str, scene: SceneGraph, robot: Robot, hazards: dict[str, float]) -> tuple[float, float, float]:
    """--start X,Y, or a place or object id: a clear point in the place, or beside the object."""
    if text in scene.place_index or text in scene.object_index:
        from sgplan.motion.starts import clear_start

        return (*clear_start(scene, robot, text, hazards), 0.0)
    try:
        return parse_xy(text)
    except InputError as e:
        from sgplan.suggest import hint

        ids = [*scene.place_index, *scene.object_index]
        raise InputError(f"{e}{hint(text, ids, 'place and object ids')}") from None


def id_list(text: str | None) -> tuple[str, ...]:
    """A comma-separated option's ids, blanks dropped, each once, in order."""
    return tuple(dict.fromkeys(s.strip() for s in (text or "").split(",") if s.strip()))


def hazards(suspicious: str | None, hazard_radius: float) -> dict[str, float]:
    """`--suspicious O1,O2` with `--hazard-radius`."""
    return dict.fromkeys(id_list(suspicious), hazard_radius)


def movable_fields(movable: str | None) -> dict[str, object]:
    """`--movable O1,O2`: those objects, and the retrieval domain that moves them (a problem
    without movable objects keeps its own domain)."""
    ids = id_list(movable)
    return {"movable": ids, "domain": "retrieval"} if ids else {} if movable is None else {"movable": ()}


def override(problem: Problem, file: str, start: str | None, goal: str | None, suspicious: str | None,
             hazard_radius: float, movable: str | None = None) -> Problem:
    """A problem file with what the command line gives in place of its start, goal, suspicious
    or movable objects (checked against its scene as the file's own fields are)."""
    changes: dict[str, object] = movable_fields(movable)
    if goal is not None:
        changes["goal"] = goal
    if suspicious is not None:
        changes["suspicious"] = hazards(suspicious, hazard_radius)
    disks = changes.get("suspicious", problem.suspicious)
    if start is not None:
        changes["robot"] = dataclasses.replace(problem.robot, start=start_xyz(start.strip(), problem.scene, problem.robot, disks))  # type: ignore[arg-type]
    if not changes:
        return problem
    try:
        return dataclasses.replace(problem, **changes)  # type: ignore[arg-type]
    except ProblemError as e:
        raise ProblemError(f"{file}: {e}") from None


def build_problem(file: str, goal: str | None, inputs: SceneInputs) -> Problem:
    """The problem `sgplan solve` plans for: a problem file with the command line's overrides,
    or a bare scene with the command line's start, goal, robot and objects."""
    from sgplan.load import load_any
    from sgplan.problem import Problem, Robot

    start, suspicious, hazard_radius = inputs.start, inputs.suspicious, inputs.hazard_radius
    radius, inspect_range, movable = inputs.radius, inputs.inspect_range, inputs.movable
    scene, problem = load_any(file)
    if problem is not None:
        return override(problem, file, start, goal, suspicious, hazard_radius, movable)
    if start is None or goal is None:
        raise InputError(f"{file}: a scene file needs --start X,Y and --goal '(...)'")
    susp = hazards(suspicious, hazard_radius)
    robot = Robot(start=(0.0, 0.0, 0.0), radius=radius, inspect_range=inspect_range)
    robot = dataclasses.replace(robot, start=start_xyz(start.strip(), scene, robot, susp))
    try:
        return Problem(scene=scene, robot=robot, goal=goal, suspicious=susp, scene_path=Path(file).resolve(), name=Path(file).stem,
                       **movable_fields(movable))  # type: ignore[arg-type]
    except ProblemError as e:
        raise ProblemError(f"{file}: {e}") from None
