"""The names nearest to a mistyped one, by edit distance, for "did you mean" hints in messages.

The distances to all candidates are computed at once in numpy (a scene's 180,000 place ids take
a few tens of milliseconds), one row of the edit-distance table per character of the typed name.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SHOWN = 3  # suggestions a message lists


def edit_distances(word: str, names: Sequence[str]) -> np.ndarray:
    """The Levenshtein distance (insert, delete, substitute one character) from `word` to each
    of `names`, case-insensitively."""
    if not names:
        return np.zeros(0, dtype=np.int64)
    folded = [n.casefold() for n in names]
    width = max(1, max(map(len, folded)))
    codes = np.array(folded, dtype=f"<U{width}").view(np.uint32).reshape(len(folded), width)
    lengths = np.char.str_len(np.array(folded, dtype=f"<U{width}"))
    steps = np.arange(width + 1)
    row = np.broadcast_to(steps, (len(folded), width + 1))  # from the empty prefix of `word`
    for i, ch in enumerate(word.casefold(), 1):
        base = np.empty_like(row)
        base[:, 0] = i
        base[:, 1:] = np.minimum(row[:, :-1] + (codes != ord(ch)), row[:, 1:] + 1)
        # insertions: best[j] = min over k <= j of base[k] + (j - k)
        row = np.minimum.accumulate(base - steps, axis=1) + steps
    return row[np.arange(len(folded)), lengths]


def nearest(word: str, names: Sequence[str], shown: int = SHOWN) -> list[str]:
    """Up to `shown` of `names` nearest to `word`, nearest first (ties in the given order); only
    names within half the word's length (at least 2 edits): a far name is no suggestion."""
    unique = list(dict.fromkeys(n for n in names if n != word))
    dist = edit_distances(word, unique)
    limit = max(2, len(word) // 2)
    order = np.argsort(dist, kind="stable")[:shown]
    return [unique[i] for i in order if dist[i] <= limit]


def hint(word: str, names: Sequence[str], what: str) -> str:
    """`; nearest WHAT: a, b, c` for a one-line message, or "" when no name is near."""
    near = nearest(word, names)
    return f"; nearest {what}: {', '.join(near)}" if near else ""
