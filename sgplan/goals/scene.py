"""Goals against a scene: quantifier expansion over labels, id checks and region expansion.

Labels as types: in `(exists (?r - lounge) ...)` the type `lounge` names every node of one layer
whose label matches `lounge` (`sgplan.scene.listing.label_ids`: the whole label, case-insensitively;
a label with spaces is written quoted, `"room 0"`). The layer is the kind of argument the variable
fills (a region in `VisitedRegion`, an object in `Safe`, ...). The types `place`, `object` and
`region` name every node of their layer. Nodes are taken in scene order.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING

from sgplan.errors import GoalError
from sgplan.goals.parse import parse_goal
from sgplan.goals.syntax import (
    KINDS, PREDICATES, REGION_ATOMS, SAFE, And, Atom, Exists, Forall, Formula, Imply, Not, Or, Param,
    Quantifier, Var, atoms_of, children, format_goal, format_params, var_kinds,
)
from sgplan.scene.listing import id_hint, label_hint, label_ids, layer_labels

if TYPE_CHECKING:
    from sgplan.scene.model import SceneGraph

MAX_EXPANSION = 50_000  # atoms a goal may have once its quantifiers are expanded


def _head(q: Exists | Forall) -> str:
    return f"({'exists' if isinstance(q, Exists) else 'forall'} {format_params(q.params)} ...)"


class _Domains:
    """The ids each (layer, type) names, looked up once per expansion."""

    def __init__(self, scene: SceneGraph) -> None:
        self.scene = scene
        self.cache: dict[tuple[str, str], tuple[str, ...]] = {}

    def ids(self, q: Exists | Forall, param: Param) -> tuple[str, ...]:
        kind = _kind_of(q, param[0])
        key = (kind, param[1].casefold())
        if key not in self.cache:
            self.cache[key] = self._lookup(q, kind, param[1])
        return self.cache[key]

    def _lookup(self, q: Exists | Forall, kind: str, typ: str) -> tuple[str, ...]:
        if typ.casefold() in KINDS:
            ids = tuple(i for i, _ in layer_labels(self.scene, kind))
            if not ids:
                raise GoalError(f"the scene has no {kind} for {_head(q)}")
            return ids
        ids = label_ids(self.scene, kind, typ)
        if not ids:
            raise GoalError(f"unknown {kind} label {typ!r} in {_head(q)}{label_hint(self.scene, kind, typ)}")
        return ids


def _kind_of(q: Exists | Forall, v: Var) -> str:
    kinds = var_kinds(q.body, v)
    if len(kinds) != 1:  # the parser reports these; a formula built in code may still have them
        raise GoalError(f"variable ?{v.name} in {_head(q)} must stand for one kind of node, not {sorted(kinds)}")
    return kinds.pop()


def _has_quantifier(f: Formula) -> bool:
    return isinstance(f, Quantifier) or any(_has_quantifier(g) for g in children(f))


def _size(f: Formula, dom: _Domains) -> int:
    """Atoms of the expansion, counted without building it."""
    if isinstance(f, Atom):
        return 1
    if isinstance(f, Quantifier):
        return math.prod(len(dom.ids(f, p)) for p in f.params) * _size(f.body, dom)
    return sum(_size(g, dom) for g in children(f))


def expand_quantifiers(f: Formula, scene: SceneGraph) -> Formula:
    """`f` with each (exists (?v - T ...) F) replaced by the disjunction of F over every binding of
    its variables to the nodes T names (forall: the conjunction; one binding: F itself; several
    variables: one disjunction over their product, the last variable varying fastest).
    GoalError for an unknown label or an expansion of more than MAX_EXPANSION atoms."""
    if not _has_quantifier(f):
        return f
    dom = _Domains(scene)
    n = _size(f, dom)
    if n > MAX_EXPANSION:
        raise GoalError(f"goal expands to {n:,} atoms over the scene (at most {MAX_EXPANSION:,}): quantify over fewer nodes")
    return _ground(f, {}, dom)


def _ground(f: Formula, env: Mapping[str, str], dom: _Domains) -> Formula:
    # env maps variable names (str keys: hashing the Var dataclass was most of the time) to ids
    if isinstance(f, Atom):
        return _ground_atom(f, env)
    if isinstance(f, Not):
        return Not(_ground(f.arg, env, dom))
    if isinstance(f, Imply):
        return Imply(_ground(f.left, env, dom), _ground(f.right, env, dom))
    if isinstance(f, Quantifier):
        names = [v.name for v, _ in f.params]
        combos = itertools.product(*(dom.ids(f, p) for p in f.params))
        parts = tuple(_ground(f.body, {**env, **dict(zip(names, c))}, dom) for c in combos)
        return parts[0] if len(parts) == 1 else (Or(parts) if isinstance(f, Exists) else And(parts))
    return type(f)(tuple(_ground(a, env, dom) for a in f.args))


def _ground_atom(a: Atom, env: Mapping[str, str]) -> Atom:
    try:
        return Atom(a.pred, tuple(env[t.name] if isinstance(t, Var) else t for t in a.args))
    except KeyError as e:
        raise GoalError(f"variable ?{e.args[0]} in {format_goal(a)} is not bound by an enclosing exists/forall") from None


def check_goal(f: Formula, scene: SceneGraph, suspicious: Iterable[str] | Mapping[str, object] = ()) -> None:
    """GoalError naming the first id the scene lacks, or a Safe of a non-suspicious object, in a
    ground formula (quantifiers expanded)."""
    susp = set(suspicious)
    for a in atoms_of(f):
        for kind, v in zip(PREDICATES[a.pred], a.args):
            if v not in (scene.place_index if kind == "place" else scene.object_index if kind == "object" else scene.region_index):
                raise GoalError(f"unknown {kind} id {v!r} in {format_goal(a)}{id_hint(scene, kind, v)}")
        if a.pred == SAFE and a.args[0] not in susp:
            raise GoalError(f"Safe({a.args[0]}): {a.args[0]} is not suspicious")


def ground_goal(text: str, scene: SceneGraph, suspicious: Iterable[str] | Mapping[str, object] = ()) -> Formula:
    """Parse, expand the quantifiers over the scene and check the ids: the goal as the user meant
    it, over scene ids (region atoms kept)."""
    f = expand_quantifiers(parse_goal(text), scene)
    check_goal(f, scene, suspicious)
    return f


def read_goal(text: str, scene: SceneGraph, suspicious: Iterable[str] | Mapping[str, object] = ()) -> Formula:
    """`ground_goal` with region atoms expanded: the goal every stage plans for."""
    return expand_regions(ground_goal(text, scene, suspicious), scene)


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
    if isinstance(f, Quantifier):
        raise TypeError("expand_regions needs a ground formula (expand quantifiers first)")
    return type(f)(tuple(expand_regions(a, scene) for a in f.args))
