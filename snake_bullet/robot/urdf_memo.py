"""An on-disk memo of the two yourdfpy results every command needs, so most start without it.

Importing yourdfpy costs about a CPU-second (it pulls in trimesh, scipy and
networkx), a third of a warm paper run.  Both of its uses here are pure
functions of small inputs: the unit spec read from the unit URDF's bytes
(:meth:`UnitSpec.from_urdf`), and the byte-stable text of an N-unit snake
(:func:`snake_bullet.robot.generator.urdf_text`).  So each result is stored once, in
``<cache dir>/urdf/``, under a hash of its inputs, of the yourdfpy and lxml
versions and of the source of the module that computes it: another file, a new
yourdfpy or an edited parser or generator gives another name and is computed
afresh.  Entries are checksummed (:func:`~snake_bullet.storage.write_checked`); a
damaged one is ignored and rewritten.  The memo only ever saves time: if the
cache folder cannot be written, the result is computed and returned as before.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from contextlib import suppress
from importlib import metadata
from pathlib import Path
from typing import Any

from snake_bullet.errors import CorruptFileError
from snake_bullet.storage import default_cache_dir, read_checked, write_checked

KIND = "urdf-memo"
VERSION = 1

_versions: str | None = None


def _library_versions() -> str:
    """yourdfpy's and lxml's versions, read from their metadata (no import)."""
    global _versions
    if _versions is None:
        found = []
        for name in ("yourdfpy", "lxml"):
            try:
                found.append(f"{name}={metadata.version(name)}")
            except metadata.PackageNotFoundError:
                found.append(f"{name}=?")
        _versions = ",".join(found)
    return _versions


def memo_path(kind: str, code: Path, inputs: bytes) -> Path:
    """Where the result of ``kind`` on ``inputs``, computed by the module ``code``, lives."""
    digest = hashlib.sha256()
    for part in (kind.encode(), _library_versions().encode(), code.read_bytes(), inputs):
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return default_cache_dir() / "urdf" / f"{kind}-{digest.hexdigest()[:24]}.json"


def remembered(kind: str, code: Path, inputs: bytes, compute: Callable[[], Any]) -> Any:
    """``compute()``'s JSON-able result: from the memo if there, else computed and stored."""
    path = memo_path(kind, code, inputs)
    try:
        return json.loads(read_checked(path, kind=KIND, version=VERSION))
    except (OSError, CorruptFileError, ValueError):
        pass  # absent, unreadable or damaged: compute it again
    result = compute()
    with suppress(OSError):  # a read-only or full cache folder only costs the time saved
        write_checked(path, json.dumps(result).encode("utf-8"), kind=KIND, version=VERSION)
    return result
