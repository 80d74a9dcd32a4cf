"""One home for learners: every learner behind one interface, built by name, saved and
loaded back, and ``train --learner NAME``; plus the Task seam's refusals."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.sim.scene import FLAT, Peg, Scene
from training.cli import main
from training.learner.assembly import assemble
from training.learner.config import TrainConfig, load_config
from training.learner.task import TASKS, ReachTask, register_task
from training.learners.base import LEARNERS, load_learner, make_learner

TINY = {
    "robot.units": 2,
    "task.goal": (-1.0, 1.0),
    "task.max_steps": 20,
    "encoding.past": 1,
    "learning.trials": 12,
}
#: The learners the package runs without an optional extra (PPO needs stable-baselines3).
BUILTIN = ("paper", "random", "gait", "whole-body")


def _config(**extra: object) -> TrainConfig:
    return load_config(**{**TINY, **extra})


@pytest.mark.parametrize("name", BUILTIN)
def test_every_learner_fits_rolls_out_saves_and_loads(name, tmp_path):
    """Save then load gives a learner that acts as the saved one did."""
    config = _config()
    cache = str(tmp_path / "cache")
    with make_learner(name, config, cache) as learner:
        assert learner.name == name
        learner.fit()
        trials = 0 if name == "gait" else config.learning.trials
        assert len(learner.history) == trials
        greedy = learner.greedy_rollout()
        assert greedy["outcome"] in ("success", "penalty_direction", "penalty_joint", "timeout")
        assert 1 <= greedy["steps"] <= config.task.max_steps
        learner.save(tmp_path)
        table = None if learner.qtable is None else learner.qtable.to_arrays()
        acts = [learner.act(s) for s in (0, 1, 2)] if name != "random" else None
    with load_learner(name, tmp_path, config, cache) as again:
        if table is not None:
            assert again.qtable is not None
            for key, value in again.qtable.to_arrays().items():
                assert np.array_equal(value, table[key])
        if acts is not None and name != "gait":
            assert [again.act(s) for s in (0, 1, 2)] == acts


def test_the_random_learner_resumes_its_stream_after_load(tmp_path):
    config = _config()
    with make_learner("random", config, str(tmp_path / "c")) as learner:
        learner.fit(3)
        learner.save(tmp_path)
        expected = [learner.act(None) for _ in range(20)]
    with load_learner("random", tmp_path, config, str(tmp_path / "c")) as again:
        assert [again.act(None) for _ in range(20)] == expected


def test_the_paper_learner_is_the_trainer(tmp_path):
    """Same seed, same history as the trainer behind ``train`` (one implementation)."""
    from training.learner.trainer import Trainer

    config = _config()
    with make_learner("paper", config, str(tmp_path)) as learner:
        learner.fit()
        via_learner = list(learner.history.outcome), list(learner.history.steps)
    with Trainer(config, cache_dir=str(tmp_path)) as trainer:
        trainer.learn()
        assert (list(trainer.history.outcome), list(trainer.history.steps)) == via_learner


def test_train_learner_writes_a_whole_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--units", "2", "--past", "1", "--trials", "7", "--learner", "random"]
    assert main([*argv, "--out", str(out), "--cache-dir", str(tmp_path / "c")]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["config.toml", "history.csv", "learner.json", "random.json", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["learner"] == "random" and summary["trials"] == 7
    assert json.loads((out / "learner.json").read_text()) == {"learner": "random"}
    assert "random: 7 trials" in capsys.readouterr().out
    # The same directory again is refused, as for the paper's runs, and nothing changes.
    before = (out / "summary.json").read_bytes()
    assert main([*argv, "--out", str(out), "--cache-dir", str(tmp_path / "c")]) == 2
    assert (out / "summary.json").read_bytes() == before


def test_resume_belongs_to_the_paper_learner(tmp_path, capsys):
    argv = ["train", "--units", "2", "--trials", "3", "--learner", "gait", "--resume"]
    assert main([*argv, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--resume continues the paper learner" in err
    assert not (tmp_path / "run").exists()


def test_an_unknown_learner_is_a_usage_error_listing_the_known(capsys):
    with pytest.raises(SystemExit) as info:
        main(["train", "--learner", "dqn"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and all(name in err for name in LEARNERS)


@pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is not None, reason="the ppo extra is here"
)
def test_ppo_without_its_extra_is_one_line_naming_it(tmp_path, capsys):
    argv = ["train", "--units", "2", "--learner", "ppo", "--out", str(tmp_path / "run")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "snake-bullet[ppo]" in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()
    with pytest.raises(ConfigError, match=r"learner 'ppo' needs stable_baselines3"):
        make_learner("ppo", _config())


# -- the Task seam --------------------------------------------------------------------------
class _PegTask(ReachTask):
    """The paper's rules among pegs: not pure (its steps need the simulated scene)."""

    name = "reach-among-pegs"
    pure = False
    scene = Scene((Peg(-2.0, 2.0, 0.1),))


@pytest.fixture
def peg_task():
    register_task(_PegTask.name, lambda config: _PegTask(config.task))
    yield _PegTask.name
    TASKS.pop(_PegTask.name)


def test_a_task_that_is_not_pure_is_refused_on_the_cached_backend(peg_task, tmp_path):
    """Before any work: no cache file is made.  Mutation: dropping the purity check in
    ``backend_for`` lets the cached backend build, and the refusal comes from the
    backend's flat-scene check instead (another message)."""
    config = _config(**{"task.name": peg_task})
    with pytest.raises(ConfigError, match=r"^task 'reach-among-pegs' is not pure .* --backend "):
        assemble(config, cache_dir=str(tmp_path / "cache"))
    assert not (tmp_path / "cache").exists()


def test_a_scene_reaches_the_engine_through_the_seam(peg_task):
    """On the continuous backend the task's pegs go to the engine, which refuses them by
    its capability record when it has no obstacles (the reduced engine)."""
    config = _config(
        **{"task.name": peg_task, "backend": "continuous", "physics.engine": "reduced"}
    )
    with pytest.raises(ConfigError, match=r"engine 'reduced' has no contacts beyond"):
        assemble(config)


def test_an_unknown_task_is_refused_listing_the_known():
    known = "reach, waypoints, forward, pegs"
    with pytest.raises(ConfigError, match=rf"^task.name: expected one of {known}, got 'swim'"):
        _config(**{"task.name": "swim"})


def test_the_paper_task_is_pure_and_flat():
    task = ReachTask(TrainConfig().task)
    assert task.pure and task.scene == FLAT and task.max_steps == 400
    assert task.reset() == TrainConfig().task.start_pose
