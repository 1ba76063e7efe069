"""Goal syntax: the immutable formula AST, the PDDL-style parser and printer, and queries.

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

from sgplan.errors import GoalError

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
_CANON = {k.lower(): k for k in PREDICATES}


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


# --- parsing -------------------------------------------------------------------------------
MAX_DEPTH = 100  # nesting of connectives; every walk over a formula recurses this deep
_TOKEN = re.compile(r'\s*(?:(\()|(\))|("(?:[^"\\]|\\.)*")|([^\s()";\\]+)|(\S))', re.S)
_BARE = re.compile(r'[^\s()";\\]+')
Token = tuple[str, str, int]  # (kind, value, 1-based position), kind '(' ')' 'id' 'bare' 'eof'


def _tokenize(text: str) -> list[Token]:
    out: list[Token] = []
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


def _got(t: Token) -> str:
    return "end of formula" if t[0] == "eof" else repr(t[1])


def _is_var(t: Token) -> bool:
    return t[0] == "bare" and t[1].startswith("?") and len(t[1]) > 1


class _Parser:
    """Recursive descent over the tokens, one method per construct; `scope` holds the variables
    bound at the current point (innermost last), so a free variable is reported where it stands."""

    def __init__(self, text: str) -> None:
        self.toks = _tokenize(text)
        self.i = 0
        self.end_pos = len(text) + 1
        self.scope: list[str] = []

    def peek(self) -> Token:
        return self.toks[self.i] if self.i < len(self.toks) else ("eof", "", self.end_pos)

    def take(self) -> Token:
        t = self.peek()
        self.i += 1
        return t

    def expect(self, kind: str) -> Token:
        t = self.peek()
        if t[0] != kind:
            raise GoalError(f"goal: expected {kind!r} at position {t[2]}, got {_got(t)}")
        return self.take()

    def close(self, what: str) -> None:
        t = self.peek()
        if t[0] != ")":
            raise GoalError(f"goal: expected {what} or ')' at position {t[2]}, got {_got(t)}")
        self.i += 1

    def formula(self, depth: int = 1) -> Formula:
        open_t = self.expect("(")
        if depth > MAX_DEPTH:
            raise GoalError(f"goal: nested deeper than {MAX_DEPTH} levels at position {open_t[2]}")
        head = self.peek()
        if head[0] != "bare":
            raise GoalError(f"goal: expected a connective or predicate at position {head[2]}, got {_got(head)}")
        self.i += 1
        word = head[1].lower()
        if word in ("and", "or", "not", "imply"):
            return self.connective(word, open_t[2], depth)
        if word in ("exists", "forall"):
            return self.quantifier(word, open_t[2], depth)
        return self.atom(head, open_t[2])

    def connective(self, word: str, pos: int, depth: int) -> Formula:
        args: list[Formula] = []
        while self.peek()[0] == "(":
            args.append(self.formula(depth + 1))
        self.close("'('")
        if word in ("and", "or"):
            if not args:
                raise GoalError(f"goal: ({word}) at position {pos} needs at least one argument")
            return And(tuple(args)) if word == "and" else Or(tuple(args))
        if word == "not":
            if len(args) != 1:
                raise GoalError(f"goal: (not ...) at position {pos} takes exactly one argument, got {len(args)}")
            return Not(args[0])
        if len(args) != 2:
            raise GoalError(f"goal: (imply ...) at position {pos} takes exactly two arguments, got {len(args)}")
        return Imply(args[0], args[1])

    def quantifier(self, word: str, pos: int, depth: int) -> Formula:
        params = self.params(word, pos)
        names = [v.name for v, _ in params]
        self.scope.extend(names)
        body = self.formula(depth + 1)
        del self.scope[len(self.scope) - len(names):]
        self.close("the end of the quantifier")
        f = (Exists if word == "exists" else Forall)(params, body)
        _check_uses(f, pos)
        return f

    def params(self, word: str, pos: int) -> tuple[Param, ...]:
        """`(?a ?b - T1 ?c - T2)`: PDDL's typed list; every variable needs a type."""
        self.expect("(")
        out: list[Param] = []
        pending: list[Var] = []
        while _is_var(self.peek()):
            v = Var(self.take()[1][1:].lower())
            if v in pending or any(v == p for p, _ in out):
                raise GoalError(f"goal: variable ?{v.name} is declared twice at position {pos}")
            pending.append(v)
            if self.peek()[:2] == ("bare", "-"):
                self.i += 1
                typ = self.type_name()
                out += [(p, typ) for p in pending]
                pending = []
        t = self.peek()
        if pending:
            raise GoalError(f"goal: variable ?{pending[0].name} at position {t[2]} needs a type ('- label'), got {_got(t)}")
        if t[0] != ")" or not out:
            raise GoalError(f"goal: ({word} ...) at position {pos} expects variables '(?v - label)', got {_got(t)} at position {t[2]}")
        self.i += 1
        return tuple(out)

    def type_name(self) -> str:
        t = self.peek()
        if t[0] not in ("bare", "id") or not t[1]:
            raise GoalError(f"goal: expected a label or kind after '-' at position {t[2]}, got {_got(t)}")
        self.i += 1
        return t[1]

    def atom(self, head: Token, pos: int) -> Atom:
        pred = _CANON.get(head[1].lower())
        if pred is None:
            from sgplan.suggest import nearest

            words = (*PREDICATES, "and", "or", "not", "imply", "exists", "forall")  # every word a "(" may open
            near = "".join(f"did you mean {n}? " for n in nearest(head[1], words, 1))
            raise GoalError(f"goal: unknown predicate {head[1]!r} at position {head[2]} ({near}known: {', '.join(words)})")
        args: list[Term] = []
        while self.peek()[0] in ("bare", "id"):
            args.append(self.term(self.take()))
        self.close("an id")
        arity = len(PREDICATES[pred])
        if len(args) != arity:
            raise GoalError(f"goal: {pred} at position {pos} takes {arity} argument{'s' if arity != 1 else ''}, got {len(args)}")
        return Atom(pred, tuple(args))

    def term(self, t: Token) -> Term:
        if not _is_var(t):
            return t[1]
        v = Var(t[1][1:].lower())
        if v.name not in self.scope:
            raise GoalError(f"goal: variable {t[1]} at position {t[2]} is not bound by an enclosing exists/forall")
        return v


def _check_uses(q: Exists | Forall, pos: int) -> None:
    """Each variable is used, and in argument positions of one kind (the kind picks the layer
    whose labels its type names; a kind as type must agree)."""
    for v, typ in q.params:
        kinds = var_kinds(q.body, v)
        where = f"?{v.name} of the quantifier at position {pos}"
        if not kinds:
            raise GoalError(f"goal: variable {where} is never used")
        if len(kinds) > 1:
            raise GoalError(f"goal: variable {where} stands for {' and '.join(map(_a, sorted(kinds)))}")
        (kind,) = kinds
        if typ.lower() in KINDS and typ.lower() != kind:
            raise GoalError(f"goal: variable {where} has type {typ} but stands for {_a(kind)}")


def _a(kind: str) -> str:
    return ("an " if kind[0] in "aeiou" else "a ") + kind


def parse_goal(text: str) -> Formula:
    """Parse a goal formula; GoalError with a one-line message and 1-based position on errors."""
    if not isinstance(text, str):
        raise GoalError(f"goal must be a string, got {type(text).__name__}")
    p = _Parser(text)
    if not p.toks:
        raise GoalError("goal: empty formula")
    f = p.formula()
    if p.i < len(p.toks):
        t = p.toks[p.i]
        raise GoalError(f"goal: unexpected {t[1]!r} at position {t[2]} after the formula")
    return f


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
