"""Why a plan is not solved: the reasons a plan's `explanation` lists, and their JSON (part of the
plan format; `sgplan.solve.explain` finds the reasons).

Every plan whose status is not `solved` carries at least one reason. Each reason names the scene
ids it speaks of in its own fields (`place`, `places`, `object`, `objects`, `clause`), so a tool
can draw or check them without parsing `message`, the one-line summary for people.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Union

from sgplan.errors import InputError

XY = tuple[float, float]


@dataclass(frozen=True)
class Cut:
    """Goal clause `clause` asks to visit `place`, and every place-graph path from the start to
    it enters one of the avoided `places` (the cut that separates them). `place` None: the
    clause avoids `places` and the robot starts in them. `clause` None: the goal's DNF is too
    large to number its clauses."""

    clause: int | None
    place: str | None
    places: tuple[str, ...]
    message: str = ""
    kind: ClassVar[str] = "cut"


@dataclass(frozen=True)
class _Occupied:
    """`place` has no free spot: `objects` (and the mesh, when `mesh`) occupy it."""

    place: str
    objects: tuple[str, ...] = ()
    mesh: bool = False
    message: str = ""


class Covered(_Occupied):
    """Goal place `place` has no free spot for the robot's centre: fixed `objects` (and the mesh,
    when `mesh`) cover it."""

    kind: ClassVar[str] = "covered"


@dataclass(frozen=True)
class NoPose(_Occupied):
    """No free spot in `place` for the robot (`object` None) or for `object` put down there;
    `objects` (and the mesh, when `mesh`) occupy it. `proved`: the pose's free region is empty
    (with the fixed obstacles alone, or with the named objects where they stand); false for a
    guess (where objects the skeleton put down left no room, or the sampler gave up)."""

    object: str | None = None
    proved: bool = True
    kind: ClassVar[str] = "no_pose"


@dataclass(frozen=True)
class Blocked:
    """No trajectory from `source` to `target` (places) even with every movable object moved and
    every suspicious one inspected; the free space ends in `places`. `path`: the failing move's
    end points, for drawing."""

    source: str
    target: str
    places: tuple[str, ...] = ()
    path: tuple[XY, ...] = ()
    message: str = ""
    kind: ClassVar[str] = "blocked"


@dataclass(frozen=True, kw_only=True)
class _About:
    """The scene ids a reason of the solver's search names, and its one-line `message`."""

    objects: tuple[str, ...] = ()
    places: tuple[str, ...] = ()
    message: str = ""


@dataclass(frozen=True)
class UnsolvableTask(_About):
    """The task planner proved the task has no plan; `facts` are the learnt facts (PDDL text over
    scene ids) that made it so, naming `objects` and `places`."""

    facts: tuple[str, ...] = ()
    kind: ClassVar[str] = "unsolvable_task"


@dataclass(frozen=True)
class Timeout(_About):
    """The time limit ran out while the solver was `doing` this, on goal clause `clause` (index
    into the goal's DNF; None when not known), about `places` and `objects`."""

    doing: str
    clause: int | None = None
    kind: ClassVar[str] = "timeout"


@dataclass(frozen=True)
class Violated:
    """Goal clause `clause` (index into the goal's DNF; None when it is too large to number)
    requires `place` never to be visited, and the progress already visited it: the clause is
    false for good."""

    clause: int | None
    place: str
    message: str = ""
    kind: ClassVar[str] = "violated"


Reason = Union[Cut, Covered, NoPose, Blocked, UnsolvableTask, Timeout, Violated]
KINDS: dict[str, type] = {c.kind: c for c in (Cut, Covered, NoPose, Blocked, UnsolvableTask, Timeout, Violated)}


def reason_to_dict(r: Reason) -> dict[str, Any]:
    out: dict[str, Any] = {"kind": r.kind}
    for f in fields(r):
        v = getattr(r, f.name)
        out[f.name] = [list(p) for p in v] if f.name == "path" else list(v) if isinstance(v, tuple) else v
    return out


def _id(v: Any, what: str) -> str:
    if not isinstance(v, (str, int)) or isinstance(v, bool):
        raise InputError(f"{what}: expected an id, got {str(v)[:40]}")
    return str(v)


def _ids(v: Any, what: str) -> tuple[str, ...]:
    if not isinstance(v, list):
        raise InputError(f"{what}: expected a list of ids, got {str(v)[:40]}")
    return tuple(_id(x, what) for x in v)


def _int_or_none(v: Any, what: str) -> int | None:
    if v is not None and (not isinstance(v, int) or isinstance(v, bool)):
        raise InputError(f"{what}: expected an integer, got {str(v)[:40]}")
    return v


def _int(v: Any, what: str) -> int:
    if v is None:
        raise InputError(f"{what}: expected an integer, got null")
    return _int_or_none(v, what)  # type: ignore[return-value]


def _bool(v: Any, what: str) -> bool:
    if not isinstance(v, bool):
        raise InputError(f"{what}: expected true or false, got {str(v)[:40]}")
    return v


def _points(v: Any, what: str) -> tuple[XY, ...]:
    ok = isinstance(v, list) and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in p) for p in v)
    if not ok:
        raise InputError(f"{what}: expected a list of [x, y], got {str(v)[:60]}")
    return tuple((float(p[0]), float(p[1])) for p in v)


# One reader per field annotation (the annotations are strings under `from __future__ import annotations`).
_READERS: dict[str, Callable[[Any, str], Any]] = {
    "str": _id,
    "str | None": lambda v, w: None if v is None else _id(v, w),
    "tuple[str, ...]": _ids,
    "int": _int,
    "int | None": _int_or_none,
    "bool": _bool,
    "tuple[XY, ...]": _points,
}


def reason_from_dict(d: Any, what: str = "explanation") -> Reason:
    if not isinstance(d, dict):
        raise InputError(f"{what}: expected an object, got {str(d)[:40]}")
    cls = KINDS.get(d.get("kind"))  # type: ignore[arg-type]
    if cls is None:
        raise InputError(f"{what}: unknown reason kind {str(d.get('kind'))[:40]!r} (one of {', '.join(KINDS)})")
    values: dict[str, Any] = {}
    for f in fields(cls):
        if f.name == "message":
            values[f.name] = str(d.get("message", ""))
        elif f.name in d:
            values[f.name] = _READERS[str(f.type)](d[f.name], f"{what}.{f.name}")
        elif f.default is f.default_factory:  # dataclasses.MISSING for both: a required field
            raise InputError(f"{what}: a {cls.kind} reason needs {f.name!r}")
    return cls(**values)  # type: ignore[no-any-return]


def summary_line(r: Reason) -> str:
    """One readable line: the kind and the message, or the kind and the ids without a message."""
    if r.message:
        return f"{r.kind}: {r.message}"
    named = [f"{f.name} {', '.join(v) if isinstance(v, tuple) else v}" for f in fields(r)
             if f.name not in ("message", "path") and (v := getattr(r, f.name)) is not None and v != () and v is not False]
    return f"{r.kind}: {'; '.join(named)}"
