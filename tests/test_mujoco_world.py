"""The MuJoCo engine (snake_bullet/sim/mujoco_world.py): BulletWorld's interface and errors, and
the invariants a primitive needs.  Skipped, with the reason, without the mujoco extra."""

from __future__ import annotations

import math

import pytest

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo engine needs the mujoco extra")

from snake_bullet.cache.primitive import mirror_value, simulate_primitive  # noqa: E402
from snake_bullet.errors import ConfigError  # noqa: E402
from snake_bullet.poses import relative  # noqa: E402
from snake_bullet.sim.bullet_world import BulletWorld  # noqa: E402
from snake_bullet.sim.config import PhysicsConfig  # noqa: E402
from snake_bullet.sim.mujoco_world import SUBSTEP_LOOPS, MujocoWorld  # noqa: E402

SHAPE = (5, 0, -5, -5, 0)
TARGET = (10, 5, 0, -5, -5)


@pytest.fixture(scope="module")
def world():
    with MujocoWorld(5) as w:
        yield w


def test_same_errors_as_world():
    for bad in (0, -1, 2.5, True, "3"):
        with pytest.raises(ConfigError) as a:
            BulletWorld(bad)
        with pytest.raises(ConfigError) as b:
            MujocoWorld(bad)
        assert str(a.value) == str(b.value)
    with BulletWorld(3) as w, MujocoWorld(3) as m:
        for call in (
            lambda x: x.reset((0, 0, 0), (1, 2)),
            lambda x: x.reset((0, 0, 0), (30, 0, 0)),
            lambda x: x.reset((math.nan, 0, 0)),
            lambda x: x.step((1, 2)),
        ):
            with pytest.raises(ConfigError) as a:
                call(w)
            with pytest.raises(ConfigError) as b:
                call(m)
            assert str(a.value) == str(b.value)


def test_native_friction_refused_in_one_line():
    with pytest.raises(ConfigError) as e:
        MujocoWorld(3, physics=PhysicsConfig(friction="native"))
    assert "\n" not in str(e.value) and "native" in str(e.value)


def test_velocity_gain_refused():
    with pytest.raises(ConfigError):
        MujocoWorld(3, physics=PhysicsConfig(velocity_gain=0.5))


def test_closed():
    w = MujocoWorld(3)
    w.close()
    w.close()  # idempotent
    for call in (
        w.head_pose,
        w.link_poses,
        w.joint_angles_deg,
        w.max_link_speed,
        lambda: w.step((0, 0, 0)),
        lambda: w.hold(0.1),
        lambda: w.reset(),
    ):
        with pytest.raises(ConfigError, match="closed"):
            call()


def test_reset_is_fresh(world):
    first = simulate_primitive(world, SHAPE, TARGET, 0.1)
    world.reset((1, 2, 3), (25, -25, 25, -25, 25))
    for _ in range(3):
        world.step((20, -20, 20, -20, 20))
    assert simulate_primitive(world, SHAPE, TARGET, 0.1) == first


def test_substep_loops_identical():
    values = set()
    for loop in SUBSTEP_LOOPS:
        with MujocoWorld(5, substep_loop=loop) as w:
            values.add(simulate_primitive(w, SHAPE, TARGET, 0.1))
    assert len(values) == 1


def test_rotation_invariant_and_mirror(world):
    value = simulate_primitive(world, SHAPE, TARGET, 0.1)
    world.reset((0.7, -1.1, 2.0), SHAPE)
    before = world.head_pose()
    world.step(TARGET)
    moved = relative(before, world.head_pose())
    assert max(abs(a - b) for a, b in zip(moved, value[:3], strict=True)) < 1e-12
    image = simulate_primitive(world, tuple(-a for a in SHAPE), tuple(-a for a in TARGET), 0.1)
    assert max(abs(a - b) for a, b in zip(image[:3], mirror_value(value)[:3], strict=True)) < 1e-12


def test_queries(world):
    world.reset((0.1, 0.2, 0.3), SHAPE)
    poses = world.link_poses()
    assert len(poses) == 6
    assert max(abs(a - b) for a, b in zip(poses[0], world.head_pose(), strict=True)) < 1e-12
    assert max(abs(a - b) for a, b in zip(world.joint_angles_deg(), SHAPE, strict=True)) < 1e-9
    assert world.max_link_speed() < 1e-12
    world.step(TARGET)
    assert max(abs(a - b) for a, b in zip(world.joint_angles_deg(), TARGET, strict=True)) < 1e-6
    assert world.max_roll_pitch_deg() == 0.0
    with MujocoWorld(5, root="free") as free:
        free.step(TARGET)
        assert free.max_roll_pitch_deg() < 0.1


def test_queries_do_not_change_the_motion(world):
    world.reset((0, 0, 0), SHAPE)
    world.step(TARGET)
    plain = world.head_pose()
    world.reset((0, 0, 0), SHAPE)
    world.link_poses(), world.max_link_speed(), world.max_roll_pitch_deg()
    world.hold(0.0)
    world.step(TARGET)
    assert world.head_pose() == plain


def test_effort_warning_at_21_units():
    with MujocoWorld(21) as w:
        w.reset((0, 0, 0), (25, 20, 15, 10, 5) + (0,) * 16)
        with pytest.warns(RuntimeWarning, match="saturates"):
            w.step((25, 25, 20, 15, 10, 5) + (0,) * 15)
        assert w.max_servo_torque() > w.spec.effort


@pytest.mark.parametrize("units", [9, 15, 21])
def test_mujoco_and_the_reduced_engine_agree(units):
    """Two independent formulations of the same physics (MuJoCo's articulated dynamics with
    a stiff servo; the reduced model's momenta with prescribed joints) give the same
    primitives to 1e-6 relative and 1e-4°, on pairs along a walk from straight (measured:
    5e-7 and 5e-6° at worst, N = 21).  The reduced engine without damping or with the
    URDF's inertia (what PyBullet does not simulate) is told apart (>= 1e-5)."""
    import warnings

    from snake_bullet.sim.reduced import simulate

    shape, pairs = (0,) * units, []
    for delta in [5, 5, 5, -5, -5, 5, -5, -5, -5, -5, 5, 5]:
        target = (max(-25, min(25, shape[0] + delta)), *shape[:-1])
        pairs.append((shape, target))
        shape = target
    reduced = PhysicsConfig(engine="reduced")

    def error(a, b):
        return math.hypot(a[0] - b[0], a[1] - b[1]) / math.hypot(b[0], b[1])

    worst = {"agree": 0.0, "undamped": 0.0, "urdf": 0.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the servo passing PyBullet's effort
        with MujocoWorld(units) as world:
            for s, t in pairs:
                value = simulate_primitive(world, s, t, 0.1)
                same = simulate(units, None, reduced, s, t, 0.1)
                assert abs(value[2] - same[2]) < math.radians(1e-4)
                worst["agree"] = max(worst["agree"], error(value, same))
                undamped = simulate(units, None, reduced, s, t, 0.1, damping=0.0)
                worst["undamped"] = max(worst["undamped"], error(value, undamped))
                urdf = simulate(units, None, reduced, s, t, 0.1, inertia="urdf")
                worst["urdf"] = max(worst["urdf"], error(value, urdf))
    assert worst["agree"] < 1e-6, worst
    assert worst["undamped"] > 1e-5 and worst["urdf"] > 1e-5, worst
