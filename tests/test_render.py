"""Rendering: the planar body outline against PyBullet's kinematics, TinyRenderer
frames, GIF writing and ``snake-bullet rollout --gif``."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.render.cameras import grid_spacing, overview_camera
from snake_bullet.render.frames import (
    MAX_FRAMES,
    SceneRenderer,
    body_segments,
    render_frames,
    subsample_indices,
    write_gif,
)
from snake_bullet.robot.unit import UnitSpec
from training.cli import main
from training.learner.config import load_config
from training.report.rendering import render_rollout_frames

SPEC = UnitSpec()


def _gif_frames(path: Path) -> np.ndarray:
    return iio.imread(path, index=None)


# -- planar kinematics -------------------------------------------------------------------
def test_straight_body_trails_behind_the_head():
    segments = body_segments((1.0, 2.0, 0.0), [0, 0, 0], 0.2)
    assert len(segments) == 4
    assert np.allclose(segments[0], [(1.1, 2.0), (0.9, 2.0)])
    assert np.allclose(segments[-1][1], (0.3, 2.0))


def test_segments_are_a_connected_chain_of_links():
    segments = body_segments((0.3, -0.2, 2.0), [25, -10, 5, 0, -25], 0.2)
    for (_, back), (front, _) in itertools.pairwise(segments):
        assert back == front
    for a, b in segments:
        assert math.dist(a, b) == pytest.approx(0.2)


def test_body_segments_match_pybullet_forward_kinematics():
    """The outline's link midpoints are where PyBullet puts the URDF's link centres."""
    rng = np.random.default_rng(0)
    with SceneRenderer(SPEC, 5) as scene:
        for _ in range(5):
            pose = (*rng.uniform(-2, 2, 2), rng.uniform(-math.pi, math.pi))
            angles = rng.integers(-5, 6, 5) * 5
            scene.set_pose(pose, angles.tolist())
            mids = [
                ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
                for a, b in body_segments(pose, angles, SPEC.link_length)
            ]
            assert np.allclose(mids, scene.link_centres(), rtol=0, atol=1e-9)


def test_subsample_indices_keeps_the_ends():
    assert subsample_indices(5, 120) == [0, 1, 2, 3, 4]
    picked = subsample_indices(401, 120)
    assert len(picked) == 120 and picked[0] == 0 and picked[-1] == 400
    assert picked == sorted(set(picked))
    with pytest.raises(ConfigError):
        subsample_indices(10, 1)


def test_wide_views_get_a_coarser_grid():
    assert grid_spacing(0.02) == 1.0  # the paper task in 240 × 180: 50 px a metre
    assert grid_spacing(0.07) == 2.0
    assert grid_spacing(10.0) == 50.0


# -- frames ------------------------------------------------------------------------------
def test_scene_image_is_rgb_uint8():
    with SceneRenderer(SPEC, 3, goal=(1.0, 0.5), goal_radius=0.3, width=64, height=48) as scene:
        scene.set_pose((0.0, 0.0, 0.0), [10, -10, 5])
        camera = overview_camera([(-1.0, -1.0), (1.5, 1.0)], scene.aspect)
        frame = scene.image(camera)
        scene.add_trail_point((0.0, 0.0))
        scene.add_trail_point((0.0, 0.0))  # a repeat adds no second marker
        assert len(scene._trail) == 1
        scene.clear_trail()
        assert scene._trail == []
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert frame.std() > 1.0
    with pytest.raises(ConfigError):
        scene.set_pose((0.0, 0.0, 0.0), [0, 0, 0])  # closed


def _moving(steps: int) -> tuple[list[tuple[float, float, float]], list[list[int]]]:
    """A synthetic path: the head moves 5 cm a step along −x while the shape bends."""
    poses = [(-0.05 * i, 0.0, math.pi) for i in range(steps)]
    shapes = [[(5 * i) % 25, 0, -((5 * i) % 25)] for i in range(steps)]
    return poses, shapes


@pytest.mark.parametrize("camera", ["overview", "follow"])
def test_render_frames_and_gif(tmp_path, camera):
    poses, shapes = _moving(6)
    frames = render_frames(
        SPEC, 3, poses, shapes, goal=(-1.0, 0.5), width=96, height=72, camera=camera
    )
    assert len(frames) == 6
    assert all(f.shape == (72, 96, 3) and f.dtype == np.uint8 for f in frames)
    assert any(not np.array_equal(frames[0], f) for f in frames[1:])  # it moves
    path = write_gif(frames, tmp_path / "roll.gif", fps=4)
    back = _gif_frames(path)
    assert back.shape[0] == 6 and back.shape[1:3] == (72, 96)
    assert path.stat().st_size < 200_000


def test_render_rollout_frames_uses_the_config(tmp_path):
    config = load_config(**{"robot.units": 3})
    poses, shapes = _moving(4)
    frames = render_rollout_frames(config, poses, shapes, width=64, height=48, max_frames=3)
    assert len(frames) == 3
    with pytest.raises(ConfigError):
        render_rollout_frames(config, poses, shapes[:-1])
    with pytest.raises(ConfigError):
        render_rollout_frames(config, poses, shapes, camera="side")


def test_write_gif_bounds_the_frame_count(tmp_path):
    # Distinct frames (a moving bar), so the GIF writer cannot merge any of them.
    frames = []
    for i in range(300):
        frame = np.zeros((16, 300, 3), dtype=np.uint8)
        frame[:, i] = 255
        frames.append(frame)
    path = write_gif(frames, tmp_path / "many.gif", fps=10)
    assert _gif_frames(path).shape[0] == MAX_FRAMES
    assert _gif_frames(write_gif(frames, tmp_path / "few.gif", max_frames=7)).shape[0] == 7
    with pytest.raises(ConfigError):
        write_gif([], tmp_path / "none.gif")
    with pytest.raises(ConfigError):
        write_gif(frames, tmp_path / "bad.gif", fps=0)
    (tmp_path / "file").write_text("not a directory")
    with pytest.raises(ConfigError, match="GIF path"):
        write_gif(frames, tmp_path / "file" / "x.gif")


# -- the CLI -----------------------------------------------------------------------------
def test_rollout_cli_writes_a_gif(tmp_path, capsys):
    gif = tmp_path / "rollout.gif"
    code = main(
        [
            "rollout",
            "--units",
            "3",
            "--actions",
            "+++++-----",
            "--cache-dir",
            str(tmp_path / "cache"),
            "--json",
            "--gif",
            str(gif),
        ]
    )
    assert code == 0
    out, err = capsys.readouterr()
    assert out.startswith("{") and out.count("\n") == 1  # --json stays one clean line
    assert "wrote" in err
    assert _gif_frames(gif).shape[0] > 1
