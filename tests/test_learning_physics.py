"""The learner on the real physics: a short seeded run on a small task learns.

The fake-backend tests (tests/test_trainer.py) pin the algorithm down exactly; this
one checks that the whole chain (generated URDF, PyBullet, coulomb friction, cached
primitives, propagation, encoder, Q-learning) learns the task, not just runs.
"""

from __future__ import annotations

import pytest

from training.learner.config import load_config
from training.learner.task import SUCCESS
from training.learner.trainer import Trainer
from training.run import prefill_cache


@pytest.mark.slow
def test_success_rate_rises_on_real_physics(tmp_path) -> None:
    config = load_config(
        **{
            "robot.units": 7,
            "encoding.past": 6,
            "task.goal": [-1.0, 0.4],
            "task.max_steps": 200,
            "learning.trials": 750,
            "learning.seed": 0,
        }
    )
    with Trainer(config, cache_dir=str(tmp_path)) as trainer:
        prefill_cache(trainer, jobs=2)
        trainer.learn()
        greedy = trainer.greedy_rollout()
    outcomes = trainer.history.outcome
    early = outcomes[:250].count(SUCCESS) / 250
    late = outcomes[-250:].count(SUCCESS) / 250
    # Measured with this seed: 3% of the first 250 trials succeed, 100% of the last 250.
    assert early < 0.2
    assert late > 0.9
    assert greedy["outcome"] == "success"
