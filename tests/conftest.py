"""Shared fixtures: the default unit, broken copies of its URDF, an isolated cache, and a
display for PyBullet's GUI window."""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from snake_bullet.robot.unit import UnitSpec, default_unit_path

# The benchmark scripts import their shared shell as ``_cli`` (benchmarks/_cli.py), as they
# do when run as ``python benchmarks/NAME.py``; tests load the scripts by path.
sys.path.append(str(Path(__file__).resolve().parents[1] / "benchmarks"))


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


def _start_xvfb() -> tuple[subprocess.Popen[bytes], str]:
    """An Xvfb server on a free display number (``-displayfd``: Xvfb picks it and
    writes it once it accepts connections)."""
    read, write = os.pipe()
    try:
        server = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
            pass_fds=(write,),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(write)
        number = b""
        while not number.endswith(b"\n") and select.select([read], [], [], 20.0)[0]:
            chunk = os.read(read, 16)
            if not chunk:
                break
            number += chunk
    finally:
        os.close(read)
    if not number.strip().isdigit():
        server.kill()
        server.wait()
        raise RuntimeError("Xvfb did not report a display number within 20 s")
    return server, f":{number.strip().decode()}"


@pytest.fixture(scope="session")
def gui_display() -> Iterator[str]:
    """A display PyBullet's GUI can open a window on: ``$DISPLAY`` when it works (as
    under ``xvfb-run -a``), else an Xvfb server this session starts; skipped, with the
    reason, where neither exists."""
    from snake_bullet.render.viewer import display_problem

    problem = display_problem()
    if problem is None:
        yield os.environ["DISPLAY"]
        return
    if shutil.which("Xvfb") is None:
        pytest.skip(
            f"no display server for the GUI: {problem}, and no Xvfb binary (apt-get install xvfb)"
        )
    server, display = _start_xvfb()
    previous = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = display
    try:
        problem = display_problem()
        if problem is not None:
            pytest.skip(f"the Xvfb server this session started is not usable: {problem}")
        yield display
    finally:
        if previous is None:
            os.environ.pop("DISPLAY", None)
        else:
            os.environ["DISPLAY"] = previous
        server.terminate()
        server.wait(timeout=10)
