"""Where the primitive cache lives on disk: a checked base file plus an append-only journal.

Why two files: a fill (prefill, on-demand during training, a Ray shard) produces
primitives one at a time over minutes or hours, and rewriting the whole base file
after each would cost more than the physics at N = 15.  New primitives are
appended to ``<stem>.journal`` instead, as fixed-size checksummed records
(:func:`snake_bullet.storage.append_records`), and :meth:`CacheStore.compact` folds
them into the base ``<stem>.sbc`` (atomic rewrite, then an empty journal is
renamed over the old one).  So a ``kill -9`` at any moment leaves a base that passes its
checksum and a journal whose whole records are all good; at most the records not
yet flushed are lost (the cache flushes every second).

Several processes may share one cache (sweep cells, on-demand runs side by
side): appends and compactions take an exclusive ``flock`` on ``<stem>.lock``,
and a compaction merges what is on disk with what it holds, so nobody's
primitives are dropped.  :meth:`CacheStore.poll` picks up what the others
appended, so two cells do not simulate the same pair twice.

Damage is reported in one line and repaired: a base that fails its checksum or
belongs to other physics is rebuilt; a journal of another key is started again;
a damaged or torn record is dropped and every other record kept.  So is an entry
holding a non-finite value (NaN or ±inf), whatever its checksum says: no physics
step moves the body by NaN, so the writer was wrong, and the entry is simulated again.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CorruptFileError
from snake_bullet.storage import (
    FileLock,
    append_records,
    create_journal,
    journal_header,
    read_checked_arrays,
    read_journal,
    truncate_journal,
    write_checked_arrays,
)

Shape = tuple[int, ...]
Key = tuple[Shape, Shape]
Value = tuple[float, ...]


class CacheStore:
    """The base file and journal of one cache key (``units`` joints, ``width`` floats)."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        kind: str,
        version: int,
        key: str,
        units: int,
        width: int,
        meta: Mapping[str, Any],
        notify: Callable[[str], None],
    ) -> None:
        self.path = Path(path)
        self.journal_path = self.path.with_name(self.path.stem + ".journal")
        self.lock_path = self.path.with_name(self.path.stem + ".lock")
        self.kind, self.version, self.key = kind, version, key
        self.units, self.width = units, width
        self.meta = {**meta, "key": key, "units": units}
        self.notify = notify
        self._dtype = np.dtype(
            [("shape", "<i2", (units,)), ("target", "<i2", (units,)), ("value", "<f8", (width,))]
        )
        self.record_size = self._dtype.itemsize
        self.header = journal_header(
            kind=f"{kind}-journal", version=version, record_size=self.record_size, meta=self.meta
        )
        self._offset = 0  # journal bytes already read
        self._base_mtime: int | None = None
        self._journal_dropped = False  # the last repairing read dropped non-finite records

    # -- reading ------------------------------------------------------------------------
    def load(self) -> tuple[dict[Key, Value], bool]:
        """Everything on disk: ``(entries, base_needs_rewrite)``; damage noted in one line each."""
        entries, ok = self._read_base()
        self._journal_dropped = False
        if self.journal_path.exists():  # reading creates nothing (no lock file otherwise)
            with FileLock(self.lock_path):
                entries.update(self._read_journal(repair=True))
        return entries, not ok or self._journal_dropped

    def poll(self) -> dict[Key, Value]:
        """Entries other processes added since the last read (a compaction re-reads the base)."""
        try:
            size = self.journal_path.stat().st_size
        except FileNotFoundError:
            size = 0
        new: dict[Key, Value] = {}
        if size < self._offset or self._base_changed():  # someone compacted
            new, _ = self._read_base(quiet=True)
            self._offset = 0
        if size > max(self._offset, len(self.header)):
            with FileLock(self.lock_path):
                new.update(self._read_journal(repair=False, quiet=True))
        return new

    def _base_changed(self) -> bool:
        try:
            return self.path.stat().st_mtime_ns != self._base_mtime
        except FileNotFoundError:
            return self._base_mtime is not None

    def _read_base(self, quiet: bool = False) -> tuple[dict[Key, Value], bool]:
        if not self.path.exists():
            self._base_mtime = None
            return {}, True
        try:
            self._base_mtime = self.path.stat().st_mtime_ns
            arrays, meta = read_checked_arrays(self.path, kind=self.kind, version=self.version)
            if meta.get("key") != self.key:
                raise CorruptFileError(f"{self.path}: physics key mismatch")
            shapes, targets, values = arrays["shapes"], arrays["targets"], arrays["values"]
            if (
                shapes.shape != targets.shape
                or shapes.shape[1:] != (self.units,)
                or values.shape != (len(shapes), self.width)
            ):
                raise CorruptFileError(f"{self.path}: inconsistent array shapes")
        except (CorruptFileError, KeyError, ValueError) as exc:
            if not quiet:
                self.notify(f"primitive cache {self.path} is corrupted ({exc}); rebuilding it")
            return {}, False
        entries, dropped = _entries(shapes, targets, values)
        if dropped and not quiet:
            self.notify(_nonfinite_note(self.path, dropped, len(entries)))
        return entries, not dropped

    def _read_journal(self, repair: bool, quiet: bool = False) -> dict[Key, Value]:
        """Journal records from the last offset (caller holds the lock)."""
        if not self.journal_path.exists():
            self._offset = 0
            return {}
        try:
            payloads, dropped, end = read_journal(
                self.journal_path, self.header, self.record_size, self._offset
            )
        except (CorruptFileError, OSError) as exc:
            if not quiet:
                self.notify(
                    f"primitive cache journal {self.journal_path} is not one of this cache "
                    f"({exc}); starting it again"
                )
            if repair:
                create_journal(self.journal_path, self.header)
            self._offset = len(self.header)
            return {}
        if dropped and not quiet:
            self.notify(
                f"primitive cache journal {self.journal_path}: dropped {dropped} damaged or torn "
                f"record(s) (a crash mid-write), kept {len(payloads)}"
            )
        if repair and self.journal_path.stat().st_size > end:
            truncate_journal(self.journal_path, end)  # later appends must start on a frame
        self._offset = end
        entries, dropped = self._decode(b"".join(payloads))
        if dropped and not quiet:
            self.notify(_nonfinite_note(self.journal_path, dropped, len(entries)))
        self._journal_dropped = self._journal_dropped or (repair and dropped > 0)
        return entries

    def _decode(self, data: bytes) -> tuple[dict[Key, Value], int]:
        records = np.frombuffer(data, dtype=self._dtype)
        return _entries(records["shape"], records["target"], records["value"])

    # -- writing ------------------------------------------------------------------------
    def append(self, items: Iterable[tuple[Key, Value]]) -> None:
        """Journal new entries (one write and fsync); the base is left alone."""
        items = list(items)
        if not items:
            return
        records = np.empty(len(items), dtype=self._dtype)
        for i, ((shape, target), value) in enumerate(items):
            records[i] = (shape, target, value)
        with FileLock(self.lock_path):
            if not self.journal_path.exists():
                create_journal(self.journal_path, self.header)
                self._offset = len(self.header)
            at_end = self._offset == self.journal_path.stat().st_size
            append_records(
                self.journal_path,
                [records[i : i + 1].tobytes() for i in range(len(records))],
            )
            if at_end:  # nobody else wrote in between: our own records need no re-read
                self._offset = self.journal_path.stat().st_size

    def compact(self, entries: dict[Key, Value]) -> dict[Key, Value]:
        """Fold everything (disk and ``entries``) into the base file and empty the journal.

        Returns the merged entries, so the caller also learns what others added.
        """
        with FileLock(self.lock_path):
            merged, _ = self._read_base(quiet=True)
            self._offset = 0
            merged.update(self._read_journal(repair=False, quiet=True))
            merged.update(entries)
            keys = sorted(merged)
            units, width = self.units, self.width
            write_checked_arrays(
                self.path,
                {
                    "shapes": np.array([k[0] for k in keys], dtype=np.int16).reshape(-1, units),
                    "targets": np.array([k[1] for k in keys], dtype=np.int16).reshape(-1, units),
                    "values": np.array([merged[k] for k in keys], dtype=np.float64).reshape(
                        -1, width
                    ),
                },
                kind=self.kind,
                version=self.version,
                meta=self.meta,
            )
            self._base_mtime = self.path.stat().st_mtime_ns
            if self.journal_path.exists():  # appenders open it per write: a rename is safe
                create_journal(self.journal_path, self.header)
                self._offset = len(self.header)
        return merged


def _nonfinite_note(path: Path, dropped: int, kept: int) -> str:
    return (
        f"primitive cache {path} holds {dropped} entry(ies) with a non-finite value "
        f"(NaN or inf) behind a sound checksum; dropped them (they are simulated again), "
        f"kept {kept}"
    )


def _entries(
    shapes: np.ndarray, targets: np.ndarray, values: np.ndarray
) -> tuple[dict[Key, Value], int]:
    """Row-aligned arrays (base file or journal records) as ``{(shape, target): value}``,
    without the rows holding a non-finite value, and how many those were."""
    finite = np.isfinite(values).all(axis=1)
    dropped = int(len(finite) - np.count_nonzero(finite))
    if dropped:
        shapes, targets, values = shapes[finite], targets[finite], values[finite]
    return {
        (tuple(s), tuple(t)): tuple(v)
        for s, t, v in zip(shapes.tolist(), targets.tolist(), values.tolist(), strict=True)
    }, dropped
