"""`sgplan.task.sexpr`: the s-expression reader and printer of PDDL text."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sgplan.errors import InputError
from sgplan.task.sexpr import dumps, parse, parse_all, typed_list, untyped_list

# --- s-expressions ---------------------------------------------------------------------------

atoms = st.from_regex(r"[?:a-zA-Z=-][a-zA-Z0-9_?=-]{0,6}", fullmatch=True)
trees = st.recursive(atoms, lambda kids: st.lists(kids, max_size=5).map(tuple), max_leaves=40)


@settings(max_examples=200)
@given(st.lists(trees, min_size=1, max_size=4).map(tuple), st.integers(10, 100))
def test_sexpr_print_parse_round_trip(tree, width):
    assert parse(dumps(tree, width=width)) == tree


def test_sexpr_skips_comments_and_reports_unbalanced():
    assert parse_all("; hi (\n(a (b ; c )\n c))") == [("a", ("b", "c"))]
    with pytest.raises(InputError, match="line 2"):
        parse("(a)\n(b")
    with pytest.raises(InputError, match="unexpected"):
        parse("(a))")


def test_typed_lists_round_trip():
    items = parse("(a b - place c - (either x y) d)")
    pairs = typed_list(items)
    assert pairs == [("a", "place"), ("b", "place"), ("c", ("either", "x", "y")), ("d", None)]
    # Untyped names must not be swallowed by a later type.
    again = typed_list(untyped_list([("d", None), *pairs[:3]]))
    assert sorted(again, key=str) == sorted([("d", None), *pairs[:3]], key=str)
