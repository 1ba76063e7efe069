"""What every action of every domain and encoding means to sgplan, in one table.

Compilation, refinement (which motion step an action yields) and the solver's symbolic final
state (which goal atoms an action makes true) read these descriptions; no other module names an
action or an argument position. The verifier does not: it checks the plan's motion steps against
the scene, whatever actions produced them. A test parses the real domain files and fails when a
file and this table disagree (a missing action, another arity).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from sgplan.errors import InputError
from sgplan.goals import OBJECT_AT_PLACE, Atom, object_at, reported, safe, visited
from sgplan.plan import FollowPath, InspectObject, Pick, PlaceObject, Report

Effect = Literal["move", "inspect", "pick", "place", "report"]
Primitive = type[FollowPath] | type[InspectObject] | type[Pick] | type[PlaceObject] | type[Report]


@dataclass(frozen=True)
class ActionSpec:
    """One PDDL action: its parameter types and which argument plays which part.

    Positions index the ground action's arguments. `source`/`target`: the poses a move leaves and
    reaches; `at`: the pose a non-move action needs the robot at; `visits`: the place a move marks
    visited; `place`: the place a non-move action needs the robot in (a report's base; never
    forbidden to the motion level); `object`: the object acted on, which must lie within `needs`
    of the robot; `object_place`: the place the object leaves (pick) or is put into (place);
    `carries`: "take" when the hand starts holding the object, "release" when it lets go;
    `yields`: the class of the motion step refinement emits for it.
    """

    name: str  # spelling in the domain file; Fast Downward lower-cases it
    params: tuple[str, ...]  # PDDL types, in order
    effect: Effect
    source: int | None = None
    target: int | None = None
    at: int | None = None
    visits: int | None = None
    place: int | None = None
    object: int | None = None
    object_place: int | None = None
    needs: Literal["inspect_range", "reach"] | None = None
    carries: Literal["take", "release"] | None = None
    yields: Primitive | None = None

    @property
    def arity(self) -> int:
        return len(self.params)

    @property
    def is_move(self) -> bool:
        return self.effect == "move"

    def goal_effect(self, arg: Callable[[int], str]) -> tuple[frozenset[Atom], str | None]:
        """The goal atoms the action makes true, and the object it lifts (no ObjectAtPlace of it
        holds afterwards); `arg(i)` is the scene id of the ground action's i-th argument."""
        adds: set[Atom] = set()
        if self.visits is not None:
            adds.add(visited(arg(self.visits)))
        if self.effect == "inspect" and self.object is not None:
            adds.add(safe(arg(self.object)))
        if self.effect == "report":
            adds.add(reported())
        if self.carries == "release" and self.object is not None and self.object_place is not None:
            adds.add(object_at(arg(self.object), arg(self.object_place)))
        lifted = arg(self.object) if self.carries == "take" and self.object is not None else None
        return frozenset(adds), lifted


def apply_goal_effect(true: set[Atom], spec: ActionSpec, arg: Callable[[int], str]) -> set[Atom]:
    """`true` after the action: the object it lifts is nowhere, then its atoms hold."""
    adds, lifted = spec.goal_effect(arg)
    if lifted is not None:
        true = {a for a in true if not (a.pred == OBJECT_AT_PLACE and a.args[0] == lifted)}
    return true | adds


def _move(name: str, last: str, visits: bool, *more: str) -> ActionSpec:
    """A move (q1 q2 X ...): X is the target's place (marked visited) or the object it serves."""
    params = ("pose", "pose", last, *more)
    return ActionSpec(name, params, "move", source=0, target=1, visits=2 if visits else None, yields=FollowPath)


_INSPECT = ActionSpec("inspect", ("obj", "pose"), "inspect", at=1, object=0, needs="inspect_range", yields=InspectObject)
_REPORT = ActionSpec("reportHome", ("pose", "place"), "report", at=0, place=1, yields=Report)

_INSPECTION = {
    "relaxed": (
        _move("moveRelaxed", "place", True),
        _move("moveRelaxedToInspect", "obj", False),
        _INSPECT,
        _REPORT,
    ),
    "direct": (
        _move("move", "place", True),
        _move("moveToInspect", "obj", False),
        _INSPECT,
        _REPORT,
    ),
}

_PICK = ActionSpec(
    "pick", ("obj", "pose", "place"), "pick", at=1, object=0, object_place=2, needs="reach", carries="take", yields=Pick
)
_PLACE = ActionSpec(
    "putDown", ("obj", "pose", "place"), "place", at=1, object=0, object_place=2, needs="reach", carries="release", yields=PlaceObject
)
_RETRIEVAL = {
    "relaxed": (
        *_INSPECTION["relaxed"],
        _move("moveRelaxedToGrasp", "obj", False),
        _move("moveRelaxedToPlace", "obj", False, "place"),
        _PICK,
        _PLACE,
    ),
    "direct": (
        *_INSPECTION["direct"],
        _move("moveToGrasp", "obj", False),
        _move("moveToPlace", "obj", False, "place"),
        _PICK,
        _PLACE,
    ),
}

ACTIONS: dict[tuple[str, str], tuple[ActionSpec, ...]] = {
    **{("inspection", enc): specs for enc, specs in _INSPECTION.items()},
    **{("retrieval", enc): specs for enc, specs in _RETRIEVAL.items()},
}


def domain_file(domain: str, encoding: str) -> str:
    """The file name under domains/ that holds `domain` in `encoding`."""
    return f"{domain}-{encoding}.pddl"


def actions_of(domain: str, encoding: str) -> tuple[ActionSpec, ...]:
    try:
        return ACTIONS[(domain, encoding)]
    except KeyError:
        known = ", ".join(f"{d}/{e}" for d, e in ACTIONS)
        raise InputError(f"no actions for domain {domain!r} in encoding {encoding!r} (known: {known})") from None


def action_index(domain: str, encoding: str) -> dict[str, ActionSpec]:
    """Lower-case name -> description (PDDL names are case-insensitive)."""
    return {a.name.lower(): a for a in actions_of(domain, encoding)}


def spec_of(name: str, domain: str, encoding: str) -> ActionSpec:
    """The description of a ground action's name; InputError for a name the domain lacks."""
    spec = action_index(domain, encoding).get(name.lower())
    if spec is None:
        raise InputError(f"action {name!r} is not in the {domain} domain ({encoding} encoding)")
    return spec

