"""What a problem's goal names, for drawing: the places to visit and to avoid, the objects, the
places an object must be put at, and the regions."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sgplan.goals.syntax import Formula
    from sgplan.problem import Problem


@dataclass(frozen=True)
class GoalIds:
    """The scene ids a goal names, each once, in the goal's order. `visit` and `avoid` are the
    places of its VisitedPlace atoms under an even and an odd number of negations."""

    visit: tuple[str, ...] = ()
    avoid: tuple[str, ...] = ()
    objects: tuple[str, ...] = ()
    targets: tuple[str, ...] = ()
    regions: tuple[str, ...] = ()

    @property
    def places(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys((*self.visit, *self.avoid, *self.targets)))


def goal_ids(problem: Problem | None) -> GoalIds:
    """The ids `problem`'s goal names (quantifiers grounded over the scene, regions kept)."""
    if problem is None:
        return GoalIds()
    from sgplan.goals.scene import ground_goal

    found: dict[str, dict[str, None]] = {k: {} for k in ("visit", "avoid", "objects", "targets", "regions")}
    _collect(ground_goal(problem.goal, problem.scene, problem.suspicious), True, found)
    return GoalIds(**{k: tuple(v) for k, v in found.items()})


def _collect(f: Formula, positive: bool, found: dict[str, dict[str, None]]) -> None:
    from sgplan.goals.syntax import Atom, Imply, Not, children

    if isinstance(f, Atom):
        for kind, ident in _atom_ids(f, positive):
            found[kind][ident] = None
    elif isinstance(f, Not):
        _collect(f.arg, not positive, found)
    elif isinstance(f, Imply):  # (imply a b) is (or (not a) b)
        _collect(f.left, not positive, found)
        _collect(f.right, positive, found)
    else:
        for g in children(f):
            _collect(g, positive, found)


def _atom_ids(a: object, positive: bool) -> list[tuple[str, str]]:
    from sgplan.goals import syntax as s

    pred, args = a.pred, [str(x) for x in a.args]  # type: ignore[attr-defined]
    if pred == s.VISITED_PLACE:
        return [("visit" if positive else "avoid", args[0])]
    if pred == s.SAFE:
        return [("objects", args[0])]
    if pred == s.OBJECT_AT_PLACE:
        return [("objects", args[0]), ("targets", args[1])]
    if pred == s.VISITED_REGION:
        return [("regions", args[0])]
    if pred == s.OBJECT_IN_REGION:
        return [("objects", args[0]), ("regions", args[1])]
    return []
