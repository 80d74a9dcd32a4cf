"""What a primitive-cache folder holds, which of it the installed code still uses, and
removing the rest (``snake-bullet cache list`` and ``cache prune``).

Every key change (a release that edits the simulation, another engine, other physics)
leaves the old files behind under hash names.  Each key's files (the base ``.sbc``, its
``.journal`` and ``.lock``: :mod:`snake_bullet.cache.store`) carry the key and what it
was made of (N, the physics with its engine, the validity bounds) in their headers.  A
listing reads those without loading a primitive (the base's header line and its
``.npz`` directory, the journal's header line), then recomputes the key the installed
code gives the same inputs (:func:`snake_bullet.cache.memo.physics_key`) for the default
unit, or the one a config names: equal is *current*, different is *stale*, and
*unknown* means the engine's library is not installed, so nothing can tell.

Removing takes each key's lock without waiting: one that another process holds (it is
appending or compacting at this moment) refuses the whole prune before any file goes.
A process that has the cache open between two writes holds no lock; it writes what it
holds back at its next save, so nothing it uses is lost.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import zipfile
from collections.abc import Iterable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.cache.memo import FORMAT, VERSION, physics_key
from snake_bullet.cache.primitive import Validity
from snake_bullet.errors import CacheError, SnakeBulletError
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import require_engine

#: ``primitives-N<units>-<key prefix>.<suffix>``: the files of one key.
_NAME = re.compile(r"^(primitives-N(\d+)-([0-9a-f]+))\.(sbc|journal|lock)$")
_DIGEST = 8  # bytes of checksum after each journal record (snake_bullet.storage)
STATUSES = ("current", "stale", "unknown")


@dataclass(frozen=True)
class CacheKey:
    """The files of one key in a cache folder and what they say about themselves."""

    stem: str
    files: tuple[Path, ...]
    units: int
    engine: str | None
    physics: str  # short: the settings that differ from the engine's defaults
    size: int  # bytes, all its files
    entries: int  # base rows plus journal records
    status: str  # one of STATUSES
    reason: str  # why stale or unknown; "" when current


def scan(directory: Path, spec: UnitSpec) -> tuple[list[CacheKey], list[Path]]:
    """Every key's files in ``directory`` (by N, then name), and the other entries there."""
    groups: dict[str, list[Path]] = {}
    others: list[Path] = []
    for path in sorted(directory.iterdir()) if directory.is_dir() else []:
        match = _NAME.match(path.name)
        if match and path.is_file():
            groups.setdefault(match.group(1), []).append(path)
        else:
            others.append(path)
    keys: dict[tuple[Any, ...], str] = {}
    found = [_describe(stem, files, spec, keys) for stem, files in groups.items()]
    return sorted(found, key=lambda k: (k.units, k.stem)), others


def _describe(
    stem: str, files: list[Path], spec: UnitSpec, keys: dict[tuple[Any, ...], str]
) -> CacheKey:
    units = int(stem.split("-")[1][1:])
    size = sum(p.stat().st_size for p in files)
    by_suffix = {p.suffix: p for p in files}
    meta: dict[str, Any] | None = None
    entries, problems = 0, []
    if ".sbc" in by_suffix:
        try:
            base_meta, rows = _base_header(by_suffix[".sbc"])
            meta, entries = base_meta, entries + rows
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
            problems.append(f"base unreadable: {exc}")
    if ".journal" in by_suffix:
        try:
            journal_meta, records = _journal_header(by_suffix[".journal"])
            meta, entries = meta or journal_meta, entries + records
        except (OSError, ValueError, KeyError) as exc:
            problems.append(f"journal unreadable: {exc}")
    engine, short, status, reason = None, "?", "stale", "; ".join(problems) or "no header"
    if meta is not None:
        recorded = meta.get("physics")
        physics: dict[str, Any] = recorded if isinstance(recorded, dict) else {}
        engine = physics.get("engine") if isinstance(physics.get("engine"), str) else None
        short = _short_physics(physics)
        status, reason = _status(meta, units, spec, keys)
    return CacheKey(stem, tuple(files), units, engine, short, size, entries, status, reason)


def _base_header(path: Path) -> tuple[dict[str, Any], int]:
    """The base's meta and row count, read from its header line and ``.npz`` directory."""
    with path.open("rb") as handle:
        header = json.loads(handle.readline().decode("ascii"))
        if header.get("kind") != FORMAT or header.get("version") != VERSION:
            raise ValueError(f"a {header.get('kind')!r} file of version {header.get('version')!r}")
        with zipfile.ZipFile(handle) as archive:
            with archive.open("__meta__.npy") as member:
                meta = json.loads(np.load(member, allow_pickle=False).tobytes().decode("utf-8"))
            with archive.open("shapes.npy") as member:
                version = np.lib.format.read_magic(member)
                shape = _array_shape(member, version)
    return meta, int(shape[0])


def _array_shape(member: Any, version: tuple[int, int]) -> tuple[int, ...]:
    if version == (1, 0):
        return tuple(np.lib.format.read_array_header_1_0(member)[0])
    return tuple(np.lib.format.read_array_header_2_0(member)[0])


def _journal_header(path: Path) -> tuple[dict[str, Any], int]:
    """The journal's meta and whole-record count, from its header line and its size."""
    with path.open("rb") as handle:
        line = handle.readline()
    header = json.loads(line.decode("ascii"))
    if header.get("kind") != f"{FORMAT}-journal" or header.get("version") != VERSION:
        raise ValueError(f"a {header.get('kind')!r} journal of version {header.get('version')!r}")
    frame = int(header["record_size"]) + _DIGEST
    return dict(header["meta"]), (path.stat().st_size - len(line)) // frame


def _short_physics(physics: dict[str, Any]) -> str:
    """The settings that differ from the engine's defaults, or ``default``."""
    try:
        defaults = PhysicsConfig(engine=physics.get("engine", PhysicsConfig.engine)).as_dict()
    except (SnakeBulletError, TypeError):
        defaults = PhysicsConfig().as_dict()
    changed = [
        f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
        for k, v in sorted(physics.items())
        if k != "engine" and defaults.get(k) != v
    ]
    return ", ".join(changed) or "default"


def _status(
    meta: dict[str, Any], units: int, spec: UnitSpec, keys: dict[tuple[Any, ...], str]
) -> tuple[str, str]:
    """``(status, reason)``: does the installed code give these inputs this key?"""
    physics, validity = meta.get("physics"), meta.get("validity")
    if not isinstance(physics, dict) or not isinstance(validity, dict):
        return "stale", "no physics in its header"
    engine = physics.get("engine")
    memo = (units, json.dumps(physics, sort_keys=True), json.dumps(validity, sort_keys=True))
    if memo not in keys:
        try:
            config = PhysicsConfig(**physics)
            bounds = Validity(**validity)
        except (SnakeBulletError, TypeError) as exc:
            return "stale", f"physics this release does not take ({exc})"
        try:
            require_engine(config.engine)
        except SnakeBulletError:
            return "unknown", f"engine {engine!r} is not installed"
        try:
            body = Body(spec, units, config)
        except SnakeBulletError as exc:
            return "stale", f"a body this release refuses ({exc})"
        keys[memo] = physics_key(body, bounds)
    if meta.get("key") != keys[memo]:
        return "stale", "the installed code uses another key for these settings"
    return "current", ""


def select(
    found: Iterable[CacheKey],
    *,
    everything: bool = False,
    units: int | None = None,
    engine: str | None = None,
) -> list[CacheKey]:
    """What ``cache prune`` removes: those of ``units`` and/or ``engine`` when given,
    else all of them with ``everything``, else the stale ones."""
    found = list(found)
    if units is not None or engine is not None:
        return [
            k
            for k in found
            if (units is None or k.units == units) and (engine is None or k.engine == engine)
        ]
    return found if everything else [k for k in found if k.status == "stale"]


@contextmanager
def _locked(chosen: list[CacheKey]) -> Iterator[None]:
    """Hold every chosen key's lock (if it has one), or refuse without waiting."""
    with ExitStack() as stack:
        for key in chosen:
            lock = next((p for p in key.files if p.suffix == ".lock"), None)
            if lock is None:
                continue
            fd = os.open(lock, os.O_RDWR)
            stack.callback(os.close, fd)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise CacheError(
                    f"{lock} is held by another process (it is writing to that cache now); "
                    "nothing removed: run cache prune again when it is done"
                ) from None
        yield


def prune(chosen: list[CacheKey], dry_run: bool = False) -> int:
    """Remove the files of ``chosen`` (nothing when ``dry_run``), holding their locks;
    the bytes they took.  Refuses, removing nothing, when another process holds one."""
    with _locked(chosen):
        if not dry_run:
            for key in chosen:  # the lock last: it is what a writer waits on
                for path in sorted(key.files, key=lambda p: p.suffix == ".lock"):
                    path.unlink(missing_ok=True)
    return sum(k.size for k in chosen)


def human_size(size: int) -> str:
    """``size`` bytes as B, kB, MB or GB (powers of 1000)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size} B"
