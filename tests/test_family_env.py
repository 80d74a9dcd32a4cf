"""``SnakeBullet/Forward-v0`` and ``SnakeBullet/Waypoints-v0``: registration, Gymnasium's
checker headless with each task's defaults, and agreement with the trainer's stepper.
N = 3 on the cached backend (a per-module cache) keeps each under a few seconds."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import snake_bullet  # noqa: F401  (registers the envs)
from snake_bullet.envs import TASK_ENVS
from snake_bullet.errors import ConfigError
from training.envs.family import ForwardEnv, WaypointsEnv
from training.envs.reach import ReachEnv
from training.learner.config import CONFIG_DIR, TrainConfig, load_config

IDS = {"forward": "SnakeBullet/Forward-v0", "waypoints": "SnakeBullet/Waypoints-v0"}


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("primitives"))


def test_each_task_is_registered_with_its_config_cap():
    """Aimed at: Forward-v0 registered with Reach's 400-step cap."""
    assert {e[0]: e[2] for e in TASK_ENVS} == {
        IDS["forward"]: 100,
        IDS["waypoints"]: 400,
        "SnakeBullet/Pegs-v0": 400,
    }
    for name, env_id in IDS.items():
        cls = {"forward": ForwardEnv, "waypoints": WaypointsEnv}[name]
        assert gymnasium.spec(env_id).max_episode_steps == cls.default_config().task.max_steps


@pytest.mark.parametrize("name", sorted(IDS))
def test_check_env_headless_with_the_defaults(cache_dir, name, monkeypatch):
    """Gymnasium's full checker on each task's defaults (N = 3) with no display: the
    instance lists ``rgb_array`` alone.  Smoke test (seconds)."""
    monkeypatch.delenv("DISPLAY", raising=False)
    env = gymnasium.make(IDS[name], units=3, cache_dir=cache_dir)
    try:
        assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
        check_env(env.unwrapped)
    finally:
        env.close()


def test_a_config_of_another_task_is_refused():
    with pytest.raises(ConfigError, match=r"config\.task\.name: expected 'forward'"):
        ForwardEnv(config=TrainConfig())


def test_random_waypoints_follow_the_reset_seed(cache_dir):
    """Aimed at: the episode keeping the constructor's generator (every seed would
    give the first sequence)."""
    config = load_config(CONFIG_DIR / "waypoints_random.toml", **{"robot.units": 3})
    env = WaypointsEnv(config=config, cache_dir=cache_dir)
    try:
        seqs = []
        for seed in (1, 1, 2):
            env.reset(seed=seed)
            seqs.append(env.task.task.targets)
        assert seqs[0] == seqs[1] != seqs[2]
    finally:
        env.close()


def test_forward_env_rewards_are_the_task_s(cache_dir):
    """The env's rewards are ForwardTask's head progress, and ``minimal`` info still
    reports a nonzero reward's term (forward rewards do not end the episode)."""
    env = ForwardEnv(units=3, cache_dir=cache_dir, info="minimal")
    try:
        env.reset(seed=0)
        for action in (1, 1, 0, 0, 1, 1):
            _, reward, terminated, _, info = env.step(action)
            assert not terminated
            if reward != 0.0:
                assert info["reward_forward"] == reward
        assert np.isfinite(reward)
        assert isinstance(env, ReachEnv) and env.task_name == "forward"
    finally:
        env.close()


def test_train_task_runs_each_task_from_its_config(tmp_path, cache_dir):
    """``train --task forward`` loads training/configs/forward.toml (its 100-step cap);
    an unknown name is one line listing the known, exit 2.  Smoke test (seconds)."""
    import json

    from training.cli import main

    out = tmp_path / "run"
    argv = ["train", "--task", "forward", "--units", "3", "--trials", "20", "--out", str(out)]
    assert main([*argv, "--cache-dir", cache_dir]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["greedy"]["steps"] <= 100
    assert 'name = "forward"' in (out / "config.toml").read_text()
    with pytest.raises(SystemExit) as refused:
        main(["train", "--task", "nope"])
    assert refused.value.code == 2


def test_train_task_refuses_a_config_of_another_task(capsys):
    from training.cli import main

    assert main(["train", "--task", "forward", "--config", "training/configs/paper.toml"]) == 2
    assert "task.name is 'reach'" in capsys.readouterr().err
