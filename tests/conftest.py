"""Shared fixtures: the default unit, and broken copies of its URDF for error tests."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from snake_bullet.unit import UnitSpec, default_unit_path


@pytest.fixture(scope="session")
def unit_spec() -> UnitSpec:
    """The unit read from ``urdf/unit.urdf`` (the generator's default input)."""
    return UnitSpec.from_urdf()


@pytest.fixture
def unit_variant(tmp_path: Path) -> Callable[[Callable[[str], str]], Path]:
    """Write ``edit(text of urdf/unit.urdf)`` to a temporary file and return its path."""
    original = default_unit_path().read_text(encoding="utf-8")

    def write(edit: Callable[[str], str]) -> Path:
        path = tmp_path / "unit_variant.urdf"
        path.write_text(edit(original), encoding="utf-8")
        return path

    return write
