"""PPO (Stable-Baselines3) on ``SnakeBullet/Reach-v0``: a smoke test, and the study
script's pieces that need no torch.

The SB3 tests skip with the reason where the ``ppo`` extra is not installed; the study
itself is ``benchmarks/ppo_baseline.py`` (docs/results.md#ppo-stable-baselines3), not a
test.  The env runs at N = 3 on the reduced engine, so its primitives cost microseconds.

Mutations tried: dropping the ``try``/``except ImportError`` in the script's
``require_sb3`` fails the missing-extra test (a traceback and exit 1); leaving out the
full-window condition in ``steps_to`` fails the metric test (the first episode alone
would count as 100%); making ``EpisodeRecorder`` return the env's full info fails the
small-info assertion of the tiny study run.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import warnings
from pathlib import Path
from types import ModuleType

import gymnasium
import numpy as np
import pytest

from training.learner.config import TrainConfig

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "ppo_baseline.py"
ENV_ID = "SnakeBullet/Reach-v0"
REASON = "stable-baselines3 is optional (it needs torch): pip install 'snake-bullet[ppo]'"


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("ppo_baseline", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["ppo_baseline"] = module  # dataclasses resolve annotations through it
    spec.loader.exec_module(module)
    return module


STUDY = _script()


def _small_config() -> TrainConfig:
    return TrainConfig().replace(**{"robot.units": 3, "physics.engine": "reduced"})


@pytest.mark.parametrize("obs_mode", ["paper", "continuous"])
def test_ppo_trains_saves_loads_and_predicts(tmp_path, obs_mode):
    """SB3's full checker on the env PPO trains on, a few hundred PPO steps, and a saved
    model that loads, predicts the same actions, and stays in the action space."""
    pytest.importorskip("stable_baselines3", reason=REASON)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env

    import snake_bullet  # noqa: F401  (registers the env)

    torch.set_num_threads(1)
    env = gymnasium.make(
        ENV_ID,
        config=_small_config(),
        obs_mode=obs_mode,
        cache_dir=str(tmp_path / "cache"),
        render_mode="rgb_array",
        info="minimal",
    )
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # warnings are advice; failures raise
            check_env(env.unwrapped, warn=True, skip_render_check=False)
        model = PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=2, seed=0)
        model.learn(total_timesteps=256)
        assert model.num_timesteps == 256
        model.save(tmp_path / "ppo.zip")
        loaded = PPO.load(tmp_path / "ppo.zip", device="cpu")
        assert loaded.observation_space == env.observation_space
        obs, _ = env.reset(seed=0)
        for _ in range(50):
            action, _ = loaded.predict(obs, deterministic=True)
            assert env.action_space.contains(int(action))
            assert action == model.predict(obs, deterministic=True)[0]
            obs, _, terminated, truncated, _ = env.step(int(action))
            if terminated or truncated:
                obs, _ = env.reset()
    finally:
        env.close()


def test_the_study_script_runs_a_tiny_study(tmp_path):
    """``benchmarks/ppo_baseline.py`` end to end at N = 3: random and one PPO update."""
    pytest.importorskip("stable_baselines3", reason=REASON)
    out = tmp_path / "study"
    argv = ["--out", str(out), "--units", "3", "--engine", "reduced", "--seeds", "0"]
    argv += ["--variants", "random,tuned", "--obs-modes", "continuous", "--steps", "256"]
    argv += ["--random-episodes", "5", "--cache-dir", str(tmp_path / "cache")]
    assert STUDY.main(argv) == 0
    results = json.loads((out / "summary.json").read_text())
    assert sorted(r["variant"] for r in results) == ["random", "tuned"]
    ppo = next(r for r in results if r["variant"] == "tuned")
    assert ppo["engine"] == "reduced" and ppo["agent_steps"] <= 2048  # one 8 x 256 rollout
    run_dir = Path(ppo["run_dir"])
    for name in ("episodes.csv", "progress.csv", "model.zip", "result.json"):
        assert (run_dir / name).is_file(), name
    assert 0 < ppo["entropy_last"] <= np.log(2) + 1e-9
    assert (out / "ppo_success_vs_steps.png").stat().st_size > 10_000
    # A run with a result.json is skipped the next time (the study resumes run by run).
    before = (run_dir / "result.json").stat().st_mtime_ns
    assert STUDY.main(argv) == 0
    assert (run_dir / "result.json").stat().st_mtime_ns == before
    # What the recorder hands SB3 is small: is_success, and the stats at an episode end.
    env = STUDY.make_env(_small_config(), "paper", 0.0, str(tmp_path / "cache"))
    try:
        env.reset(seed=0)
        _, _, _, _, info = env.step(1)
        assert set(info) == {"is_success"}
    finally:
        env.close()


def test_steps_to_counts_full_windows_only():
    """One early success is not "100% success": only full windows of episodes count."""
    window = STUDY.WINDOW
    success = np.array([True] + [False] * (window - 1) + [True] * window)
    steps_at = np.arange(1, len(success) + 1) * 10
    assert STUDY.steps_to(success, steps_at, 0.5) == 10 * (window + window // 2)
    assert STUDY.steps_to(success, steps_at, 0.9) == 10 * (window + window * 9 // 10)
    assert STUDY.steps_to(success[:window], steps_at[:window], 0.01) == 10 * window
    assert STUDY.steps_to(np.zeros(5, dtype=bool), steps_at[:5], 0.5) is None


def test_without_stable_baselines3_one_line_and_exit_2(tmp_path):
    """The script names the extra in one line, exits 2, and prints no traceback."""
    hide = "import sys; sys.modules['stable_baselines3'] = None"  # import then fails
    hide += "; sys.path.insert(0, 'benchmarks')"  # as `python benchmarks/ppo_baseline.py` has it
    run = f"{hide}; import runpy; runpy.run_path({str(SCRIPT)!r}, run_name='__main__')"
    proc = subprocess.run(
        [sys.executable, "-c", run, "--out", str(tmp_path), "--variants", "default"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "pip install 'snake-bullet[ppo]'" in proc.stderr
    assert not list(tmp_path.iterdir())  # nothing written before the check
