"""A small s-expression reader and printer for PDDL text.

An expression is an atom (a ``str``, case kept as written) or a tuple of expressions. ``;``
starts a comment that runs to the end of the line. Nothing is evaluated: this only gives the
PDDL structure so the plan-forbidding compilation can edit domains and problems as trees.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Union

from sgplan.errors import InputError

SExpr = Union[str, tuple["SExpr", ...]]


def _tokens(text: str) -> Iterator[tuple[str, int]]:
    """Yield (token, line number); a token is "(", ")" or an atom."""
    line = 1
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif c == ";":
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif c in "()":
            yield c, line
            i += 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in "();":
                j += 1
            yield text[i:j], line
            i = j


def parse_all(text: str, source: str = "<pddl>") -> list[SExpr]:
    """Parse every top-level expression of ``text``; InputError on unbalanced parentheses."""
    stack: list[list[SExpr]] = [[]]
    opened: list[int] = []
    for tok, line in _tokens(text):
        if tok == "(":
            stack.append([])
            opened.append(line)
        elif tok == ")":
            if len(stack) == 1:
                raise InputError(f"{source}: line {line}: unexpected ')'")
            done = tuple(stack.pop())
            opened.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(tok)
    if len(stack) > 1:
        raise InputError(f"{source}: line {opened[-1]}: '(' is never closed")
    return stack[0]


def parse(text: str, source: str = "<pddl>") -> tuple[SExpr, ...]:
    """Parse text holding exactly one parenthesised expression (a PDDL domain or problem)."""
    exprs = parse_all(text, source)
    if len(exprs) != 1 or not isinstance(exprs[0], tuple):
        raise InputError(f"{source}: expected one parenthesised expression, found {len(exprs)} items")
    return exprs[0]


def dumps(expr: SExpr, indent: int = 0, width: int = 100) -> str:
    """Print an expression; a list too long for one line breaks one item per line.

    Leading atoms stay on the first line (``(:action name``, ``(define (domain d)``) and a
    ``:keyword`` shares its line with its value, so the output reads like hand-written PDDL.
    """
    flat = _flat(expr)
    if isinstance(expr, str) or len(flat) + indent <= width or len(expr) < 2:
        return flat
    pad = " " * (indent + 2)
    items = list(expr)
    first = [_flat(items.pop(0))]
    if first[0].lower() == "define" and items:
        first.append(_flat(items.pop(0)))
    while items and isinstance(items[0], str) and not items[0].startswith(":"):
        first.append(items.pop(0))
    lines = ["(" + " ".join(first)]
    while items:
        item = items.pop(0)
        if isinstance(item, str) and item.startswith(":") and items:
            lines.append(f"{pad}{item} " + dumps(items.pop(0), indent + 3 + len(item), width))
        else:
            lines.append(pad + dumps(item, indent + 2, width))
    return "\n".join(lines) + ")"


def _flat(expr: SExpr) -> str:
    if isinstance(expr, str):
        return expr
    return "(" + " ".join(_flat(e) for e in expr) + ")"


def is_list(expr: SExpr, head: str | None = None) -> bool:
    """True when expr is a list (whose first atom equals ``head``, case-insensitively)."""
    if not isinstance(expr, tuple):
        return False
    if head is None:
        return True
    return bool(expr) and isinstance(expr[0], str) and expr[0].lower() == head.lower()


def typed_list(items: Sequence[SExpr]) -> list[tuple[str, SExpr | None]]:
    """Split a PDDL typed list ``a b - t c`` into ``[(a, t), (b, t), (c, None)]``."""
    out: list[tuple[str, SExpr | None]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        item = items[i]
        if item == "-":
            if i + 1 >= len(items):
                raise InputError("typed list ends with '-' and no type")
            kind = items[i + 1]
            out.extend((name, kind) for name in pending)
            pending = []
            i += 2
            continue
        if not isinstance(item, str):
            raise InputError(f"unexpected list {_flat(item)} in a typed list")
        pending.append(item)
        i += 1
    out.extend((name, None) for name in pending)
    return out


def untyped_list(pairs: Sequence[tuple[str, SExpr | None]]) -> tuple[SExpr, ...]:
    """Inverse of typed_list: group consecutive names of one type back into ``a b - t``.

    Untyped names go last: written before a typed group they would take its type.
    """
    ordered = [p for p in pairs if p[1] is not None] + [p for p in pairs if p[1] is None]
    out: list[SExpr] = []
    i = 0
    while i < len(ordered):
        kind = ordered[i][1]
        j = i
        while j < len(ordered) and ordered[j][1] == kind:
            out.append(ordered[j][0])
            j += 1
        if kind is not None:
            out.extend(("-", kind))
        i = j
    return tuple(out)
