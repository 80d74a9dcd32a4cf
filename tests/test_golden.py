"""PyBullet results stay bit-identical across refactors: a golden history.

``tests/golden/history_body_goal_N5_seed3_400.csv`` was written by the code before the
package layout and the engine seam (commit c4b4e11) with

    snake-bullet train --config training/configs/body_goal.toml --units 5 --trials 400 \\
        --seed 3 --out DIR --cache-dir CACHE

on the default engine (PyBullet).  Every trial's outcome and length depend on the head's
pose after each primitive (the direction penalty), so any change to what PyBullet
simulates, or to the learner, changes the file.  The paper run's full history
(N = 9, 20,000 trials) was compared the same way by hand: identical (docs/cache.md).
"""

from __future__ import annotations

from pathlib import Path

from training.cli import main

GOLDEN = Path(__file__).resolve().parent / "golden" / "history_body_goal_N5_seed3_400.csv"
CONFIG = Path(__file__).resolve().parents[1] / "training" / "configs" / "body_goal.toml"


def test_the_pybullet_history_is_bit_identical_to_the_golden_file(tmp_path):
    """Mutation caught: ``coulomb_time_constant`` 1/120 -> 1/121 (or any physics change)."""
    out = tmp_path / "run"
    argv = ["train", "--config", str(CONFIG), "--units", "5", "--trials", "400", "--seed", "3"]
    assert main([*argv, "--out", str(out), "--cache-dir", str(tmp_path / "cache")]) == 0
    assert (out / "history.csv").read_bytes() == GOLDEN.read_bytes()
