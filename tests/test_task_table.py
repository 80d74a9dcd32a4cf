"""The task table (training/learner/task.py): ``register_task`` adds a task once, and
``make_task`` builds the one a config names or refuses in one exact line.  Written for the
survivors of ``benchmarks/mutants.sh`` on the module (docs/reliability.md#mutation-testing).
The table is replaced for each test, so tasks others register do not change the lines."""

from __future__ import annotations

import pytest
from fakes import learner_config

from snake_bullet.errors import ConfigError
from training.learner import task as task_module
from training.learner.task import ReachTask, make_task, register_task


def test_a_registered_task_is_built_and_a_second_registration_refused(monkeypatch):
    """Mutations killed: ``name in TASKS`` as ``not in``, the refusal's line as None, and the
    factory stored as None."""
    monkeypatch.setattr(task_module, "TASKS", {})
    built = []

    def factory(config):
        built.append(config)
        return ReachTask(config.task)

    register_task("reach", factory)
    assert list(task_module.TASKS.items()) == [("reach", factory)]
    config = learner_config()
    task = make_task(config)
    assert isinstance(task, ReachTask) and built == [config]
    with pytest.raises(ConfigError) as info:
        register_task("reach", factory)
    assert str(info.value) == "task 'reach' is already registered"


def test_a_task_missing_from_the_table_is_one_line_listing_the_known(monkeypatch):
    """The config names ``reach``, which the (replaced) table lacks.  Mutation killed: the
    refusal's line as None."""
    config = learner_config()
    monkeypatch.setattr(task_module, "TASKS", {"walk": None, "swim": None})
    with pytest.raises(ConfigError) as info:
        make_task(config)
    assert str(info.value) == "task.name: expected one of walk, swim, got 'reach'"
