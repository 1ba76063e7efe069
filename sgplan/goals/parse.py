"""The goal parser: a tokenizer and a recursive-descent parser (one method per construct) of
the PDDL-style syntax that `sgplan.goals.syntax` describes; free, unused or mis-kinded
variables are errors with a 1-based position."""

from __future__ import annotations

import re

from sgplan.errors import GoalError
from sgplan.goals.syntax import KINDS, MAX_DEPTH, PREDICATES, And, Atom, Exists, Forall, Formula, Imply, Not, Or, Param, Term, Var, var_kinds

_CANON = {k.lower(): k for k in PREDICATES}
_TOKEN = re.compile(r'\s*(?:(\()|(\))|("(?:[^"\\]|\\.)*")|([^\s()";\\]+)|(\S))', re.S)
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
