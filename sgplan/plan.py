"""The plan format `sgplan-plan/1`: status, PDDL actions, the executable motion sequence, stats,
and for a plan that is not solved the explanation (`sgplan.explanation`)."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Union

from sgplan.errors import InputError
from sgplan.explanation import Reason, reason_from_dict, reason_to_dict
from sgplan.io import atomic_write_bytes, read_json

FORMAT = "sgplan-plan/1"
_FLAT_LIST = re.compile(r"\[((?:\s*-?[0-9][0-9.eE+-]*,)*\s*-?[0-9][0-9.eE+-]*)\s*\]")  # numbers only
STATUSES = ("solved", "infeasible", "timeout", "error")
XY = tuple[float, float]
# The largest geometric slack (metres) a check of a plan may allow: more would accept plans that
# clip walls and hazards. Here, not in sgplan.verify, so `validate --help` need not import shapely.
MAX_TOLERANCE = 0.01


@dataclass(frozen=True)
class FollowPath:
    path: tuple[XY, ...]
    type: Literal["FollowPath"] = "FollowPath"


@dataclass(frozen=True)
class InspectObject:
    object: str
    type: Literal["InspectObject"] = "InspectObject"


@dataclass(frozen=True)
class Pick:
    """Take `object` into the hand; `robot` (optional) is where the robot's centre stands."""

    object: str
    robot: XY | None = None
    type: Literal["Pick"] = "Pick"


@dataclass(frozen=True)
class PlaceObject:
    """Put the held `object` down with its centre at `position`; `robot` as for Pick."""

    object: str
    position: XY
    robot: XY | None = None
    type: Literal["Place"] = "Place"


@dataclass(frozen=True)
class Report:
    """reportHome executed: valid only while the robot's centre is in one of the problem's home places."""

    type: Literal["Report"] = "Report"


MotionStep = Union[FollowPath, InspectObject, Pick, PlaceObject, Report]


@dataclass(frozen=True)
class Action:
    """A ground PDDL action as the task planner returned it, args as scene ids where known."""

    name: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class Plan:
    status: str
    actions: tuple[Action, ...] = ()
    motion: tuple[MotionStep, ...] = ()
    stats: dict[str, Any] = field(default_factory=dict)
    message: str = ""
    explanation: tuple[Reason, ...] = ()  # why not solved: never empty when status != "solved"
    repair: dict[str, Any] | None = None  # a repaired plan's account (sgplan.repair): done, kept, refined, ...

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"format": FORMAT, "status": self.status, "message": self.message}
        if self.explanation or self.status != "solved":
            out["explanation"] = [reason_to_dict(r) for r in self.explanation]
        if self.repair is not None:
            out["repair"] = dict(self.repair)
        out["actions"] = [{"name": a.name, "args": list(a.args)} for a in self.actions]
        out["motion"] = [_step_to_dict(s) for s in self.motion]
        out["stats"] = self.stats
        return out

    def to_json(self) -> str:
        # Indented for reading, but each point on one line: a city
        # path has hundreds of points.
        text = json.dumps(self.to_dict(), indent=1)
        return _FLAT_LIST.sub(lambda m: "[" + ", ".join(x.strip() for x in m.group(1).split(",")) + "]", text)


def path_length(motion: Sequence[MotionStep]) -> float:
    """Metres the robot's centre drives: the sum of the FollowPath polylines."""
    return sum(math.dist(a, b) for s in motion if isinstance(s, FollowPath) for a, b in zip(s.path[:-1], s.path[1:]))


def _step_to_dict(s: MotionStep) -> dict[str, Any]:
    # Coordinates are written unrounded (shortest repr, exact on reading back): the plan that
    # was verified is exactly the plan that `validate` reads.
    if isinstance(s, FollowPath):
        return {"type": s.type, "path": [[float(x), float(y)] for x, y in s.path]}
    if isinstance(s, Report):
        return {"type": s.type}
    out: dict[str, Any] = {"type": s.type, "object": s.object}
    if isinstance(s, PlaceObject):
        out["position"] = [float(s.position[0]), float(s.position[1])]
    if isinstance(s, (Pick, PlaceObject)) and s.robot is not None:
        out["robot"] = [float(s.robot[0]), float(s.robot[1])]
    return out


def _robot_at(step: dict[str, Any], i: int) -> XY | None:
    return _xy(step["robot"], f"motion[{i}].robot") if "robot" in step else None


def _xy(v: Any, what: str) -> XY:
    if not isinstance(v, (list, tuple)) or len(v) < 2 or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v[:2]):
        raise InputError(f"{what}: expected [x, y], got {str(v)[:60]}")
    try:
        return (float(v[0]), float(v[1]))
    except OverflowError:
        raise InputError(f"{what}: coordinate out of range in {str(v)[:60]}") from None


def _list(d: dict[str, Any], key: str) -> list[Any]:
    v = d.get(key, [])
    if not isinstance(v, list):
        raise InputError(f"{key!r} must be a list, got {str(v)[:40]}")
    return v


def _id(v: Any, what: str) -> str:
    if not isinstance(v, (str, int)) or isinstance(v, bool):
        raise InputError(f"{what}: expected an id, got {str(v)[:40]}")
    return str(v)


def plan_from_dict(d: Any) -> Plan:
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise InputError(f"not a {FORMAT} document")
    status = d.get("status")
    if status not in STATUSES:
        raise InputError(f"plan status must be one of {', '.join(STATUSES)}, got {status!r}")
    steps: list[MotionStep] = []
    for i, s in enumerate(_list(d, "motion")):
        if not isinstance(s, dict):
            raise InputError(f"motion[{i}]: expected an object")
        t = s.get("type")
        try:
            if t == "FollowPath":
                path = s["path"]
                if not isinstance(path, list) or not path:
                    raise InputError(f"motion[{i}]: FollowPath needs a non-empty path")
                steps.append(FollowPath(tuple(_xy(p, f"motion[{i}].path") for p in path)))
            elif t == "InspectObject":
                steps.append(InspectObject(_id(s["object"], f"motion[{i}].object")))
            elif t == "Pick":
                steps.append(Pick(_id(s["object"], f"motion[{i}].object"), _robot_at(s, i)))
            elif t == "Place":
                place = _xy(s["position"], f"motion[{i}].position")
                steps.append(PlaceObject(_id(s["object"], f"motion[{i}].object"), place, _robot_at(s, i)))
            elif t == "Report":
                steps.append(Report())
            else:
                raise InputError(f"motion[{i}]: unknown step type {t!r}")
        except KeyError as e:
            raise InputError(f"motion[{i}]: missing field {e.args[0]!r}") from None
    actions = []
    for a in _list(d, "actions"):
        if not isinstance(a, dict) or "name" not in a:
            raise InputError(f"actions: malformed entry {str(a)[:60]}")
        args = a.get("args", [])
        if not isinstance(args, list):
            raise InputError(f"actions: 'args' of {str(a['name'])[:40]!r} must be a list, got {str(args)[:40]}")
        actions.append(Action(str(a["name"]), tuple(str(x) for x in args)))
    stats = d.get("stats", {})
    # Plans written before the field existed have none: read as an empty explanation.
    why = tuple(reason_from_dict(r, f"explanation[{i}]") for i, r in enumerate(_list(d, "explanation")))
    repair = d.get("repair")
    if repair is not None and not isinstance(repair, dict):
        raise InputError(f"'repair' must be an object, got {str(repair)[:40]}")
    return Plan(status=status, actions=tuple(actions), motion=tuple(steps), stats=stats if isinstance(stats, dict) else {},
                message=str(d.get("message", "")), explanation=why, repair=repair)


def load_plan(path: str | Path) -> Plan:
    try:
        return plan_from_dict(read_json(path, InputError))
    except InputError as e:
        msg = str(e)
        raise InputError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def plan_bytes(plan: Plan) -> bytes:
    """The plan file's contents (UTF-8 JSON, one final newline)."""
    return (plan.to_json() + "\n").encode("utf-8")


def write_plan(plan: Plan, path: str | Path) -> None:
    atomic_write_bytes(path, plan_bytes(plan))
