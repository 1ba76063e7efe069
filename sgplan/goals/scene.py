"""Goals against a scene: id checks and region expansion."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING

from sgplan.errors import GoalError
from sgplan.goals.syntax import PREDICATES, REGION_ATOMS, Atom, Formula, Imply, Not, Or, atoms_of, format_goal, parse_goal

if TYPE_CHECKING:
    from sgplan.scene.model import SceneGraph


def check_goal(f: Formula, scene: SceneGraph, suspicious: Iterable[str] | Mapping[str, object] = ()) -> None:
    """GoalError naming the first id the scene lacks, or a Safe of a non-suspicious object."""
    susp = set(suspicious)
    for a in atoms_of(f):
        for kind, v in zip(PREDICATES[a.pred], a.args):
            if kind == "place" and v not in scene.place_index:
                raise GoalError(f"unknown place id {v!r} in {format_goal(a)}")
            if kind == "object" and v not in scene.object_index:
                raise GoalError(f"unknown object id {v!r} in {format_goal(a)}")
            if kind == "region" and v not in scene.region_index:
                raise GoalError(f"unknown region id {v!r} in {format_goal(a)}")
        if a.pred == "Safe" and a.args[0] not in susp:
            raise GoalError(f"Safe({a.args[0]}): {a.args[0]} is not suspicious")


def read_goal(text: str, scene: SceneGraph, suspicious: Iterable[str] | Mapping[str, object] = ()) -> Formula:
    """Parse, check against the scene and expand region atoms: the goal every stage plans for."""
    f = parse_goal(text)
    check_goal(f, scene, suspicious)
    return expand_regions(f, scene)


def expand_regions(f: Formula, scene: SceneGraph) -> Formula:
    """`f` with each region atom replaced by the disjunction of its place atoms: (VisitedRegion R)
    is (or (VisitedPlace p) ...) over R's places, (ObjectInRegion O R) the same with ObjectAtPlace.
    GoalError for a region without places (the atom could never hold)."""
    if isinstance(f, Atom):
        place_pred = REGION_ATOMS.get(f.pred)
        if place_pred is None:
            return f
        *head, region = f.args
        places = [p.id for p in scene.places if p.region == region]
        if not places:
            raise GoalError(f"region {region!r} in {format_goal(f)} has no places")
        atoms = tuple(Atom(place_pred, (*head, p)) for p in places)
        return atoms[0] if len(atoms) == 1 else Or(atoms)
    if isinstance(f, Not):
        return Not(expand_regions(f.arg, scene))
    if isinstance(f, Imply):
        return Imply(expand_regions(f.left, scene), expand_regions(f.right, scene))
    return type(f)(tuple(expand_regions(a, scene) for a in f.args))

