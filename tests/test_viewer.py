"""PyBullet's GUI window (``render_mode="human"``, ``evaluate --gui``): screenshots under a
display server show the snake's colours where the body is, the camera follows the head,
and without a display everything fails with one line before any window.

The window tests need an X server: ``$DISPLAY`` (``xvfb-run -a python -m pytest``), or an
Xvfb server that the ``gui_display`` fixture starts; they skip, with the reason, where
there is neither.  Each screenshot is an OpenGL render from the debug visualizer
camera's own matrices (``GuiViewer.window_image``).

Mutations tried:

- dropping ``resetDebugVisualizerCamera`` from ``GuiViewer.show`` fails
  ``test_the_window_shows_the_snake_and_follows_the_head`` (the head leaves the centre),
  and reversing the angles in ``GuiViewer.set_pose`` fails its comparison with
  ``SceneRenderer``;
- dropping the draw from ``ReachEnv.step`` fails ``test_human_mode_draws_every_step``
  (the body's pixels do not change);
- dropping ``wait()`` from ``show`` fails
  ``test_human_mode_reopens_its_window_and_paces_its_draws`` (three steps at half real
  time take less than 2 s);
- dropping the display check from ``ReachEnv.__init__`` fails
  ``test_without_a_display_everything_fails_in_one_line`` (the env is refused only at
  its first draw); skipping the one in ``connect_gui`` makes that test's subprocess die
  with PyBullet's "cannot connect to X server" and exit code 1; checking the run
  directory before the display makes its ``evaluate --gui`` line name the run instead.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import gymnasium
import numpy as np
import pytest

import snake_bullet  # noqa: F401  (registers the envs)
from snake_bullet.errors import ConfigError
from snake_bullet.render import viewer as viewer_module
from snake_bullet.render.frames import SceneRenderer
from snake_bullet.render.viewer import GuiViewer, step_period
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.rollout import bouncing_gait
from training.cli import main
from training.learner.config import load_config
from training.learner.qtable import QTable
from training.learner.trainer import Trainer
from training.run import Run, watch

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "SnakeBullet/Reach-v0"
#: The generator's head material (snake_bullet/robot/generator.py); the units' colour
#: is ``UnitSpec.rgba``, read from urdf/unit.urdf.
HEAD_RGB = (0.9, 0.4, 0.1)
GOAL_RGB = (0.2, 0.75, 0.3)
GAIT = [1 if c == "+" else 0 for c in bouncing_gait(24)]
SMALL = {"width": 320, "height": 240}


def colour_mask(image: np.ndarray, rgb: tuple[float, ...], tol: float = 0.07) -> np.ndarray:
    """Pixels of that hue whatever the shading: chromaticity (rgb / sum) within ``tol``."""
    pixels = image.astype(float)
    total = pixels.sum(axis=-1)
    chroma = pixels / np.maximum(total, 1.0)[..., None]
    target = np.asarray(rgb[:3], dtype=float) / sum(rgb[:3])
    return (np.abs(chroma - target).max(axis=-1) < tol) & (total > 60)


def centroid(mask: np.ndarray) -> tuple[float, float]:
    ys, xs = np.nonzero(mask)
    return float(xs.mean()), float(ys.mean())


def _snake(image: np.ndarray, spec: UnitSpec) -> tuple[np.ndarray, np.ndarray]:
    return colour_mask(image, HEAD_RGB), colour_mask(image, spec.rgba)


def _assert_head_centred(head: np.ndarray) -> None:
    height, width = head.shape
    x, y = centroid(head)
    assert abs(x - width / 2) < 0.12 * width and abs(y - height / 2) < 0.12 * height


# -- without a display -------------------------------------------------------------------
NO_DISPLAY_SCRIPT = """
import sys
from snake_bullet.errors import ConfigError
from snake_bullet.render.viewer import GuiViewer, display_problem
from snake_bullet.robot.unit import UnitSpec
from training.envs.reach import ReachEnv

print("problem:", display_problem())
for make in (
    lambda: GuiViewer(UnitSpec.from_urdf(), 3),
    lambda: ReachEnv(units=3, render_mode="human", cache_dir=sys.argv[1]),
):
    try:
        make()
    except ConfigError as exc:
        print("refused:", exc)
"""


@pytest.mark.parametrize(
    ("display", "reason"),
    [(None, "DISPLAY is not set"), (":4097", "cannot connect to the X server at DISPLAY=:4097")],
)
def test_without_a_display_everything_fails_in_one_line(tmp_path, display, reason):
    """In a subprocess: a missed check would let PyBullet end the process (exit 1)."""
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    if display is not None:
        env["DISPLAY"] = display
    done = subprocess.run(
        [sys.executable, "-c", NO_DISPLAY_SCRIPT, str(tmp_path)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 3 and reason in lines[0]
    for line in lines[1:]:
        assert line.startswith("refused: no display for the PyBullet GUI window: ")
        assert reason in line

    run_dir = tmp_path / "not-a-run"  # the display is checked first, before the run
    run_dir.mkdir()
    cli = subprocess.run(
        [sys.executable, "-m", "training.cli", "evaluate", "--run", str(run_dir), "--gui"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert cli.returncode == 2
    assert cli.stdout == ""
    message = cli.stderr.strip().splitlines()
    assert len(message) == 1 and "no display for the PyBullet GUI window" in message[0]


def test_speed_and_period_are_checked():
    assert step_period(0.5, 1.0) == 0.5
    assert step_period(0.5, 4) == 0.125
    assert step_period(0.5, math.inf) == 0.0
    for bad in (0, -1.0, math.nan, True, "fast"):
        with pytest.raises(ConfigError):
            step_period(0.5, bad)  # type: ignore[arg-type]


# -- the window --------------------------------------------------------------------------
def test_the_window_shows_the_snake_and_follows_the_head(gui_display, unit_spec):
    straight, bent = [0.0] * 5, [20.0, 15.0, 0.0, -15.0, -20.0]
    with GuiViewer(unit_spec, 5, goal=(-1.0, 1.0), **SMALL) as viewer:
        with pytest.raises(ConfigError, match="already open"):  # PyBullet allows one
            GuiViewer(unit_spec, 5, **SMALL)
        viewer.show((0.0, 0.0, math.pi), straight)
        first = viewer.window_image()
        viewer.show((-0.6, 0.4, 2.4), bent)
        second = viewer.window_image()
        posed = viewer.link_centres()
    assert viewer._client is None  # closed by ``with``
    with SceneRenderer(unit_spec, 5) as scene:  # its set_pose, one joint at a time
        scene.set_pose((-0.6, 0.4, 2.4), bent)
        assert np.allclose(posed, scene.link_centres(), rtol=0, atol=1e-9)

    assert first.shape == (240, 320, 3) and first.dtype == np.uint8
    goals = []
    for image in (first, second):
        head, units = _snake(image, unit_spec)
        assert head.sum() >= 20 and units.sum() >= 80
        _assert_head_centred(head)  # the camera is on the head, wherever it is
        goals.append(centroid(colour_mask(image, GOAL_RGB)))
    body = [np.logical_or(*_snake(image, unit_spec)) for image in (first, second)]
    assert (body[0] ^ body[1]).sum() > 0.3 * (body[0] | body[1]).sum()  # the shape changed
    # The head moved 0.72 m towards the goal: the goal came closer under the camera.
    (x0, y0), (x1, y1) = goals
    assert math.hypot(x1 - 160, y1 - 120) < math.hypot(x0 - 160, y0 - 120) - 20


def test_human_mode_draws_every_step(gui_display, tmp_path):
    env = gymnasium.make(
        ENV_ID, units=3, cache_dir=str(tmp_path), render_mode="human", speed=math.inf, **SMALL
    )
    try:
        assert env.metadata["render_modes"] == ["human", "rgb_array"]
        spec = env.unwrapped.spec_unit
        env.reset(seed=0)
        viewer = env.unwrapped.viewer
        assert viewer is not None and viewer.period == 0.0
        before = viewer.window_image()
        for action in GAIT[:8]:
            assert not any(env.step(action)[2:4])
        after = viewer.window_image()
        assert env.render() is None  # draws; returns nothing in human mode
    finally:
        env.close()
    assert env.unwrapped.viewer is None  # the window closed with the env
    body = []
    for image in (before, after):
        head, units = _snake(image, spec)
        assert head.sum() >= 20 and units.sum() >= 80
        _assert_head_centred(head)
        body.append(head | units)
    assert (body[0] ^ body[1]).sum() > 0.15 * (body[0] | body[1]).sum()


def test_human_mode_reopens_its_window_and_paces_its_draws(gui_display, tmp_path):
    env = gymnasium.make(
        ENV_ID, units=3, cache_dir=str(tmp_path), render_mode="human", speed=0.5, **SMALL
    )
    try:
        env.reset(seed=0)
        env.close()
        env.reset(seed=0)  # a new window: PyBullet would refuse a second live one
        started = time.monotonic()
        for action in (1, 1, 0):  # draws at or after started, started + 1 s, + 2 s
            env.step(action)
        elapsed = time.monotonic() - started
        head, _ = _snake(env.unwrapped.viewer.window_image(), env.unwrapped.spec_unit)
        assert head.sum() >= 20
    finally:
        env.close()
    # Half real time: a draw a second (unpaced, these three steps take about 0.1-0.7 s).
    assert elapsed >= 2.0 - 1e-3


# -- evaluate --gui ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    cache = str(tmp_path_factory.mktemp("primitives"))
    out = tmp_path_factory.mktemp("runs") / "run"
    argv = ["train", "--units", "3", "--past", "2", "--trials", "60", "--out", str(out)]
    assert main([*argv, "--cache-dir", cache]) == 0
    return out, cache


def test_watch_plays_the_greedy_rollout(small_run, monkeypatch):
    """Without a window: a fake viewer records what ``watch`` shows and at what pace.
    Mutation: playing ``poses[1:]`` (the start left out) fails the comparison."""
    run, cache = small_run
    shown: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    made: list[dict[str, object]] = []

    class FakeViewer:
        def __init__(self, spec: UnitSpec, units: int, **kwargs: object) -> None:
            made.append({"units": units, **kwargs})

        def show(self, pose, angles):
            shown.append((tuple(pose), tuple(angles)))

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            made.append({"closed": True})

    monkeypatch.setattr(viewer_module, "GuiViewer", FakeViewer)
    monkeypatch.setattr(viewer_module, "require_display", lambda: None)
    files = sorted(p.name for p in run.iterdir())
    result = watch(run, speed=1000.0, cache_dir=cache)

    config = load_config(run / "config.toml")
    with Trainer(config, cache_dir=cache) as trainer:  # the same greedy rollout, by hand
        Run.open_existing(run).load_checkpoint(trainer)
        trainer.qtable = QTable.load(run / "qtable.npz", config.learning.qtable_budget_mb)
        greedy = trainer.greedy_rollout()
    assert shown == [
        (tuple(p), tuple(s)) for p, s in zip(greedy["poses"], greedy["shapes"], strict=True)
    ]
    assert result == {
        "outcome": greedy["outcome"],
        "steps": greedy["steps"],
        "final_distance_m": round(greedy["final_distance"], 4),
    }
    assert made[0]["units"] == 3 and made[0]["period"] == pytest.approx(0.5 / 1000.0)
    assert made[-1] == {"closed": True}
    assert sorted(p.name for p in run.iterdir()) == files  # nothing written into the run


def test_evaluate_gui_in_the_window(gui_display, small_run, capsys):
    run, cache = small_run
    argv = ["evaluate", "--run", str(run), "--gui", "--speed", "1000", "--cache-dir", cache]
    assert main(argv) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("greedy policy: ") and "1000x real time" in out[0]
    assert main([*argv, "--json"]) == 2  # --gui plays; it prints no JSON
    assert "--gui: not with --json" in capsys.readouterr().err
