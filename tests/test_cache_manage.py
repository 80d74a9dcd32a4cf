"""``cache list`` and ``cache prune``: what a cache folder holds, stale against current,
and removing exactly what was asked, never under another process's lock.

The folder holds four keys: a current PyBullet N = 2 cache (base and journal), a current
reduced N = 3 one at 480 Hz whose primitives are only in the journal, a stale N = 2 one
(filled under another simulation protocol, as an older release would have), and a base
of an old format version, plus the URDF memo's folder.

Mutations tried: comparing the recorded key with itself in ``_status`` (the stale key
reads current) fails the listing test; ignoring ``dry_run`` in ``prune`` fails the dry-run
test; skipping the lock in ``_locked`` fails the lock test (the files go); dropping the
``units`` filter in ``select`` fails the filter test (N = 2 goes too).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from snake_bullet.cache import memo as primitives
from snake_bullet.cache.manage import CacheKey, human_size, scan
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.propagation import ShapeGraph, reachable_pairs
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.storage import FileLock, write_checked_arrays
from training.cli import main


@pytest.fixture(scope="module")
def spec() -> UnitSpec:
    return UnitSpec.from_urdf()


def _pairs(units: int, count: int) -> list:
    return reachable_pairs(ShapeGraph((0,) * units, (-5, 5), 25))[:count]


def _fill(spec, folder, units, physics, count, save=True) -> Path:
    cache = PrimitiveCache(Body(spec, units, physics), folder, notify=lambda m: None)
    for pair in _pairs(units, count):
        cache.get(*pair)
    if save:
        cache.save()
    cache.close()
    return cache.path


@pytest.fixture(scope="module")
def prepared(spec, tmp_path_factory) -> dict[str, str]:
    """The four keys' stems, by role, in a folder the tests copy."""
    folder = tmp_path_factory.mktemp("prepared") / "cache"
    stems = {
        "current": _fill(spec, folder, 2, PhysicsConfig(), 3).stem,
        "journal": _fill(spec, folder, 3, PhysicsConfig(engine="reduced", hz=480.0), 4, False).stem,
    }
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(primitives, "PROTOCOL", "an-older-protocol")
        stems["stale"] = _fill(spec, folder, 2, PhysicsConfig(), 1).stem
    old = folder / "primitives-N4-0123456789abcdef.sbc"
    arrays = {"values": np.zeros((1, 4))}
    write_checked_arrays(old, arrays, kind=primitives.FORMAT, version=1, meta={"key": "old"})
    stems["old"] = old.stem
    (folder / "urdf").mkdir()
    (folder / "urdf" / "text-0.json").write_text("{}")
    return {"folder": str(folder), **stems}


@pytest.fixture
def cache(prepared, tmp_path) -> Path:
    return Path(shutil.copytree(prepared["folder"], tmp_path / "cache"))


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def _size(folder: Path, stem: str) -> int:
    return sum(p.stat().st_size for p in folder.glob(f"{stem}.*"))


def test_scan_tells_current_from_stale(spec, prepared, cache):
    found, others = scan(cache, spec)
    by_stem = {k.stem: k for k in found}
    pybullet = sorted([prepared["current"], prepared["stale"]])
    assert [k.stem for k in found] == [*pybullet, prepared["journal"], prepared["old"]]
    assert others == [cache / "urdf"]

    def expect(role, units, engine, physics, entries, status, reason, suffixes):
        stem = prepared[role]
        files = tuple(sorted(cache / f"{stem}.{s}" for s in suffixes))
        key = CacheKey(
            stem, files, units, engine, physics, _size(cache, stem), entries, status, reason
        )
        assert by_stem[stem] == key, role

    newer = "the installed code uses another key for these settings"
    expect("current", 2, "pybullet", "default", 3, "current", "", ("journal", "lock", "sbc"))
    expect("journal", 3, "reduced", "hz=480", 4, "current", "", ("journal", "lock"))
    expect("stale", 2, "pybullet", "default", 1, "stale", newer, ("journal", "lock", "sbc"))
    old = "base unreadable: a 'primitives' file of version 1"
    expect("old", 4, None, "?", 0, "stale", old, ("sbc",))


def test_cache_list_prints_every_key(prepared, cache, capsys):
    assert main(["cache", "list", "--cache-dir", str(cache)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["N", "engine", "physics", "size", "entries", "status", "file"]
    newer = "stale (the installed code uses another key for these settings)"
    rows = {
        "current": ("2", "pybullet", "default", 3, "current"),
        "stale": ("2", "pybullet", "default", 1, re.escape(newer)),
        "journal": ("3", "reduced", "hz=480", 4, "current"),
        "old": ("4", r"\?", r"\?", 0, re.escape("stale (base unreadable: a 'primitives' file")),
    }
    order = [*sorted(["current", "stale"], key=lambda r: prepared[r]), "journal", "old"]
    assert len(lines) == 6
    for line, role in zip(lines[1:5], order, strict=True):
        n, engine, physics, entries, status = rows[role]
        size = re.escape(human_size(_size(cache, prepared[role])))
        pattern = rf"{n}\s+{engine}\s+{physics}\s+{size}\s+{entries}\s+{status}.*\s{prepared[role]}"
        assert re.fullmatch(pattern, line), (role, line)
    stale_size = _size(cache, prepared["stale"]) + _size(cache, prepared["old"])
    total = sum(_size(cache, prepared[r]) for r in rows)
    assert lines[5] == (
        f"4 cache key(s), {human_size(total)} in {cache}; 2 stale ({human_size(stale_size)}): "
        "cache prune removes them; not a primitive cache, never pruned: urdf/"
    )


def test_prune_removes_the_stale_keys_by_default(prepared, cache, capsys):
    before = _files(cache)
    assert main(["cache", "prune", "--cache-dir", str(cache)]) == 0
    gone = {f for f in before if f.startswith((prepared["stale"], prepared["old"]))}
    assert len(gone) == 4  # the stale key's three files and the old base
    assert _files(cache) == before - gone
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("removed 2 cache key(s), ") and out[-1].endswith("; kept 2")
    assert main(["cache", "prune", "--cache-dir", str(cache)]) == 0  # again: nothing left
    assert capsys.readouterr().out == f"nothing to remove in {cache} (2 cache key(s) kept)\n"


def test_a_dry_run_removes_nothing(prepared, cache, capsys):
    before = {p: p.read_bytes() for p in cache.rglob("*") if p.is_file()}
    assert main(["cache", "prune", "--all", "--dry-run", "--cache-dir", str(cache)]) == 0
    assert {p: p.read_bytes() for p in cache.rglob("*") if p.is_file()} == before
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 5 and all(line.startswith("would remove ") for line in out)
    assert out[-1].endswith("; kept 0")


@pytest.mark.parametrize(
    ("argv", "roles"),
    [
        (["--all"], ("current", "journal", "stale", "old")),
        (["--units", "3"], ("journal",)),
        (["--units", "2"], ("current", "stale")),
        (["--engine", "reduced"], ("journal",)),
        (["--engine", "pybullet", "--units", "2"], ("current", "stale")),
        (["--engine", "mujoco"], ()),
    ],
    ids=["all", "units-3", "units-2", "engine", "engine-and-units", "no-match"],
)
def test_prune_filters(prepared, cache, capsys, argv, roles):
    before = _files(cache)
    assert main(["cache", "prune", *argv, "--cache-dir", str(cache)]) == 0
    gone = {f for f in before if f.startswith(tuple(prepared[r] for r in roles) or ("-",))}
    assert _files(cache) == before - gone
    assert "urdf/text-0.json" in _files(cache)  # never pruned
    capsys.readouterr()


def test_prune_refuses_a_cache_another_process_holds(prepared, cache, capsys):
    """The lock of one chosen key is held (as an append or a compaction holds it): one
    line, exit 2, and no file of any key removed."""
    before = _files(cache)
    with FileLock(cache / f"{prepared['stale']}.lock"):
        assert main(["cache", "prune", "--all", "--cache-dir", str(cache)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        f"snake-bullet cache: error: {cache / prepared['stale']}.lock is held by another "
        "process (it is writing to that cache now); nothing removed: run cache prune again "
        "when it is done\n"
    )
    assert _files(cache) == before


def test_all_and_a_filter_together_are_refused(cache, capsys):
    assert main(["cache", "prune", "--all", "--units", "2", "--cache-dir", str(cache)]) == 2
    err = capsys.readouterr().err
    assert err == (
        "snake-bullet cache: error: --all removes everything: give it alone, "
        "or --units / --engine\n"
    )


def test_an_empty_or_missing_folder_lists_nothing(tmp_path, capsys):
    assert main(["cache", "list", "--cache-dir", str(tmp_path / "none")]) == 0
    assert capsys.readouterr().out == f"no primitive cache files in {tmp_path / 'none'}\n"
    assert not (tmp_path / "none").exists()
