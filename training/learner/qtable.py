"""Q-tables: dense numpy when it fits the memory budget, a hash table otherwise.

Both expose ``values``, an object indexed by ``state * n_actions + action``
that reads 0.0 for unseen entries and takes assignments: a ``memoryview`` of
the dense array, or a view of the open-addressing table of
:mod:`training.learner.hashtable` that does not insert on read.  The readable learner
is therefore the same code for both.  The compiled trial loop works on the same
storage (:meth:`QTable.dense_array` or :attr:`QTable.hash`), so nothing is
copied between the two paths.  A sparse table's entries are the keys ever
assigned (an update that leaves 0.0 still creates one), on both paths.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CorruptFileError, expected
from snake_bullet.storage import read_checked_arrays, write_checked_arrays
from training.learner import hashtable

FORMAT = "qtable"
VERSION = 1


class HashValues:
    """``int -> float`` over a :mod:`training.learner.hashtable` table; absent keys read 0.0.

    ``keys``, ``vals`` and ``count`` (a one-element int64 array, so the kernel can
    update it in place) are replaced when the table grows.
    """

    def __init__(self) -> None:
        self.keys = np.empty(0, dtype=np.int64)
        self.vals = np.empty(0, dtype=np.float64)
        self.count = np.zeros(1, dtype=np.int64)

    def __len__(self) -> int:
        return int(self.count[0])

    def __getitem__(self, key: int) -> float:
        return float(hashtable.lookup(self.keys, self.vals, key))

    def __setitem__(self, key: int, value: float) -> None:
        if not hashtable.contains(self.keys, key):
            if len(self) + 1 > self.keys.size * hashtable.MAX_LOAD:
                self.grow()
            self.count[0] += 1
        hashtable.insert_all(
            self.keys,
            self.vals,
            np.array([key], dtype=np.int64),
            np.array([value], dtype=np.float64),
        )

    def grow(self) -> None:
        """Make room for at least one more entry (rehash into twice the capacity)."""
        self.keys, self.vals = hashtable.grown(self.keys, self.vals, len(self))

    def entries(self) -> tuple[np.ndarray, np.ndarray]:
        """Keys in increasing order and their values."""
        used = self.keys != hashtable.EMPTY
        keys, vals = self.keys[used], self.vals[used]
        order = np.argsort(keys, kind="stable")
        return keys[order], vals[order]

    def replace(self, keys: np.ndarray, vals: np.ndarray) -> None:
        """Hold exactly these entries (``keys`` distinct)."""
        capacity = hashtable.capacity_for(len(keys)) if len(keys) else 0
        self.keys = np.full(capacity, hashtable.EMPTY, dtype=np.int64)
        self.vals = np.zeros(capacity, dtype=np.float64)
        self.count[0] = hashtable.insert_all(
            self.keys,
            self.vals,
            np.ascontiguousarray(keys, dtype=np.int64),
            np.ascontiguousarray(vals, dtype=np.float64),
        )


class QTable:
    def __init__(
        self, n_states: int, n_actions: int, budget_mb: float = 256.0, kind: str | None = None
    ) -> None:
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.dense_bytes = self.n_states * self.n_actions * 8
        if kind is None:
            kind = "dense" if self.dense_bytes <= budget_mb * 2**20 else "sparse"
        if kind not in ("dense", "sparse"):
            raise CorruptFileError(expected("Q-table kind", "'dense' or 'sparse'", kind))
        self.kind = kind
        self._array: np.ndarray | None = None
        self.values: Any
        if self.kind == "dense":
            self._array = np.zeros(self.n_states * self.n_actions, dtype=np.float64)
            self.values = memoryview(self._array)  # type: ignore[arg-type]  # ndarray is a buffer
        else:
            self.values = HashValues()

    # -- inspection ---------------------------------------------------------------
    def row(self, state: int) -> list[float]:
        base = state * self.n_actions
        return [self.values[base + a] for a in range(self.n_actions)]

    def greedy(self, state: int) -> int:
        row = self.row(state)
        return row.index(max(row))

    @property
    def memory_bytes(self) -> int:
        """Bytes held now (the dense array, or the hash table's two arrays)."""
        if self._array is not None:
            return int(self._array.nbytes)
        return int(self.values.keys.nbytes + self.values.vals.nbytes)

    def dense_array(self) -> np.ndarray:
        """The live dense table (for the compiled loop); only for ``kind == 'dense'``."""
        assert self._array is not None, "not a dense table"
        return self._array

    @property
    def hash(self) -> HashValues:
        """The live hash table (for the compiled loop); only for ``kind == 'sparse'``."""
        assert isinstance(self.values, HashValues), "not a sparse table"
        return self.values

    def visited_states(self) -> int:
        """States with a non-zero Q entry (the same definition for both kinds)."""
        if self._array is not None:
            return int(np.count_nonzero(self._array.reshape(-1, self.n_actions).any(axis=1)))
        keys, vals = self.values.entries()
        return int(np.unique(keys[vals != 0.0] // self.n_actions).size)

    def describe(self) -> str:
        return (
            f"{self.kind} Q-table: {self.n_states:,} states x {self.n_actions} actions, "
            f"{self.memory_bytes / 2**20:.1f} MiB held (dense would be "
            f"{self.dense_bytes / 2**20:,.1f} MiB)"
        )

    # -- persistence --------------------------------------------------------------
    def to_arrays(self, compact: bool = False) -> dict[str, np.ndarray]:
        """A snapshot; ``compact`` stores a dense table as its non-zero entries (checkpoints:
        a p = 8 table is 2.9 MB, its visited part a fifth of that), which loads back to
        the same bytes."""
        if self._array is not None:
            if compact:
                index = np.flatnonzero(self._array.view(np.int64))  # -0.0 counts as set
                index = index.astype(np.int32 if self._array.size < 2**31 else np.int64)
                return {"dense_index": index, "dense_value": self._array[index]}
            return {"dense": self._array.copy()}
        keys, vals = self.values.entries()
        return {"keys": keys, "values": vals}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        if self._array is not None:
            if "dense_index" in arrays and "dense_value" in arrays:
                index, value = arrays["dense_index"], arrays["dense_value"]
                size = self._array.size
                if (
                    index.ndim != 1
                    or index.shape != value.shape
                    or (len(index) and not 0 <= int(index.min()) <= int(index.max()) < size)
                ):
                    raise CorruptFileError(
                        expected("compact dense Q-table", "in-range indices", index.shape)
                    )
                self._array[:] = 0.0
                self._array[index] = value
                return
            dense = arrays.get("dense")
            if dense is None or dense.shape != self._array.shape:
                got = None if dense is None else dense.shape
                raise CorruptFileError(expected("dense Q-table", str(self._array.shape), got))
            self._array[:] = dense
        else:
            if "keys" not in arrays or "values" not in arrays:
                raise CorruptFileError(
                    expected("sparse Q-table", "keys and values", sorted(arrays))
                )
            keys, vals = arrays["keys"], arrays["values"]
            if (
                keys.shape != vals.shape
                or keys.ndim != 1
                or len(np.unique(keys)) != len(keys)
                or (len(keys) and int(keys.min()) < 0)
            ):
                raise CorruptFileError(
                    expected("sparse Q-table", "distinct keys, one value each", keys.shape)
                )
            self.values.replace(keys, vals)

    def save(self, path: str | os.PathLike[str]) -> Path:
        return write_checked_arrays(
            path,
            self.to_arrays(),
            kind=FORMAT,
            version=VERSION,
            meta={"n_states": self.n_states, "n_actions": self.n_actions, "kind": self.kind},
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str], budget_mb: float = 256.0) -> QTable:
        arrays, meta = read_checked_arrays(path, kind=FORMAT, version=VERSION)
        # The file's kind wins: a sparse table stays sparse under any budget.
        table = cls(meta["n_states"], meta["n_actions"], budget_mb, kind=meta.get("kind"))
        table.load_arrays(arrays)
        return table

    def equals(self, other: QTable) -> bool:
        mine, theirs = self.to_arrays(), other.to_arrays()
        return mine.keys() == theirs.keys() and all(
            np.array_equal(mine[k], theirs[k]) for k in mine
        )
