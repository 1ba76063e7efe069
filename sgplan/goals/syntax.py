"""Goal syntax: the immutable formula AST, the PDDL-style parser and printer, and queries.

Syntax (PDDL goal style, case-insensitive keywords and predicates):
    (and F...) (or F...) (not F) (imply F G)
    (VisitedPlace p) (Safe o) (ObjectAtPlace o p) (Reported) (VisitedRegion r) (ObjectInRegion o r)
The region atoms are shorthand: `sgplan.goals.scene.expand_regions` rewrites them over the
region's places. Ids are bare tokens, or double-quoted strings (``"a b"``, with ``\\"`` and
``\\\\`` escapes) when they contain spaces, parentheses, semicolons or quotes. The printer quotes
exactly those ids, so ``parse_goal(format_goal(f)) == f`` for every formula.
"""

from __future__ import annotations

import re
from collections.abc import Set
from dataclasses import dataclass
from typing import Union

from sgplan.errors import GoalError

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

