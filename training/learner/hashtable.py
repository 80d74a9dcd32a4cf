"""An open-addressing hash table of ``int64 -> float64`` in two numpy arrays.

The sparse Q-table (a table too large for the memory budget, e.g. p = 16) must
be usable by the compiled trial loop and by readable Python alike, so it lives
in plain arrays rather than a dict: ``keys`` (``EMPTY`` marks a free slot) and
``vals``, with a power-of-two capacity, Fibonacci hashing and linear probing.
Keys are never deleted.  The functions here are the only code that probes, and
both the Python accessors and the kernel call them, so both see one table.

Growth keeps the load at most :data:`MAX_LOAD`; 16 bytes a slot make it 32 to 64
bytes per stored entry (docs/speed.md has the table).
"""

from __future__ import annotations

import numpy as np
from numba import njit

EMPTY = -1
#: A table grows before an insert would make it more than half full.
MAX_LOAD = 0.5
_FIB = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True)
def shift_of(capacity: int) -> int:
    """``64 - log2(capacity)``: the hash is the top bits of ``key * FIB``."""
    bits = 0
    while (1 << bits) < capacity:
        bits += 1
    return 64 - bits


@njit(cache=True)
def slot_of(keys: np.ndarray, shift: int, key: int) -> int:
    """The slot holding ``key``, or the free slot where it would go (the table is never full).

    ``shift`` is :func:`shift_of` the capacity (a power of two, at least 2).
    """
    mask = np.int64(keys.size - 1)
    i = np.int64((np.uint64(key) * _FIB) >> np.uint64(shift))
    while True:
        k = keys[i]
        if k in (key, EMPTY):
            return int(i)
        i = (i + 1) & mask


@njit(cache=True)
def lookup(keys: np.ndarray, vals: np.ndarray, key: int) -> float:
    """The value of ``key``, 0.0 when absent (reading never inserts)."""
    if keys.size == 0:
        return 0.0
    i = slot_of(keys, shift_of(keys.size), key)
    return vals[i] if keys[i] == key else 0.0


@njit(cache=True)
def insert_all(
    keys: np.ndarray, vals: np.ndarray, new_keys: np.ndarray, new_vals: np.ndarray
) -> int:
    """Store every ``new_keys[i] -> new_vals[i]`` (overwriting); returns how many were new."""
    added = 0
    shift = shift_of(keys.size)
    for j in range(new_keys.size):
        i = slot_of(keys, shift, new_keys[j])
        if keys[i] == EMPTY:
            keys[i] = new_keys[j]
            added += 1
        vals[i] = new_vals[j]
    return added


@njit(cache=True)
def contains(keys: np.ndarray, key: int) -> bool:
    if keys.size == 0:
        return False
    return keys[slot_of(keys, shift_of(keys.size), key)] == key


def capacity_for(count: int) -> int:
    """The smallest power-of-two capacity that holds ``count + 1`` entries within the load."""
    capacity = 16
    while (count + 1) > capacity * MAX_LOAD:
        capacity *= 2
    return capacity


def grown(keys: np.ndarray, vals: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """A copy of the table with room for at least one more entry (rehashed)."""
    capacity = capacity_for(count)
    new_keys = np.full(capacity, EMPTY, dtype=np.int64)
    new_vals = np.zeros(capacity, dtype=np.float64)
    used = keys != EMPTY
    insert_all(new_keys, new_vals, keys[used], vals[used])
    return new_keys, new_vals
