"""A head that lands exactly on the goal radius has reached the goal, in the compiled kernel
(training/learner/kernel.py, ``dist <= goal_r``) and in the readable loop
(training/learner/assembly.py ``Episode`` judged by training/learner/task.py ``judge``).

The displacements and goals are dyadic (sums of powers of two), so every pose update is
exact and the distance after the second step is the radius bit for bit; the test checks
that equality with both the kernel's port of ``math.hypot`` and ``math.hypot`` itself.
"""

from __future__ import annotations

import math

import pytest
from fakes import assert_same_run, constant_backend, learner_config

from training.learner.hypot import hypot_port
from training.learner.task import SUCCESS
from training.learner.trainer import Trainer

STEP = 0.25  # metres forward per step, whatever the action (a pure fake backend)

#: (goal, radius): after two steps the head is at (0.5, 0); the goal offset is then
#: (0.5, 0) or the 3-4-5 triangle (0.375, 0.5), at distance exactly the radius.
CASES = [((1.0, 0.0), 0.5), ((0.875, 0.5), 0.625)]


@pytest.mark.parametrize(("goal", "radius"), CASES)
def test_a_head_exactly_on_the_goal_radius_has_reached_it(goal, radius):
    """Every trial ends in success at step 2, the step that lands on the radius.

    Mutations caught: the kernel's exact comparison ``dist <= goal_r`` as ``<``
    (:func:`training.learner.kernel._distance_region`; the compiled trials end a step later
    or on a penalty) and ``distance <= task.goal_radius`` as ``<`` in ``task.judge`` (the
    readable trials do).
    """
    x2 = STEP + STEP
    offsets = (goal[0] - x2, goal[1] - 0.0)
    assert hypot_port(*offsets) == math.hypot(*offsets) == radius  # exactly on the radius
    assert math.hypot(goal[0] - STEP, goal[1]) > radius  # not yet after the first step
    config = learner_config(
        **{"task.start": (0.0, 0.0, 0.0), "task.goal": goal, "task.goal_radius": radius}
    )
    runs = []
    for pure in (True, False):  # the compiled loop, then the readable Episode loop
        trainer = Trainer(config, backend=constant_backend((STEP, 0.0, 0.0), pure=pure))
        trainer.run_trials(5)
        assert (trainer._loop is not None) is pure
        runs.append(trainer)
    for trainer in runs:
        assert trainer.history.outcome == [SUCCESS] * 5
        assert trainer.history.steps == [2] * 5
    assert_same_run(*runs)
