"""The goal predicates are spelled in one place: `sgplan.goals` (with the action table in
`sgplan.compile.actions`). Every other module names them through the constants and constructors
of `sgplan.goals`, so a renamed or added predicate cannot be missed somewhere."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from sgplan.goals import (
    OBJECT_AT_PLACE,
    OBJECT_IN_REGION,
    PREDICATES,
    REPORTED,
    SAFE,
    VISITED_PLACE,
    VISITED_REGION,
    Atom,
    object_at,
    reported,
    safe,
    visited,
)

PACKAGE = Path(__file__).resolve().parents[1] / "sgplan"
ALLOWED = (PACKAGE / "goals", PACKAGE / "compile" / "actions.py")
NAMES = re.compile(r"\b(" + "|".join(sorted(PREDICATES)) + r")\b")


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the string constants that are docstrings (prose may name a predicate)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def _literals(source: str) -> list[tuple[int, str]]:
    """(line, text) of every string literal outside docstrings that names a goal predicate; the
    constant parts of f-strings count."""
    tree = ast.parse(source)
    skip = _docstrings(tree)
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip
        and NAMES.search(node.value)
    ]


def _outside_allowed() -> list[Path]:
    return [p for p in sorted(PACKAGE.rglob("*.py")) if not any(p == a or a in p.parents for a in ALLOWED)]


def test_predicate_names_are_literals_only_in_goals_and_the_action_table() -> None:
    found = [f"{p.relative_to(PACKAGE.parent)}:{line}: {text!r}" for p in _outside_allowed() for line, text in _literals(p.read_text())]
    assert found == [], "use the sgplan.goals constants instead:\n" + "\n".join(found)


def test_the_check_sees_a_literal_in_a_string_and_in_an_f_string() -> None:
    source = '"""Safe in a docstring is prose."""\nA = ("VisitedPlace", 1)\nB = f"(Safe {A})"\nC = "Safety"\n'
    assert _literals(source) == [(2, "VisitedPlace"), (3, "(Safe ")]


def test_constructors_spell_the_predicates_of_the_grammar() -> None:
    assert set(PREDICATES) == {VISITED_PLACE, SAFE, OBJECT_AT_PLACE, REPORTED, VISITED_REGION, OBJECT_IN_REGION}
    assert visited("P1") == Atom(VISITED_PLACE, ("P1",))
    assert safe("O1") == Atom(SAFE, ("O1",))
    assert object_at("O1", "P2") == Atom(OBJECT_AT_PLACE, ("O1", "P2"))
    assert reported() == Atom(REPORTED, ())
    for atom in (visited("P1"), safe("O1"), object_at("O1", "P2"), reported()):
        assert len(atom.args) == len(PREDICATES[atom.pred])
