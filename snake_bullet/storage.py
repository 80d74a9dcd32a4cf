"""The one place where files are written.

Every file goes through :func:`atomic_write_bytes` (temporary file in the same
directory, fsync, rename), so a crash leaves either the old or the new file,
never a torn one.  Binary artefacts that must be verified on load (checkpoints,
Q-tables, primitive caches) use the *checked* container: a one-line JSON header
carrying the format name, version, payload length and SHA-256, followed by the
payload bytes.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CorruptFileError

_MAGIC = "snake-bullet"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_cache_dir() -> Path:
    """The user's cache folder: ``$SNAKE_BULLET_CACHE``, else ``$XDG_CACHE_HOME/snake-bullet``."""
    env = os.environ.get("SNAKE_BULLET_CACHE")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "snake-bullet"


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically: temp file, fsync, rename, fsync dir."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600 would hide results from others
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    dir_fd = os.open(target.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
    return target


def check_writable_dir(path: str | os.PathLike[str]) -> None:
    """Raise :class:`OSError` now if files cannot be written into folder ``path``.

    The cheap check a command runs before its expensive work (a cache fill, a training
    run), so an unwritable ``--out`` fails in a second, not after the work is lost.  It
    does what the atomic writer will do, creating the missing folders and a temporary
    file in the last one, then removes everything it made: a read-only file system, a
    name too long, a path under a file or a folder without write permission all fail
    here, for root too (``os.access`` would pass them).
    """
    target = Path(path)
    if os.path.lexists(target) and not target.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(target))
    missing: list[Path] = []
    probe = target
    while not os.path.lexists(probe):  # False for a name too long: mkdir reports it below
        missing.append(probe)
        if probe.parent == probe:
            break
        probe = probe.parent
    created: list[Path] = []
    try:
        for folder in reversed(missing):
            folder.mkdir()  # NotADirectoryError under a file, ENAMETOOLONG, EROFS, EACCES
            created.append(folder)
        try:
            fd, tmp = tempfile.mkstemp(dir=target, prefix=".write-check.", suffix=".tmp")
        except OSError as exc:  # name the folder, not the probe file
            raise type(exc)(exc.errno, exc.strerror, str(target)) from None
        os.close(fd)
        os.unlink(tmp)
    finally:
        for folder in reversed(created):
            folder.rmdir()


def check_writable_file(path: str | os.PathLike[str]) -> None:
    """Raise :class:`OSError` now if :func:`atomic_write_bytes` could not write ``path``."""
    target = Path(path)
    if target.is_dir():
        raise IsADirectoryError(errno.EISDIR, "Is a directory", str(target))
    check_writable_dir(target.parent)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Atomic UTF-8 text write (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_checked(path: str | os.PathLike[str], payload: bytes, *, kind: str, version: int) -> Path:
    """Write ``payload`` in the checked container with a SHA-256 header."""
    header = {
        "magic": _MAGIC,
        "kind": kind,
        "version": version,
        "length": len(payload),
        "sha256": hashlib.sha256(payload).hexdigest(),
    }
    line = json.dumps(header, sort_keys=True).encode("ascii") + b"\n"
    return atomic_write_bytes(path, line + payload)


def read_checked(path: str | os.PathLike[str], *, kind: str, version: int) -> bytes:
    """Read and verify a checked container; raise :class:`CorruptFileError` on any mismatch."""
    source = Path(path)
    raw = source.read_bytes()
    newline = raw.find(b"\n")
    try:
        if newline < 0:
            raise ValueError("no header line")
        header = json.loads(raw[:newline].decode("ascii"))
        if not isinstance(header, dict) or header.get("magic") != _MAGIC:
            raise ValueError("not a snake-bullet file")
    except ValueError as exc:
        raise CorruptFileError(f"{source}: unreadable header ({exc})") from None
    if header.get("kind") != kind:
        raise CorruptFileError(f"{source}: expected a {kind!r} file, got {header.get('kind')!r}")
    if header.get("version") != version:
        raise CorruptFileError(
            f"{source}: expected format version {version}, got {header.get('version')!r}"
        )
    payload = raw[newline + 1 :]
    if len(payload) != header.get("length"):
        raise CorruptFileError(
            f"{source}: truncated, expected {header.get('length')} payload bytes, "
            f"got {len(payload)}"
        )
    if hashlib.sha256(payload).hexdigest() != header.get("sha256"):
        raise CorruptFileError(f"{source}: checksum mismatch (file is corrupted)")
    return payload


def arrays_to_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """Serialise named arrays as an uncompressed ``.npz`` in memory (no pickle)."""
    buffer = io.BytesIO()
    np.savez(buffer, **dict(arrays))  # type: ignore[arg-type]  # numpy stubs mistype **kwds
    return buffer.getvalue()


def arrays_from_bytes(payload: bytes) -> dict[str, np.ndarray]:
    """Inverse of :func:`arrays_to_bytes`; refuses pickled objects."""
    with np.load(io.BytesIO(payload), allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def write_checked_arrays(
    path: str | os.PathLike[str],
    arrays: Mapping[str, np.ndarray],
    *,
    kind: str,
    version: int,
    meta: Mapping[str, Any] | None = None,
) -> Path:
    """Checked container holding named arrays plus a JSON ``meta`` dict."""
    payload = dict(arrays)
    payload["__meta__"] = np.frombuffer(
        json.dumps(dict(meta or {}), sort_keys=True).encode("utf-8"), dtype=np.uint8
    )
    return write_checked(path, arrays_to_bytes(payload), kind=kind, version=version)


def read_checked_arrays(
    path: str | os.PathLike[str], *, kind: str, version: int
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Inverse of :func:`write_checked_arrays`: ``(arrays, meta)``."""
    arrays = arrays_from_bytes(read_checked(path, kind=kind, version=version))
    meta_raw = arrays.pop("__meta__", np.zeros(0, dtype=np.uint8))
    meta = json.loads(meta_raw.tobytes().decode("utf-8") or "{}")
    return arrays, meta


# -- append-only journals ---------------------------------------------------------
# A journal is a one-line JSON header (format name, version, record size, meta),
# written atomically, followed by fixed-size records, each its payload and the
# first 8 bytes of the payload's SHA-256.  Appends are single O_APPEND writes
# followed by fsync, so a crash leaves at most one torn record at the end; fixed
# sizes let a reader drop a damaged record and keep every record after it.
_JOURNAL_MAGIC = "snake-bullet-journal"
_DIGEST = 8


def journal_header(
    *, kind: str, version: int, record_size: int, meta: Mapping[str, Any] | None = None
) -> bytes:
    """The header line of a journal with these properties (compare it to detect a foreign one)."""
    header = {
        "magic": _JOURNAL_MAGIC,
        "kind": kind,
        "version": version,
        "record_size": record_size,
        "meta": dict(meta or {}),
    }
    return json.dumps(header, sort_keys=True).encode("ascii") + b"\n"


def create_journal(path: str | os.PathLike[str], header: bytes) -> Path:
    """Start an empty journal (atomically: the header is never seen torn)."""
    return atomic_write_bytes(path, header)


def append_records(path: str | os.PathLike[str], records: list[bytes]) -> None:
    """Append checksummed records to an existing journal in one write, then fsync."""
    if not records:
        return
    data = b"".join(r + hashlib.sha256(r).digest()[:_DIGEST] for r in records)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
        os.fsync(fd)
    finally:
        os.close(fd)


def truncate_journal(path: str | os.PathLike[str], length: int) -> None:
    """Cut a journal back to ``length`` bytes in place: its header (compaction) or the
    end of its last whole record (a torn append).  In place, because other processes
    may hold the file open to append."""
    fd = os.open(path, os.O_WRONLY)
    try:
        os.ftruncate(fd, length)
        os.fsync(fd)
    finally:
        os.close(fd)


def read_journal(
    path: str | os.PathLike[str], header: bytes, record_size: int, offset: int = 0
) -> tuple[list[bytes], int, int]:
    """Records of a journal from byte ``offset`` (0: the first record).

    Returns ``(payloads, dropped, end)``: the records that pass their checksum, how
    many were dropped (a bad checksum or a torn last record) and the offset after the
    last whole record.  A header other than ``header`` raises :class:`CorruptFileError`.
    """
    source = Path(path)
    raw = source.read_bytes()
    if not raw.startswith(header):
        first = raw[: raw.find(b"\n")] if b"\n" in raw else raw[:80]
        raise CorruptFileError(f"{source}: not a journal of this kind ({first[:120]!r})")
    start = max(offset, len(header))
    frame = record_size + _DIGEST
    body = raw[start:]
    whole = len(body) // frame
    payloads, dropped = [], 0
    for i in range(whole):
        record = body[i * frame : i * frame + record_size]
        digest = body[i * frame + record_size : (i + 1) * frame]
        if hashlib.sha256(record).digest()[:_DIGEST] == digest:
            payloads.append(record)
        else:
            dropped += 1
    if len(body) % frame:
        dropped += 1
    return payloads, dropped, start + whole * frame


class FileLock:
    """An exclusive advisory lock (``flock``) on ``path``, created empty if missing.

    Serialises appends and compactions between processes sharing a cache.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._fd = -1

    def __enter__(self) -> FileLock:
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
        fcntl.flock(self._fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc: object) -> None:
        os.close(self._fd)  # closing releases the lock
        self._fd = -1
