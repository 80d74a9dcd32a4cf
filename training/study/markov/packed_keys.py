"""Exact keys for rows of small integers, and sorted sets of them, in numpy.

The Markov check de-duplicates millions of ``(angles, pending changes, history)``
rows per layer: :func:`pack` turns each row into one comparable key (an int64, or
fixed-width bytes when a row needs more than 62 bits), :func:`sorted_unique` and
:func:`add_new` keep sorted sets of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def sorted_unique(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted distinct values and one index of each (sort-based: numpy's hash path is slow)."""
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    keep = np.ones(len(ordered), dtype=bool)
    keep[1:] = ordered[1:] != ordered[:-1]
    return ordered[keep], order[keep]


#: Digits are packed into words below this, so a word never overflows int64.
_WORD = 1 << 62


def pack(columns: Sequence[tuple[np.ndarray, int]]) -> np.ndarray:
    """An exact key per row from mixed-radix digit columns ``(values, radix)``.

    Digits are packed into int64 words, a new word whenever the next radix would
    overflow; one word is returned as int64, several as fixed-width bytes (big-endian,
    so equal rows give equal bytes).  Sorting, ``np.unique`` and ``np.isin`` work on
    both; only equality matters here.  This keeps the enumeration exact for any N
    for the Markov check's rows at any N, where ``11^N * 2^P`` passes int64.
    """
    words: list[np.ndarray] = []
    code: np.ndarray | None = None
    span = 1
    for values, radix in columns:
        if code is not None and span * radix >= _WORD:
            words.append(code)
            code, span = None, 1
        digits = values.astype(np.int64)
        code = digits if code is None else code * radix + digits
        span *= radix
    if code is not None:
        words.append(code)
    if len(words) == 1:
        return words[0]
    stacked = np.ascontiguousarray(np.stack(words, axis=1).astype(">i8"))
    return stacked.view(np.dtype((np.void, 8 * len(words)))).ravel()


def add_new(
    seen: np.ndarray | None, keys: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Merge sorted distinct ``keys`` into the sorted ``seen``; returns it and the ``index``
    entries of the keys that were new.  Binary search and one linear insert per layer:
    re-sorting the growing set every layer dominated the random-start runs (N >= 13)."""
    if seen is None or not len(seen):
        return keys, index
    at = np.searchsorted(seen, keys)
    found = at < len(seen)
    found[found] = seen[at[found]] == keys[found]
    fresh = ~found
    return np.insert(seen, at[fresh], keys[fresh]), index[fresh]
