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


def _lint_imports(
    cwd: Path, *flags: str, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _LINT, "--no-cache", *flags],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(cwd), **(env or {})},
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


def _contract_ids() -> dict[str, str]:
    """Each contract's name (as ``lint-imports`` prints it) to its id, from pyproject.toml."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {contract["name"]: contract["id"] for contract in config["contracts"]}


def _contract_verdicts(tree: Path) -> dict[str, str]:
    """Every contract's id to ``KEPT`` or ``BROKEN``, from one ``lint-imports`` of ``tree``
    (its report lists one contract a line when the terminal is wide enough)."""
    ids = _contract_ids()
    result = _lint_imports(tree, env={"COLUMNS": "1000"})
    verdicts = {}
    for line in result.stdout.splitlines():
        name, _, verdict = line.rpartition(" ")
        if name in ids and verdict in ("KEPT", "BROKEN"):
            verdicts[ids[name]] = verdict
    assert set(verdicts) == set(ids.values()), result.stdout + result.stderr
    return verdicts


@needs_linter
@pytest.mark.parametrize(
    ("module", "imported", "contract"),
    [
        # The physics layer imports the learner (a module that imports nothing back).
        ("snake_bullet/poses.py", "training.learner.hypot", "physics-below-training"),
        # The learner imports a study; a report imports the run layer above it.  (The study
        # is the lowest of study-layers: every study imports the learner, so a planted
        # import of a higher one would also close a chain up study-layers.)
        ("training/learner/encoding.py", "training.study.axes", "training-layers"),
        ("training/report/plots.py", "training.run", "training-layers"),
        # Inside the studies: the Markov counts import the sweep above them; transfer
        # imports its sibling, the Markov counts.
        ("training/study/markov/spaces.py", "training.study.sweep.budget", "study-layers"),
        ("training/study/transfer/rollout.py", "training.study.markov.spaces", "study-layers"),
        # The robot imports the physics above it.
        ("snake_bullet/robot/unit.py", "snake_bullet.sim.config", "snake-bullet-layers"),
        # An engine's module imported around the seam (sim.engines).
        ("snake_bullet/cache/cost.py", "snake_bullet.sim.bullet_world", "pybullet-engine"),
        ("snake_bullet/rollout.py", "snake_bullet.sim.friction", "pybullet-engine"),
        ("snake_bullet/cache/store.py", "snake_bullet.sim.client", "pybullet-client"),
        ("snake_bullet/backends.py", "snake_bullet.sim.mujoco_world", "mujoco-engine"),
        ("snake_bullet/cache/memo.py", "snake_bullet.sim.reduced", "reduced-engine"),
        # An engine's library imported around the seam.
        ("snake_bullet/rollout.py", "pybullet", "pybullet-engine"),
        ("training/learner/encoding.py", "pybullet", "pybullet-engine"),
        ("snake_bullet/render/cameras.py", "pybullet_utils", "pybullet-engine"),
        ("training/learner/policy.py", "mujoco", "mujoco-engine"),
        ("snake_bullet/sim/reduced.py", "mujoco", "mujoco-engine"),
        # numba outside the compiled kernels (the engines' and the learner's).
        ("snake_bullet/cache/memo.py", "numba", "numba-kernels"),
        ("training/learner/policy.py", "numba", "numba-kernels"),
    ],
)
def test_layer_contracts_catch_a_violation(
    tmp_path: Path, module: str, imported: str, contract: str
):
    """Each planted import breaks exactly the contract that names its rule, and no other."""
    tree = _copy_packages(tmp_path)
    path = tree / module
    assert set(_contract_verdicts(tree).values()) == {"KEPT"}
    path.write_text(path.read_text() + f"import {imported}  # noqa\n")
    verdicts = _contract_verdicts(tree)
    assert {id_ for id_, verdict in verdicts.items() if verdict == "BROKEN"} == {contract}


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
