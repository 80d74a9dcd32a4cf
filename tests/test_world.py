"""Physical invariants of ``BulletWorld`` (through ``snake_bullet.rollout``), kept fast.

Numbers quoted in comments were measured with the defaults (coulomb friction,
μ_t/μ_l = 0.2/20, 240 Hz, 20 solver iterations); ``docs/physics.md`` has the tables.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.rollout import (
    BOUNCING_GAIT_40,
    body_frame_displacement,
    bouncing_gait,
    heading_spread,
    plan_targets,
    rollout,
    summarize,
)
from snake_bullet.sim.bullet_world import BulletWorld
from snake_bullet.sim.config import PhysicsConfig

YAWS = (0.0, 0.5, 0.79, 2.0, 3.0)
#: N = 5 over 20 bouncing steps: ~0.05 m and ~0.24 rad, cheap (~0.2 s a rollout).
SHORT_UNITS, SHORT_GAIT = 5, bouncing_gait(20)


def _relative_motion(head: list[list[float]]) -> tuple[float, float, float]:
    forward, left = body_frame_displacement(head[0], head[-1])
    return forward, left, head[-1][2] - head[0][2]


# -- invariances -------------------------------------------------------------------------
def test_coulomb_is_rotation_invariant():
    result = heading_spread(SHORT_UNITS, SHORT_GAIT, yaws=YAWS)
    assert result.mean_distance_m > 0.02  # it moved, so the comparison means something
    assert abs(result.heading_changes[0]) > 0.1
    assert result.spread_m < 1e-6
    assert result.heading_spread_rad < 1e-6  # yaw 3.0 turns past +π: unwrapping works


def test_native_heading_dependence_is_reported():
    """PyBullet's anisotropicFriction depends on the world heading
    (docs/physics.md#table-r-rotation-spread-over-initial-yaws);
    ``heading_spread`` measures it instead of hiding it."""
    native = heading_spread(
        SHORT_UNITS, SHORT_GAIT, yaws=YAWS, physics=PhysicsConfig(friction="native")
    )
    assert native.spread_m > 1e-3
    assert native.relative_spread > 0.05
    assert len(native.displacements) == len(YAWS)


def test_translation_invariance():
    at_origin = rollout(SHORT_UNITS, SHORT_GAIT, pose=(0.0, 0.0, 0.3))["head"]
    far_away = rollout(SHORT_UNITS, SHORT_GAIT, pose=(5.0, -3.0, 0.3))["head"]
    assert far_away[0][:2] == pytest.approx([5.0, -3.0], abs=1e-6)
    moved, moved_far = _relative_motion(at_origin), _relative_motion(far_away)
    assert math.dist(moved[:2], moved_far[:2]) < 1e-6
    assert abs(moved[2] - moved_far[2]) < 1e-6


# -- it moves, and the motion is converged in dt -----------------------------------------
def test_winding_gait_moves_the_snake_forward():
    winding = summarize(rollout(9, bouncing_gait(20)))
    jitter = summarize(rollout(9, "+-" * 10))
    # Measured 0.91 m (forward 0.86 m) for the gait, 0.05 m for the jitter.
    assert winding["displacement_m"] > 0.8
    assert winding["body_frame_displacement_m"][0] > 0.75  # head first, not sideways
    assert winding["displacement_m"] > 10 * jitter["displacement_m"]


def test_default_rate_agrees_with_twice_the_rate():
    """240 vs 480 Hz within 5% of the displacement (measured 2.2%; 3.6% at 10 iterations)."""
    base = PhysicsConfig()
    coarse = _relative_motion(rollout(9, BOUNCING_GAIT_40, physics=base)["head"])
    fine = _relative_motion(
        rollout(9, BOUNCING_GAIT_40, physics=replace(base, hz=2 * base.hz))["head"]
    )
    distance = math.hypot(*fine[:2])
    assert distance > 2.0
    assert math.dist(coarse[:2], fine[:2]) < 0.05 * distance
    assert abs(coarse[2] - fine[2]) < math.radians(1.0)


# -- worlds are independent, and closing is clean ---------------------------------------
def test_two_interleaved_worlds_match_a_solo_run():
    plan = plan_targets(3, bouncing_gait(8))
    solo = rollout(3, bouncing_gait(8), pose=(0.0, 0.0, 0.4))
    with BulletWorld(3, pose=(0.0, 0.0, 0.4)) as a, BulletWorld(3, pose=(0.0, 0.0, 0.4)) as b:
        for targets in plan:
            a.step(targets)
            b.step(targets)
            assert a.head_pose() == b.head_pose()
            assert a.joint_angles_deg() == b.joint_angles_deg()
        x, y, _ = a.head_pose()
    assert [x, y] == solo["head"][-1][:2]


def test_close_is_idempotent_and_a_closed_world_says_so():
    world = BulletWorld(2)
    world.close()
    world.close()
    for use in (
        world.head_pose,
        world.joint_angles_deg,
        lambda: world.step([0.0, 0.0]),
        lambda: world.reset(),
    ):
        with pytest.raises(ConfigError, match="closed"):
            use()
    with BulletWorld(2) as scoped:
        pass
    scoped.close()  # after __exit__: still fine


# -- joint tracking ----------------------------------------------------------------------
def test_measured_joint_angles_track_the_commanded_ones():
    actions = bouncing_gait(12)
    plan = plan_targets(SHORT_UNITS, actions)
    joints = rollout(SHORT_UNITS, actions)["joints"]
    assert len(joints) == len(plan) + 1
    assert joints[0] == pytest.approx([0.0] * SHORT_UNITS, abs=1e-6)
    for measured, commanded in zip(joints[1:], plan, strict=True):
        assert measured == pytest.approx(list(commanded), abs=0.1)


# -- the rollout contract ----------------------------------------------------------------
def test_rollout_shape_and_limit_error():
    result = rollout(3, "+-+")
    assert set(result) == {"head", "joints"}
    assert [len(result["head"]), len(result["joints"])] == [4, 4]
    assert all(len(row) == 3 for row in result["head"])
    assert all(len(row) == 3 for row in result["joints"])
    assert rollout(3, "") == {"head": result["head"][:1], "joints": result["joints"][:1]}
    with pytest.raises(ConfigError, match=r"action 6 \('\+'\) would take joint 1 to 30°"):
        plan_targets(3, "++++++")
    with pytest.raises(ConfigError, match="joint 1 to -30°, beyond the ±25° limit"):
        rollout(3, "------")


def test_bouncing_gait_stays_within_the_limit():
    assert bouncing_gait(40) == BOUNCING_GAIT_40
    plan = plan_targets(9, bouncing_gait(100))
    assert max(abs(a) for targets in plan for a in targets) == 25


class _WorldWithVisuals(BulletWorld):
    """The body as loaded before visual shapes were skipped."""

    _load_flags = 0


@pytest.mark.parametrize("units", [3, 9])
def test_skipping_visual_shapes_leaves_every_primitive_bit_identical(units):
    from snake_bullet.cache.primitive import simulate_primitive

    zigzag = tuple(5 * (-1) ** i for i in range(units))
    pairs = [((0,) * units, (5,) + (0,) * (units - 1)), (zigzag, (0, *zigzag[:-1]))]
    with BulletWorld(units) as lean, _WorldWithVisuals(units) as full:
        # Without the URDF visuals PyBullet draws the collision shapes in plain white.
        head_colour = (0.9, 0.4, 0.1, 1.0)
        assert lean.client.getVisualShapeData(lean.body)[0][7] == (1.0, 1.0, 1.0, 1.0)
        assert full.client.getVisualShapeData(full.body)[0][7] == pytest.approx(head_colour)
        for shape, target in pairs:
            assert simulate_primitive(lean, shape, target, 0.1) == simulate_primitive(
                full, shape, target, 0.1
            )
