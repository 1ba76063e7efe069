"""Goal formulas: an immutable AST, a PDDL-syntax parser and printer, normal forms, evaluation,
checks against a scene, and a seeded sampler of DNF goals.

Syntax (PDDL goal style, case-insensitive keywords and predicates):
    (and F...) (or F...) (not F) (imply F G)
    (VisitedPlace p) (Safe o) (ObjectAtPlace o p) (Reported) (VisitedRegion r) (ObjectInRegion o r)
The region atoms are shorthand: `expand_regions` rewrites them over the region's places.
Ids are bare tokens, or double-quoted strings (``"a b"``, with ``\\"`` and ``\\\\`` escapes) when
they contain spaces, parentheses, semicolons or quotes. The printer quotes exactly those ids, so
``parse_goal(format_goal(f)) == f`` for every formula.
"""

from __future__ import annotations

import random
import re
from collections.abc import Iterable, Mapping, Sequence, Set
from dataclasses import dataclass
from typing import TYPE_CHECKING, Union

from sgplan.errors import GoalError, NormalFormTooLarge

if TYPE_CHECKING:
    from sgplan.scene.model import SceneGraph

# canonical spelling and arity; the first argument kind per position
PREDICATES: dict[str, tuple[str, ...]] = {
    "VisitedPlace": ("place",),
    "Safe": ("object",),
    "ObjectAtPlace": ("object", "place"),
    "Reported": (),
    "VisitedRegion": ("region",),
    "ObjectInRegion": ("object", "region"),
}
# region atom -> the place atom it stands for, one per place of the region (argument order kept)
REGION_ATOMS = {"VisitedRegion": "VisitedPlace", "ObjectInRegion": "ObjectAtPlace"}
_CANON = {k.lower(): k for k in PREDICATES}


@dataclass(frozen=True)
class Atom:
    pred: str
    args: tuple[str, ...] = ()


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


Formula = Union[Atom, Not, And, Or, Imply]


@dataclass(frozen=True)
class Lit:
    atom: Atom
    positive: bool = True

    def negate(self) -> Lit:
        return Lit(self.atom, not self.positive)


def visited(place: str) -> Atom:
    return Atom("VisitedPlace", (place,))


def safe(obj: str) -> Atom:
    return Atom("Safe", (obj,))


# --- parsing -------------------------------------------------------------------------------
MAX_DEPTH = 100  # nesting of connectives; every walk over a formula recurses this deep
_TOKEN = re.compile(r'\s*(?:(\()|(\))|("(?:[^"\\]|\\.)*")|([^\s()";\\]+)|(\S))', re.S)
_BARE = re.compile(r'[^\s()";\\]+')


def _tokenize(text: str) -> list[tuple[str, str, int]]:
    """(kind, value, 1-based position) with kind in '(' ')' 'id'."""
    out: list[tuple[str, str, int]] = []
    pos = 0
    n = len(text)
    while pos < n:
        m = _TOKEN.match(text, pos)
        if m is None:  # only trailing whitespace is left
            break
        if m.group(1):
            out.append(("(", "(", m.start(1) + 1))
        elif m.group(2):
            out.append((")", ")", m.start(2) + 1))
        elif m.group(3):
            raw = m.group(3)[1:-1]
            out.append(("id", re.sub(r"\\(.)", r"\1", raw, flags=re.S), m.start(3) + 1))
        elif m.group(4):
            out.append(("bare", m.group(4), m.start(4) + 1))
        else:
            ch = m.group(5)
            what = "unterminated quoted id" if ch == '"' else f"unexpected character {ch!r}"
            raise GoalError(f"goal: {what} at position {m.start(5) + 1}")
        pos = m.end()
    return out


def parse_goal(text: str) -> Formula:
    """Parse a goal formula; GoalError with a one-line message and 1-based position on errors."""
    if not isinstance(text, str):
        raise GoalError(f"goal must be a string, got {type(text).__name__}")
    toks = _tokenize(text)
    if not toks:
        raise GoalError("goal: empty formula")
    i = 0
    end_pos = len(text) + 1

    def peek() -> tuple[str, str, int]:
        return toks[i] if i < len(toks) else ("eof", "", end_pos)

    def expect(kind: str) -> tuple[str, str, int]:
        nonlocal i
        t = peek()
        if t[0] != kind:
            got = "end of formula" if t[0] == "eof" else repr(t[1])
            raise GoalError(f"goal: expected {kind!r} at position {t[2]}, got {got}")
        i += 1
        return t

    def formula(depth: int = 1) -> Formula:
        nonlocal i
        open_t = expect("(")
        if depth > MAX_DEPTH:
            raise GoalError(f"goal: nested deeper than {MAX_DEPTH} levels at position {open_t[2]}")
        head = peek()
        if head[0] != "bare":
            got = "end of formula" if head[0] == "eof" else repr(head[1])
            raise GoalError(f"goal: expected a connective or predicate at position {head[2]}, got {got}")
        i += 1
        word = head[1].lower()
        if word in ("and", "or", "not", "imply"):
            args: list[Formula] = []
            while peek()[0] == "(":
                args.append(formula(depth + 1))
            close = peek()
            if close[0] != ")":
                got = "end of formula" if close[0] == "eof" else repr(close[1])
                raise GoalError(f"goal: expected '(' or ')' at position {close[2]}, got {got}")
            i += 1
            if word in ("and", "or"):
                if not args:
                    raise GoalError(f"goal: ({word}) at position {open_t[2]} needs at least one argument")
                return And(tuple(args)) if word == "and" else Or(tuple(args))
            if word == "not":
                if len(args) != 1:
                    raise GoalError(f"goal: (not ...) at position {open_t[2]} takes exactly one argument, got {len(args)}")
                return Not(args[0])
            if len(args) != 2:
                raise GoalError(f"goal: (imply ...) at position {open_t[2]} takes exactly two arguments, got {len(args)}")
            return Imply(args[0], args[1])
        pred = _CANON.get(word)
        if pred is None:
            known = ", ".join(PREDICATES)
            raise GoalError(f"goal: unknown predicate {head[1]!r} at position {head[2]} (known: {known})")
        ids: list[str] = []
        while peek()[0] in ("bare", "id"):
            ids.append(peek()[1])
            i += 1
        close = peek()
        if close[0] != ")":
            got = "end of formula" if close[0] == "eof" else repr(close[1])
            raise GoalError(f"goal: expected an id or ')' at position {close[2]}, got {got}")
        i += 1
        arity = len(PREDICATES[pred])
        if len(ids) != arity:
            raise GoalError(
                f"goal: {pred} at position {open_t[2]} takes {arity} argument{'s' if arity != 1 else ''}, got {len(ids)}"
            )
        return Atom(pred, tuple(ids))

    f = formula()
    if i < len(toks):
        raise GoalError(f"goal: unexpected {toks[i][1]!r} at position {toks[i][2]} after the formula")
    return f


# --- printing ------------------------------------------------------------------------------
def _quote(s: str) -> str:
    if _BARE.fullmatch(s):
        return s
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def format_goal(f: Formula, *, quote: bool = True) -> str:
    """Print in the syntax parse_goal reads (one line). `quote=False` prints arguments as they
    are, for formulas already renamed to PDDL names."""
    arg = _quote if quote else str
    if isinstance(f, Atom):
        return "(" + " ".join([f.pred, *(arg(a) for a in f.args)]) + ")"
    if isinstance(f, Not):
        return f"(not {format_goal(f.arg, quote=quote)})"
    if isinstance(f, (And, Or)):
        op = "and" if isinstance(f, And) else "or"
        return f"({op} " + " ".join(format_goal(a, quote=quote) for a in f.args) + ")"
    if isinstance(f, Imply):
        return f"(imply {format_goal(f.left, quote=quote)} {format_goal(f.right, quote=quote)})"
    raise TypeError(f"not a formula: {f!r}")


# --- queries -------------------------------------------------------------------------------
def atoms_of(f: Formula) -> tuple[Atom, ...]:
    """Atoms in first-occurrence order, without repeats."""
    seen: dict[Atom, None] = {}

    def walk(g: Formula) -> None:
        if isinstance(g, Atom):
            seen.setdefault(g, None)
        elif isinstance(g, Not):
            walk(g.arg)
        elif isinstance(g, (And, Or)):
            for a in g.args:
                walk(a)
        else:
            walk(g.left)
            walk(g.right)

    walk(f)
    return tuple(seen)


def _ids_of(f: Formula, kind: str) -> tuple[str, ...]:
    out: dict[str, None] = {}
    for a in atoms_of(f):
        for k, v in zip(PREDICATES[a.pred], a.args):
            if k == kind:
                out.setdefault(v, None)
    return tuple(out)


def places_of(f: Formula) -> tuple[str, ...]:
    """Place ids the formula names, in first-occurrence order."""
    return _ids_of(f, "place")


def objects_of(f: Formula) -> tuple[str, ...]:
    """Object ids the formula names, in first-occurrence order."""
    return _ids_of(f, "object")


def evaluate(f: Formula, true_atoms: Set[Atom]) -> bool:
    """Truth of `f` when exactly `true_atoms` hold."""
    if isinstance(f, Atom):
        return f in true_atoms
    if isinstance(f, Not):
        return not evaluate(f.arg, true_atoms)
    if isinstance(f, And):
        return all(evaluate(a, true_atoms) for a in f.args)
    if isinstance(f, Or):
        return any(evaluate(a, true_atoms) for a in f.args)
    return (not evaluate(f.left, true_atoms)) or evaluate(f.right, true_atoms)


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


# --- normal forms --------------------------------------------------------------------------
def to_nnf(f: Formula, positive: bool = True) -> Formula:
    """Negation normal form: Not only directly above atoms, no Imply."""
    if isinstance(f, Atom):
        return f if positive else Not(f)
    if isinstance(f, Not):
        return to_nnf(f.arg, not positive)
    if isinstance(f, Imply):
        return to_nnf(Or((Not(f.left), f.right)), positive)
    args = tuple(to_nnf(a, positive) for a in f.args)
    conj = isinstance(f, And) == positive
    return And(args) if conj else Or(args)


Clauses = tuple[frozenset[Lit], ...]
WORK_LIMIT = 500_000  # set operations per normal form (a fraction of a second); past it, NormalFormTooLarge


class _Budget:
    """Counts the set operations of one normal-form computation: the clause-count limit alone
    lets the quadratic subsumption check run for many seconds just below it."""

    def __init__(self, limit: int) -> None:
        self.left = limit

    def spend(self, n: int) -> None:
        self.left -= n
        if self.left < 0:
            raise NormalFormTooLarge(f"normal form needs more than {WORK_LIMIT:,} set operations")


def _minimise(sets: Iterable[frozenset[Lit]], budget: _Budget) -> Clauses:
    """Drop complementary sets (tautological clause / contradictory term) and subsumed ones."""
    uniq: dict[frozenset[Lit], None] = {}
    for s in sets:
        if any(lit.negate() in s for lit in s):
            continue
        uniq.setdefault(s, None)
    by_size = sorted(uniq, key=len)
    kept: list[frozenset[Lit]] = []
    for s in by_size:
        budget.spend(len(kept) + 1)
        if not any(k <= s for k in kept):
            kept.append(s)
    order = {s: i for i, s in enumerate(uniq)}
    return tuple(sorted(kept, key=order.__getitem__))


def _normal(f: Formula, outer_and: bool, limit: int | None, budget: _Budget) -> Clauses:
    # outer_and=True: CNF (conjunction of clauses); False: DNF (disjunction of terms)
    if isinstance(f, Atom):
        return (frozenset({Lit(f, True)}),)
    if isinstance(f, Not):
        assert isinstance(f.arg, Atom)
        return (frozenset({Lit(f.arg, False)}),)
    parts = [_normal(a, outer_and, limit, budget) for a in f.args]  # type: ignore[union-attr]
    if isinstance(f, And) == outer_and:
        acc = _minimise((s for p in parts for s in p), budget)
    else:
        acc = (frozenset(),)
        for p in parts:
            if limit is not None and len(acc) * len(p) > limit:
                raise NormalFormTooLarge(f"normal form exceeds {limit} clauses")
            budget.spend(len(acc) * len(p))
            acc = _minimise((a | b for a in acc for b in p), budget)
    if limit is not None and len(acc) > limit:
        raise NormalFormTooLarge(f"normal form exceeds {limit} clauses")
    return acc


def to_cnf(f: Formula, limit: int | None = None) -> Clauses:
    """Clauses (sets of literals, each a disjunction), conjoined; tautologies and subsumed dropped.
    An empty tuple means true. NormalFormTooLarge when more than `limit` clauses arise or the
    work exceeds WORK_LIMIT set operations."""
    return _normal(to_nnf(f), True, limit, _Budget(WORK_LIMIT))


def to_dnf(f: Formula, limit: int | None = None) -> Clauses:
    """Terms (sets of literals, each a conjunction), disjoined; contradictions and subsumed dropped.
    An empty tuple means false. NormalFormTooLarge when more than `limit` terms arise or the
    work exceeds WORK_LIMIT set operations."""
    return _normal(to_nnf(f), False, limit, _Budget(WORK_LIMIT))


def entailed_literals(f: Formula) -> frozenset[Lit]:
    """Literals every model of `f` satisfies, found structurally (sound, not complete)."""
    g = to_nnf(f)

    def units(h: Formula) -> frozenset[Lit]:
        if isinstance(h, Atom):
            return frozenset({Lit(h, True)})
        if isinstance(h, Not):
            return frozenset({Lit(h.arg, False)})  # type: ignore[arg-type]
        sets = [units(a) for a in h.args]  # type: ignore[union-attr]
        if isinstance(h, And):
            return frozenset().union(*sets)
        return frozenset.intersection(*sets)

    return units(g)


def substitute(f: Formula, values: Mapping[Atom, bool]) -> Formula | bool:
    """Replace atoms by constants and simplify; returns a formula or a bool."""
    if isinstance(f, Atom):
        return values.get(f, f)
    if isinstance(f, Not):
        a = substitute(f.arg, values)
        return (not a) if isinstance(a, bool) else Not(a)
    if isinstance(f, Imply):
        left = substitute(f.left, values)
        right = substitute(f.right, values)
        if left is False or right is True:
            return True
        if left is True:
            return right
        if right is False:
            return Not(left)  # type: ignore[arg-type]
        return Imply(left, right)  # type: ignore[arg-type]
    conj = isinstance(f, And)
    args: list[Formula] = []
    for a in f.args:
        v = substitute(a, values)
        if isinstance(v, bool):
            if v != conj:  # a false conjunct or a true disjunct decides it
                return v
            continue
        args.append(v)
    if not args:
        return conj
    if len(args) == len(f.args):
        return f if all(x is y for x, y in zip(args, f.args)) else (And(tuple(args)) if conj else Or(tuple(args)))
    return And(tuple(args)) if conj else Or(tuple(args))


# --- sampling ------------------------------------------------------------------------------
KINDS = ("visit", "avoid", "inspect")


def reachable_places(scene: SceneGraph, start_place: str) -> list[str]:
    """Traversable places connected to `start_place` through traversable places (BFS order)."""
    idx = scene.place_index
    adj = scene.adjacency
    seen = {start_place}
    order = [start_place]
    k = 0
    while k < len(order):
        for nb in adj[order[k]]:
            if nb not in seen and idx[nb].traversable:
                seen.add(nb)
                order.append(nb)
        k += 1
    return order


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
    places = [p for p in reachable_places(scene, start_place) if p != start_place]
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
