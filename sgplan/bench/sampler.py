"""A seeded sampler of DNF goals of the paper's complexity (N clauses of K literals)."""

from __future__ import annotations

import random
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

from sgplan.errors import GoalError
from sgplan.goals import And, Atom, Formula, Not, Or, safe, visited

if TYPE_CHECKING:
    from sgplan.scene.model import SceneGraph

KINDS = ("visit", "avoid", "inspect")


def sample_goal(
    scene: SceneGraph,
    suspicious: Iterable[str] | Mapping[str, object],
    start_place: str,
    clauses: int,
    literals: int,
    seed: int,
    kinds: Sequence[str] = KINDS,
) -> Formula:
    """A DNF goal (Or of `clauses` Ands of `literals` literals each), reproducible from `seed`.

    visit -> (VisitedPlace p), avoid -> (not (VisitedPlace p)), inspect -> (Safe o). Places are
    traversable, reachable from the start place and never the start place itself (visiting it
    is trivially true, avoiding it impossible). Literals of one clause use distinct atoms, so a
    clause never contradicts itself.
    """
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        raise GoalError(f"unknown goal literal kind {unknown[0] if unknown else '(none)'!r} (known: {', '.join(KINDS)})")
    if clauses < 1 or literals < 1:
        raise GoalError(f"need at least one clause and one literal, got clauses={clauses} literals={literals}")
    if start_place not in scene.place_index:
        raise GoalError(f"unknown place id {start_place!r}")
    rng = random.Random(seed)
    places = [p for p in scene.reachable(start_place) if p != start_place]
    objs = sorted(o for o in suspicious if o in scene.object_index)
    avail = [k for k in kinds if (objs if k == "inspect" else places)]
    if not avail:
        raise GoalError("no place or suspicious object to build goal literals from")
    n_atoms = (len(places) if ("visit" in avail or "avoid" in avail) else 0) + (len(objs) if "inspect" in avail else 0)
    if n_atoms < literals:
        raise GoalError(f"cannot build {literals} distinct literals: only {n_atoms} candidate atoms")
    terms: list[Formula] = []
    for _ in range(clauses):
        used: set[Atom] = set()
        lits: list[Formula] = []
        while len(lits) < literals:
            kind = rng.choice(avail)
            atom = safe(rng.choice(objs)) if kind == "inspect" else visited(rng.choice(places))
            if atom in used:
                continue
            used.add(atom)
            lits.append(Not(atom) if kind == "avoid" else atom)
        terms.append(And(tuple(lits)))
    return Or(tuple(terms))
