"""`--search` is checked before any planning (issue 21): by the driver's alias table and by Fast
Downward's own argument check (the real `downward` binary on a one-variable task), so a bad value
is bad input with Fast Downward's words, and a value Fast Downward accepts is never refused."""

from __future__ import annotations

import pytest

from sgplan.errors import InputError
from sgplan.task.searchcheck import check_search


@pytest.mark.parametrize("search", ["lama-first", "seq-opt-lmcut", "seq-sat-fdss-2023", "astar(blind())",
                                    "lazy_wastar([ff()], preferred=[ff()], w=3)", "let(h, ff(), lazy_greedy([h], preferred=[h]))"])
def test_what_fast_downward_accepts_passes(search: str) -> None:
    check_search(search)


@pytest.mark.parametrize(("search", "words"), [
    ("", "empty"),
    ("lama-frist", "unknown alias 'lama-frist' (the driver's aliases: lama, lama-first,"),
    ("astar(blind()", "1 token(s) required, but 0 remain."),
    ("nosuch()", "Plugin 'nosuch' is not defined."),
    ("ff()", "Could not interpret the argument of --search as a search algorithm."),
    ("lazy_greedy([ff()], w=3)", "Unknown keyword argument: w Valid keyword arguments are:"),
])
def test_what_it_refuses_is_bad_input_in_its_own_words(search: str, words: str) -> None:
    with pytest.raises(InputError, match="^--search") as e:
        check_search(search)
    assert words in str(e.value) and "\n" not in str(e.value)
