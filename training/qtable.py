"""Q-tables: dense numpy when it fits the memory budget, sparse otherwise.

Both expose ``values``, an object indexed by ``state * n_actions + action``
that reads 0.0 for unseen entries and takes assignments: a ``memoryview`` of
the dense array, or a dict that does not insert on read.  The learner's hot
loop is therefore the same code for both, and neither pays numpy's per-scalar
overhead.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CorruptFileError, expected
from snake_bullet.io import read_checked_arrays, write_checked_arrays

FORMAT = "qtable"
VERSION = 1


class _SparseValues(dict[int, float]):
    def __missing__(self, key: int) -> float:
        return 0.0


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
            self.values = _SparseValues()

    # -- inspection ---------------------------------------------------------------
    def row(self, state: int) -> list[float]:
        base = state * self.n_actions
        return [self.values[base + a] for a in range(self.n_actions)]

    def greedy(self, state: int) -> int:
        row = self.row(state)
        return row.index(max(row))

    @property
    def memory_bytes(self) -> int:
        """Bytes held now (the dense array, or ~the dict's entries)."""
        if self._array is not None:
            return int(self._array.nbytes)
        return len(self.values) * 100  # ~ dict slot + int key + float value

    def visited_states(self) -> int:
        """States with a non-zero Q entry (the same definition for both kinds)."""
        if self._array is not None:
            return int(np.count_nonzero(self._array.reshape(-1, self.n_actions).any(axis=1)))
        return len({k // self.n_actions for k, v in self.values.items() if v != 0.0})

    def describe(self) -> str:
        return (
            f"{self.kind} Q-table: {self.n_states:,} states x {self.n_actions} actions, "
            f"{self.memory_bytes / 2**20:.1f} MiB held (dense would be "
            f"{self.dense_bytes / 2**20:,.1f} MiB)"
        )

    # -- persistence --------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        if self._array is not None:
            return {"dense": self._array.copy()}  # a snapshot, not the live table
        keys = np.fromiter(self.values.keys(), dtype=np.int64, count=len(self.values))
        vals = np.fromiter(self.values.values(), dtype=np.float64, count=len(self.values))
        order = np.argsort(keys)
        return {"keys": keys[order], "values": vals[order]}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        if self._array is not None:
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
            self.values.clear()
            self.values.update(zip(arrays["keys"].tolist(), arrays["values"].tolist(), strict=True))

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
