"""Goal syntax: the immutable formula AST, the printer and queries (the parser: `sgplan.goals.parse`).

Syntax (PDDL goal style, case-insensitive keywords, predicates and variables):
    (and F...) (or F...) (not F) (imply F G)
    (exists (?v - T ...) F) (forall (?v - T ...) F)
    (VisitedPlace p) (Safe o) (ObjectAtPlace o p) (Reported) (VisitedRegion r) (ObjectInRegion o r)
A quantifier's type T is a scene label or one of the kinds `place`, `object`, `region`;
`sgplan.goals.scene.expand_quantifiers` grounds quantifiers over the scene and `expand_regions`
rewrites the region atoms over the region's places. Ids are bare tokens, or double-quoted strings
(``"a b"``, with ``\\"`` and ``\\\\`` escapes) when they contain spaces, parentheses, semicolons or
quotes or begin with ``?`` (a bare ``?v`` is a variable). The printer quotes exactly those ids, so
``parse_goal(format_goal(f)) == f`` for every formula.
"""

from __future__ import annotations

import re
from collections.abc import Set
from dataclasses import dataclass
from typing import Union


# The goal predicates' canonical spellings: the one place they are written (with the domain files
# and sgplan.compile.actions); every other module names them through these constants.
VISITED_PLACE = "VisitedPlace"
SAFE = "Safe"
OBJECT_AT_PLACE = "ObjectAtPlace"
REPORTED = "Reported"
VISITED_REGION = "VisitedRegion"
OBJECT_IN_REGION = "ObjectInRegion"
# canonical spelling and arity; the first argument kind per position
PREDICATES: dict[str, tuple[str, ...]] = {
    VISITED_PLACE: ("place",),
    SAFE: ("object",),
    OBJECT_AT_PLACE: ("object", "place"),
    REPORTED: (),
    VISITED_REGION: ("region",),
    OBJECT_IN_REGION: ("object", "region"),
}
# region atom -> the place atom it stands for, one per place of the region (argument order kept)
REGION_ATOMS = {VISITED_REGION: VISITED_PLACE, OBJECT_IN_REGION: OBJECT_AT_PLACE}
KINDS = ("place", "object", "region")  # the quantifier types that mean every node of a layer


@dataclass(frozen=True)
class Var:
    """A quantified variable, `?name` in the text; the name is kept lower-case."""

    name: str


Term = Union[str, Var]  # an atom argument: a scene id, or a variable inside its quantifier


@dataclass(frozen=True)
class Atom:
    pred: str
    args: tuple[Term, ...] = ()


@dataclass(frozen=True)
class Not:
    arg: Formula


@dataclass(frozen=True)
class And:
    args: tuple[Formula, ...]


@dataclass(frozen=True)
class Or:
    args: tuple[Formula, ...]


@dataclass(frozen=True)
class Imply:
    left: Formula
    right: Formula


Param = tuple[Var, str]  # a variable and its type as written (a label or a kind)


@dataclass(frozen=True)
class _Quantified:
    """A typed quantifier: `params` bound over the scene's nodes of their types in `body`."""

    params: tuple[Param, ...]
    body: Formula


class Exists(_Quantified):
    """Some binding of `params` makes `body` true (a disjunction once expanded)."""


class Forall(_Quantified):
    """Every binding of `params` makes `body` true (a conjunction once expanded)."""


Formula = Union[Atom, Not, And, Or, Imply, Exists, Forall]
Quantifier = (Exists, Forall)


def visited(place: str) -> Atom:
    return Atom(VISITED_PLACE, (place,))


def safe(obj: str) -> Atom:
    return Atom(SAFE, (obj,))


def object_at(obj: str, place: str) -> Atom:
    return Atom(OBJECT_AT_PLACE, (obj, place))


def reported() -> Atom:
    return Atom(REPORTED, ())


MAX_DEPTH = 100  # nesting of connectives; every walk over a formula recurses this deep
_BARE = re.compile(r'[^\s()";\\]+')


# --- printing ------------------------------------------------------------------------------
def _quote(s: str) -> str:
    if _BARE.fullmatch(s) and not s.startswith("?"):
        return s
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _term(t: Term, quote: bool) -> str:
    if isinstance(t, Var):
        return "?" + t.name
    return _quote(t) if quote else t


def format_params(params: tuple[Param, ...]) -> str:
    return "(" + " ".join(f"?{v.name} - {_quote(typ)}" for v, typ in params) + ")"


def format_goal(f: Formula, *, quote: bool = True) -> str:
    """Print in the syntax parse_goal reads (one line). `quote=False` prints arguments as they
    are, for formulas already renamed to PDDL names."""
    if isinstance(f, Atom):
        return "(" + " ".join([f.pred, *(_term(a, quote) for a in f.args)]) + ")"
    if isinstance(f, Not):
        return f"(not {format_goal(f.arg, quote=quote)})"
    if isinstance(f, (And, Or)):
        op = "and" if isinstance(f, And) else "or"
        return f"({op} " + " ".join(format_goal(a, quote=quote) for a in f.args) + ")"
    if isinstance(f, Imply):
        return f"(imply {format_goal(f.left, quote=quote)} {format_goal(f.right, quote=quote)})"
    if isinstance(f, Quantifier):
        word = "exists" if isinstance(f, Exists) else "forall"
        return f"({word} {format_params(f.params)} {format_goal(f.body, quote=quote)})"
    raise TypeError(f"not a formula: {f!r}")


# --- queries -------------------------------------------------------------------------------
def children(f: Formula) -> tuple[Formula, ...]:
    """The direct subformulas (none for an atom)."""
    if isinstance(f, Atom):
        return ()
    if isinstance(f, Not):
        return (f.arg,)
    if isinstance(f, Imply):
        return (f.left, f.right)
    if isinstance(f, Quantifier):
        return (f.body,)
    return f.args


def var_kinds(f: Formula, v: Var) -> set[str]:
    """The argument kinds (place, object, region) at which `v` occurs free in `f`."""
    if isinstance(f, Atom):
        return {k for k, a in zip(PREDICATES[f.pred], f.args) if a == v}
    if isinstance(f, Quantifier) and any(p == v for p, _ in f.params):
        return set()  # rebound: the inner variable is another one
    return set().union(*(var_kinds(g, v) for g in children(f)))


def atoms_of(f: Formula) -> tuple[Atom, ...]:
    """Atoms in first-occurrence order, without repeats (inside quantifiers, with variables)."""
    seen: dict[Atom, None] = {}

    def walk(g: Formula) -> None:
        if isinstance(g, Atom):
            seen.setdefault(g, None)
        for h in children(g):
            walk(h)

    walk(f)
    return tuple(seen)


def _ids_of(f: Formula, kind: str) -> tuple[str, ...]:
    out: dict[str, None] = {}
    for a in atoms_of(f):
        for k, v in zip(PREDICATES[a.pred], a.args):
            if k == kind and isinstance(v, str):
                out.setdefault(v, None)
    return tuple(out)


def places_of(f: Formula) -> tuple[str, ...]:
    """Place ids the formula names, in first-occurrence order."""
    return _ids_of(f, "place")


def objects_of(f: Formula) -> tuple[str, ...]:
    """Object ids the formula names, in first-occurrence order."""
    return _ids_of(f, "object")


def goal_puts(f: Formula) -> set[tuple[str, ...]]:
    """The (object, place) pairs of the formula's `ObjectAtPlace` atoms: the puts it asks for."""
    return {a.args for a in atoms_of(f) if a.pred == OBJECT_AT_PLACE}


def evaluate(f: Formula, true_atoms: Set[Atom]) -> bool:
    """Truth of a ground `f` (no quantifiers) when exactly `true_atoms` hold."""
    if isinstance(f, Atom):
        return f in true_atoms
    if isinstance(f, Not):
        return not evaluate(f.arg, true_atoms)
    if isinstance(f, And):
        return all(evaluate(a, true_atoms) for a in f.args)
    if isinstance(f, Or):
        return any(evaluate(a, true_atoms) for a in f.args)
    if isinstance(f, Imply):
        return (not evaluate(f.left, true_atoms)) or evaluate(f.right, true_atoms)
    raise TypeError(f"evaluate needs a ground formula (expand quantifiers first): {format_goal(f)}")
