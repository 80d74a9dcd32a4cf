"""The package as users get it: one-way layers, and a wheel that works outside the repo.

The layer contract lives in pyproject.toml (``[tool.importlinter]``) and is checked here
by running ``lint-imports`` itself, so CI enforces it with the suite.  The wheel test
builds the project, installs it into a fresh virtual environment and runs the CLI from
a folder that is not the repository: an editable install hides missing package data
(the unit URDF once shipped only from ``urdf/``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


#: ``lint-imports`` through this interpreter (the console script may be another Python's).
_LINT = (
    "import sys; from importlinter.cli import lint_imports_command; "
    "sys.exit(lint_imports_command())"
)


def _lint_imports(cwd: Path, *flags: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    return subprocess.run(
        [sys.executable, "-c", _LINT, "--no-cache", *flags],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _lint_imports_available() -> bool:
    try:
        import importlinter  # noqa: F401
    except ImportError:
        return False
    return True


needs_linter = pytest.mark.skipif(
    not _lint_imports_available(), reason="import-linter is in the test extra"
)


def _copy_packages(tmp_path: Path) -> Path:
    for name in ("snake_bullet", "training"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


@needs_linter
def test_layer_contracts_are_kept():
    result = _lint_imports(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


@needs_linter
@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        # The physics layer imports the learner.
        (
            "snake_bullet/poses.py",
            "import training.learner.config  # noqa\n",
            "physics-below-training",
        ),
        # A learner module talks to pybullet itself.
        ("training/learner/encoding.py", "import pybullet  # noqa\n", "training-no-pybullet"),
        # The learner imports a study; a report imports the run layer above it.
        (
            "training/learner/encoding.py",
            "import training.study.spaces  # noqa\n",
            "training-layers",
        ),
        ("training/report/plots.py", "import training.run  # noqa\n", "training-layers"),
        # The robot imports the physics above it.
        (
            "snake_bullet/robot/unit.py",
            "import snake_bullet.sim.config  # noqa\n",
            "snake-bullet-layers",
        ),
        # The cache builds a PyBullet world itself instead of asking the seam.
        (
            "snake_bullet/cache/cost.py",
            "import snake_bullet.sim.bullet_world  # noqa\n",
            "engine-seam",
        ),
        # The cache imports an engine's library.
        ("snake_bullet/cache/cost.py", "import pybullet  # noqa\n", "engines-in-sim"),
    ],
)
def test_layer_contracts_catch_a_violation(tmp_path: Path, module: str, line: str, contract: str):
    """Each planted import breaks the contract that names its rule."""
    tree = _copy_packages(tmp_path)
    path = tree / module
    assert _lint_imports(tree, "--contract", contract).returncode == 0
    path.write_text(path.read_text() + line)
    result = _lint_imports(tree, "--contract", contract)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "1 broken" in result.stdout


def test_package_list_names_every_package_folder():
    """pyproject.toml lists packages by hand (so urdf/ can ship as snake_bullet.data);
    a new subpackage missing from the list would be left out of wheels."""
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    on_disk = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("snake_bullet", "training")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert listed == on_disk | {"snake_bullet.data"}


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_repository(tmp_path: Path):
    pytest.importorskip("build")
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", str(dist)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = dist.glob("snake_bullet-*.whl")
    # Nothing of this checkout on the path: PYTHONPATH or the cwd would shadow the wheel.
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")} | {
        "SNAKE_BULLET_CACHE": str(tmp_path / "cache"),
        "MPLBACKEND": "Agg",
    }
    work = tmp_path / "elsewhere"
    work.mkdir()
    venv = tmp_path / "venv"
    python = str(venv / "bin" / "python")

    def run(*argv: str) -> str:
        result = subprocess.run(
            argv, cwd=work, env=env, capture_output=True, text=True, timeout=300
        )
        assert result.returncode == 0, (argv, result.stdout, result.stderr)
        return result.stdout

    run(sys.executable, "-m", "venv", str(venv))
    run(python, "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel))
    # The dependencies come from this interpreter's site-packages, added as a plain path:
    # its .pth files (among them the checkout's editable-install finder) are not run, so
    # the package itself can only come from the wheel.
    purelib = run(python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])")
    host = [p for p in sys.path if p.endswith("site-packages")]
    (Path(purelib.strip()) / "host-dependencies.pth").write_text("\n".join(host) + "\n")

    where = run(python, "-c", "import snake_bullet, training; print(snake_bullet.__file__)")
    assert where.startswith(str(venv)), where

    cli = str(venv / "bin" / "snake-bullet")
    assert run(cli, "generate", "--units", "3").startswith("<?xml")
    run(cli, "train", "--units", "3", "--past", "2", "--trials", "40", "--out", "run")
    assert (work / "run" / "summary.json").is_file()
    run(cli, "evaluate", "--run", "run")
    assert "head" in run(cli, "rollout", "--units", "3", "--actions=++--", "--json")
