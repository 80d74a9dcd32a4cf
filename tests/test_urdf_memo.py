"""The yourdfpy memo: same results as computing them, keyed by everything they depend on."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from snake_bullet.robot import generator, unit, urdf_memo
from snake_bullet.robot.generator import urdf_text
from snake_bullet.robot.unit import UnitSpec, default_unit_path

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("SNAKE_BULLET_CACHE", str(folder))
    return folder


def _entries(cache: Path) -> list[Path]:
    return sorted((cache / "urdf").glob("*.json"))


def test_unit_from_memo_equals_the_parse(cache: Path) -> None:
    parsed = UnitSpec._parse(default_unit_path())
    first = UnitSpec.from_urdf()
    assert [p.name.split("-")[0] for p in _entries(cache)] == ["unit"]
    again = UnitSpec.from_urdf()
    assert first == again == parsed
    assert isinstance(again.rgba, tuple)


@pytest.mark.parametrize("units", [1, 9, 15])
def test_snake_from_memo_is_byte_identical(cache: Path, units: int) -> None:
    spec = UnitSpec()
    fresh = generator._generate(spec, units)
    assert urdf_text(spec, units) == fresh  # computed and stored
    assert len(_entries(cache)) == 1
    assert urdf_text(spec, units) == fresh  # read back


def test_other_content_gets_another_entry(cache: Path, tmp_path: Path) -> None:
    heavier = tmp_path / "unit.urdf"
    heavier.write_text(default_unit_path().read_text().replace('value="0.5"', 'value="0.7"'))
    assert UnitSpec.from_urdf().mass == 0.5
    assert UnitSpec.from_urdf(heavier).mass == 0.7
    assert len(_entries(cache)) == 2
    assert urdf_text(UnitSpec(mass=0.7), 3) != urdf_text(UnitSpec(), 3)


def test_the_key_covers_the_code(tmp_path: Path, cache: Path) -> None:
    edited = tmp_path / "generator.py"
    edited.write_text(Path(generator.__file__).read_text() + "\n# edited\n")
    inputs = b"same inputs"
    assert urdf_memo.memo_path("snake", Path(generator.__file__), inputs) != urdf_memo.memo_path(
        "snake", edited, inputs
    )
    assert urdf_memo.memo_path("unit", Path(unit.__file__), inputs) != urdf_memo.memo_path(
        "snake", Path(unit.__file__), inputs
    )


def test_a_damaged_entry_is_recomputed(cache: Path) -> None:
    expected = UnitSpec.from_urdf()
    (entry,) = _entries(cache)
    raw = bytearray(entry.read_bytes())
    raw[-3] ^= 0x01
    entry.write_bytes(bytes(raw))
    assert UnitSpec.from_urdf() == expected
    assert UnitSpec.from_urdf() == expected
    assert entry.read_bytes() != bytes(raw)  # rewritten whole


def test_an_unwritable_cache_only_costs_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("SNAKE_BULLET_CACHE", str(blocker))
    assert UnitSpec.from_urdf() == UnitSpec._parse(default_unit_path())
    assert urdf_text(UnitSpec(), 2) == generator._generate(UnitSpec(), 2)


def test_a_bad_file_is_never_remembered(cache: Path, tmp_path: Path) -> None:
    broken = tmp_path / "unit.urdf"
    broken.write_text("<robot name='x'></robot>")
    for _ in range(2):
        with pytest.raises(unit.URDFError, match="expected exactly 1 joint"):
            UnitSpec.from_urdf(broken)
    assert _entries(cache) == []


def test_a_warm_process_never_imports_yourdfpy(cache: Path) -> None:
    script = (
        "import sys\n"
        "from snake_bullet.robot.unit import UnitSpec\n"
        "from snake_bullet.robot.generator import urdf_text\n"
        "spec = UnitSpec.from_urdf()\n"
        "print(len(urdf_text(spec, 9)), 'yourdfpy' in sys.modules)\n"
    )
    env = {**os.environ, "SNAKE_BULLET_CACHE": str(cache), "PYTHONPATH": str(ROOT)}

    def run() -> list[str]:
        done = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
        )
        return done.stdout.split()

    cold, warm = run(), run()
    assert cold[1] == "True" and warm[1] == "False"
    assert cold[0] == warm[0]


def test_a_unit_without_one_joint_is_refused_before_yourdfpy(tmp_path: Path) -> None:
    broken = tmp_path / "unit.urdf"
    broken.write_text("<robot name='x'><link name='a'/></robot>")
    script = (
        "import sys\n"
        "from snake_bullet.robot.unit import UnitSpec\n"
        "from snake_bullet.errors import URDFError\n"
        f"try:\n    UnitSpec.from_urdf({str(broken)!r})\n"
        "except URDFError as exc:\n    print(exc)\n"
        "print('yourdfpy' in sys.modules)\n"
    )
    env = {**os.environ, "SNAKE_BULLET_CACHE": str(tmp_path / "c"), "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    message, imported = done.stdout.strip().splitlines()
    assert message.endswith("expected exactly 1 joint, got 0") and imported == "False"
