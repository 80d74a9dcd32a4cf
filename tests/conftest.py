"""Shared fixtures: the default unit, broken copies of its URDF, and an isolated cache."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from snake_bullet.robot.unit import UnitSpec, default_unit_path


@pytest.fixture(scope="session", autouse=True)
def _isolated_primitive_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """No test may read or write the user's primitive cache (~/.cache/snake-bullet):
    anything that falls back to the default location gets a session temp dir instead."""
    previous = os.environ.get("SNAKE_BULLET_CACHE")
    os.environ["SNAKE_BULLET_CACHE"] = str(tmp_path_factory.mktemp("default-cache"))
    yield
    if previous is None:
        os.environ.pop("SNAKE_BULLET_CACHE", None)
    else:
        os.environ["SNAKE_BULLET_CACHE"] = previous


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
