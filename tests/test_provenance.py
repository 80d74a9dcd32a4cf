"""Every output with numbers says what made them, and refusals speak CLI.

``rollout --json``, a run's ``summary.json`` and a sweep's cell records carry the engine,
its library versions and the physics (``snake_bullet.sim.provenance``).  A refusal a CLI
user can reach names a CLI option, never a Python class to use instead.

Mutations tried: dropping ``**provenance(...)`` from the rollout payload, from the run
summary or from the cell record fails the matching test; putting "use BulletWorld" back into
the reduced engine's friction refusal fails the CLI refusal test and the source scan.
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import engine_version
from training.cli import main
from training.learner.config import load_config
from training.study.sweep.cells import plan_cells
from training.study.sweep.driver import Sweep

ROOT = Path(__file__).resolve().parents[1]


def _expected(physics: PhysicsConfig) -> dict[str, object]:
    return {
        "engine": physics.engine,
        "engine_version": engine_version(physics),
        "physics": physics.as_dict(),
    }


@pytest.mark.parametrize(
    ("extra", "physics", "backend"),
    [
        ([], PhysicsConfig(), "cached"),
        (
            ["--engine", "reduced", "--hz", "480"],
            PhysicsConfig(engine="reduced", hz=480.0),
            "cached",
        ),
        (["--friction", "native"], PhysicsConfig(friction="native"), "continuous"),
    ],
    ids=["pybullet", "reduced-480hz", "native-continuous"],
)
def test_rollout_json_says_what_made_it(tmp_path, capsys, extra, physics, backend):
    argv = ["rollout", "--units", "2", "--actions", "+-", "--json", "--cache-dir", str(tmp_path)]
    assert main([*argv, *extra]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {k: payload[k] for k in ("engine", "engine_version", "physics")} == _expected(physics)
    assert payload["backend"] == backend
    assert payload["engine_version"].startswith(
        {"pybullet": "pybullet ", "reduced": "numba "}[physics.engine]
    )


def test_summary_json_says_what_made_it(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--units", "2", "--past", "1", "--trials", "6", "--engine", "reduced"]
    assert main([*argv, "--out", str(out), "--cache-dir", str(tmp_path / "cache")]) == 0
    summary = json.loads((out / "summary.json").read_text())
    physics = load_config(out / "config.toml").physics
    assert physics.engine == "reduced"
    assert {k: summary[k] for k in ("engine", "engine_version", "physics")} == _expected(physics)
    capsys.readouterr()


def test_a_sweep_cell_record_says_what_made_it(tmp_path):
    config = load_config().replace(**{"physics.engine": "reduced"})
    cells = plan_cells([2], [0], [0], 8)
    out = tmp_path / "sweep"
    Sweep(out, config, cells, cache_dir=str(tmp_path / "cache"), jobs=1, progress=False).run()
    record = json.loads((out / "cells" / f"{cells[0].name}.json").read_text())
    assert {k: record[k] for k in ("engine", "engine_version", "physics")} == _expected(
        config.physics
    )


# -- refusals name CLI options ----------------------------------------------------------
def test_the_reduced_engines_native_friction_refusal_names_the_cli_option(capsys):
    argv = ["rollout", "--units", "2", "--actions", "+", "--engine", "reduced"]
    assert main([*argv, "--friction", "native"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    # Refused by the reduced engine's capability record, when the physics is made.
    assert captured.err == (
        "snake-bullet rollout: error: friction: engine 'reduced' models 'coulomb' only, "
        "got 'native'; use --engine pybullet\n"
    )


def _package_classes() -> set[str]:
    names: set[str] = set()
    for path in [*(ROOT / "snake_bullet").rglob("*.py"), *(ROOT / "training").rglob("*.py")]:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names |= {n.name for n in ast.walk(tree) if isinstance(n, ast.ClassDef)}
    return {n for n in names if not n.startswith("_")}


def _texts(node: ast.AST) -> list[str]:
    return [
        c.value for c in ast.walk(node) if isinstance(c, ast.Constant) and isinstance(c.value, str)
    ]


def test_refusals_and_help_texts_never_tell_a_user_to_use_a_python_class():
    """Scan the string literals of every ``raise`` and every ``help=`` in the engines and
    the CLI for "use <a class of this package>"."""
    classes = _package_classes()
    assert {"BulletWorld", "ReducedWorld", "PrimitiveCache", "TrainConfig"} <= classes
    pattern = re.compile(r"\buse (?:the )?(" + "|".join(sorted(classes)) + r")\b")
    files = [
        *(ROOT / "snake_bullet" / "sim").glob("*.py"),
        *(ROOT / "training" / "cli").glob("*.py"),
    ]
    found = []
    for path in files:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            texts: list[str] = []
            if isinstance(node, ast.Raise) and node.exc is not None:
                texts = _texts(node.exc)
            elif isinstance(node, ast.keyword) and node.arg in ("help", "description"):
                texts = _texts(node.value)
            found += [f"{path.name}: {t}" for t in texts if pattern.search(t)]
    assert found == []
