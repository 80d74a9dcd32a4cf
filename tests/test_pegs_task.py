"""The ``pegs`` task: its config refused in one line at load, the cached backend refused
at the CLI, ``SnakeBullet/Pegs-v0`` through Gymnasium's checker headless, and a short
``train --task pegs`` on the continuous backend.  N = 3 keeps each to seconds."""

from __future__ import annotations

import json
import math

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

import snake_bullet  # noqa: F401  (registers the envs)
from snake_bullet.errors import ConfigError
from snake_bullet.sim.scene import MAX_PEGS
from training.cli import main
from training.learner.config import CONFIG_DIR, load_config
from training.learner.task import make_task

PEGS = CONFIG_DIR / "pegs.toml"


def _load(**extra: object):
    return load_config(PEGS, **{"robot.units": 3, **extra})


def test_the_default_field_is_a_scene_that_is_not_pure():
    task = make_task(_load())
    assert task.name == "pegs" and not task.pure and len(task.scene.pegs) == 25
    assert task.scene.pegs[0].radius == 0.05


@pytest.mark.parametrize(
    ("pegs", "message"),
    [
        ([[-1.0, math.nan, 0.05]], r"^task\.pegs\[0\]: expected a finite number, got nan$"),
        ([[-1.0, 1.0, -0.05]], r"^task\.pegs\[0\] radius: expected > 0 m, got -0\.05$"),
        ([[-1.0, 1.0]], r"^task\.pegs\[0\]: expected \[x, y, radius\]"),
        ([[-1.0, 1.0, 0.05]] * (MAX_PEGS + 1), rf"^task\.pegs: expected at most {MAX_PEGS} "),
        ([[0.0, 1e4, 0.05]], r"^task\.pegs\[0\]: expected within the arena"),
        # The straight N = 3 body lies on y = 0 from x = -0.1 to 0.7 (radius 0.03 m).
        ([[-1.0, 1.0, 0.05], [0.4, 0.07, 0.05]], r"^task\.pegs\[1\]: expected clear of the body"),
    ],
)
def test_a_bad_peg_field_is_one_line_at_load(pegs, message):
    with pytest.raises(ConfigError, match=message) as refused:
        _load(**{"task.pegs": pegs})
    assert "\n" not in str(refused.value)


def test_a_peg_beside_the_start_body_is_accepted():
    assert _load(**{"task.pegs": [[0.4, 0.081, 0.05]]}).task.pegs == ((0.4, 0.081, 0.05),)


def test_pegs_belong_to_the_pegs_task_only():
    with pytest.raises(ConfigError, match=r"^task\.pegs: expected unset unless task\.name"):
        load_config(**{"task.pegs": [[-1.0, 1.0, 0.05]]})
    with pytest.raises(ConfigError, match=r"^task\.pegs: set the peg field"):
        load_config(**{"task.name": "pegs"})


def test_train_refuses_pegs_on_the_cached_backend_in_one_line(tmp_path, capsys):
    cache = tmp_path / "cache"
    argv = ["train", "--task", "pegs", "--backend", "cached", "--cache-dir", str(cache)]
    assert main([*argv, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "task 'pegs' is not pure" in err
    assert not cache.exists()


def test_train_refuses_a_bad_peg_file_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[task]\nname = "pegs"\npegs = [[-1.0, 1.0, -0.1]]\n', encoding="utf-8")
    assert main(["train", "--config", str(bad), "--out", str(tmp_path / "run")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_train_task_pegs_runs_on_the_continuous_backend(tmp_path):
    """Two short trials among the pegs on PyBullet.  Smoke test (seconds)."""
    config = tmp_path / "pegs.toml"
    config.write_text(
        PEGS.read_text(encoding="utf-8").replace("max_steps = 400", "max_steps = 25"),
        encoding="utf-8",
    )
    out = tmp_path / "run"
    argv = ["train", "--task", "pegs", "--config", str(config), "--units", "3"]
    assert main([*argv, "--trials", "2", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["greedy"]["steps"] <= 25


def test_pegs_env_passes_check_env_headless_with_the_defaults(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    env = gymnasium.make("SnakeBullet/Pegs-v0", units=3)
    try:
        assert gymnasium.spec("SnakeBullet/Pegs-v0").max_episode_steps == 400
        assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
        check_env(env.unwrapped)
    finally:
        env.close()


def test_pegs_env_draws_the_pegs_in_rgb_array(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    env = gymnasium.make(
        "SnakeBullet/Pegs-v0", units=3, render_mode="rgb_array", width=64, height=48
    )
    try:
        env.reset(seed=0)
        assert env.render().shape == (48, 64, 3)
        assert _peg_bodies(env.unwrapped._renderer) == 25  # one per peg of the field
    finally:
        env.close()


def _peg_bodies(renderer) -> int:
    """The bodies of a SceneRenderer drawn in the peg colour."""
    from snake_bullet.render.frames import PEG_RGBA

    client = renderer.client
    return sum(
        1
        for b in range(client.getNumBodies())
        for shape in client.getVisualShapeData(b)
        if tuple(round(c, 2) for c in shape[7]) == PEG_RGBA
    )
