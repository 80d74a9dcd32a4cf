"""The reduced engine (snake_bullet/sim/reduced.py): the BulletWorld interface, its refusals,
exact invariances, and agreement with converged PyBullet, with the negative controls
that must fail it (docs/physics.md#the-reduced-engine)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from snake_bullet.cache.primitive import mirror_value, simulate_primitive
from snake_bullet.errors import ConfigError
from snake_bullet.poses import body_points, compose, relative
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import make_world
from snake_bullet.sim.reduced import ReducedWorld, simulate

SHAPE = (20, 15, 10, 5, 0, -5, -10, -15, -20)
TARGET = (25, 20, 15, 10, 5, 0, -5, -10, -15)
REDUCED = PhysicsConfig(engine="reduced")


def test_the_seam_builds_a_reduced_world():
    with make_world(Body(units=3, physics=REDUCED)) as world:
        assert isinstance(world, ReducedWorld)


def test_simulate_is_simulate_primitive_on_a_reduced_world():
    """The one-call primitive equals the protocol run through the BulletWorld interface, bit
    for bit (the cache uses the latter)."""
    with ReducedWorld(9, physics=REDUCED) as world:
        expected = simulate_primitive(world, SHAPE, TARGET, 0.1)
    assert simulate(9, None, REDUCED, SHAPE, TARGET, 0.1) == expected


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"physics": PhysicsConfig(friction="native")}, r"^friction: expected 'coulomb'"),
        ({"physics": PhysicsConfig(position_gain=0.5)}, r"^servo gains"),
        ({"shape_deg": [0] * 8}, r"^shape: expected 9 joint angles, got 8$"),
        ({"shape_deg": [30] + [0] * 8}, r"^shape: expected angles within ±25°"),
        ({"pose": (0.0, math.nan, 0.0)}, r"^pose: expected finite"),
        ({"integrator": "rk4"}, r"^integrator: expected one of"),
    ],
)
def test_what_it_cannot_model_is_refused_in_one_line(kwargs, match):
    with pytest.raises(ConfigError, match=match) as info:
        ReducedWorld(9, **kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("units", [0, -1, 2.0, True])
def test_units_are_validated_like_world(units):
    with pytest.raises(ConfigError, match=r"^units: expected an integer >= 1"):
        ReducedWorld(units)


def test_step_targets_and_closing():
    world = ReducedWorld(3)
    with pytest.raises(ConfigError, match=r"^targets: expected 3 joint angles, got 2$"):
        world.step([5, 0])
    world.close()
    world.close()  # idempotent
    calls = (
        world.head_pose,
        world.link_poses,
        world.max_link_speed,
        lambda: world.step([0] * 3),
        lambda: world.hold(0.1),
        world.joint_angles_deg,
        world.max_roll_pitch_deg,
    )
    for call in calls:
        with pytest.raises(ConfigError, match="this ReducedWorld is closed"):
            call()


def test_queries_agree_with_the_body_outline():
    with ReducedWorld(9, pose=(0.3, -0.2, 1.0), shape_deg=SHAPE) as world:
        world.step(TARGET)
        head = world.head_pose()
        points = body_points(head, world.joint_angles_deg(), 0.2)
        for (x, y, _), a, b in zip(world.link_poses(), points[:-1], points[1:], strict=True):
            assert math.isclose(x, (a[0] + b[0]) / 2, abs_tol=1e-12)
            assert math.isclose(y, (a[1] + b[1]) / 2, abs_tol=1e-12)
        assert world.max_link_speed() < 1e-6
        assert world.max_roll_pitch_deg() == 0.0
        assert (
            max(abs(a - t) for a, t in zip(world.joint_angles_deg(), TARGET, strict=True)) < 1e-12
        )


@pytest.mark.parametrize("units", [3, 9, 15])
def test_rotation_translation_and_mirror_invariance(units):
    """The friction law is rotation invariant and the body mirror symmetric, so the
    head-frame motion cannot depend on the start pose, and the mirrored pair moves by
    (dx, -dy, -dyaw) (the cache's mirror rule)."""
    shape = (SHAPE * 2)[:units]
    target = (TARGET * 2)[:units]
    moves = []
    for pose in ((0, 0, 0), (5, -3, 0.5), (1, 2, 2.0), (0, 0, -3.0)):
        with ReducedWorld(units, pose=pose, shape_deg=shape) as world:
            before = world.head_pose()
            world.step(target)
            moves.append(relative(before, world.head_pose()))
    for move in moves[1:]:
        assert max(abs(a - b) for a, b in zip(move, moves[0], strict=True)) < 1e-12
    mirrored = simulate(units, None, REDUCED, [-a for a in shape], [-a for a in target], 0.1)
    direct = mirror_value(simulate(units, None, REDUCED, shape, target, 0.1))
    assert max(abs(a - b) for a, b in zip(mirrored[:3], direct[:3], strict=True)) < 1e-14


@pytest.mark.parametrize("units", [5, 21])
def test_continuous_motion_composes_from_its_primitives(units):
    """Each step ends at rest, so 30 continuous steps equal their primitives composed
    (the premise of the cache, docs/cache.md), to 1e-9 m."""
    deltas = [5, 5, -5, 5, 5, -5, -5, -5, 5, 5] * 3
    shapes, shape = [], [0] * units
    for d in deltas:
        head = max(-25, min(25, shape[0] + d))
        shapes.append((tuple(shape), tuple([head, *shape[:-1]])))
        shape = [head, *shape[:-1]]
    with ReducedWorld(units, physics=REDUCED) as world:
        start = world.head_pose()
        for _, target in shapes:
            world.step(target)
        moved = relative(start, world.head_pose())
    composed = (0.0, 0.0, 0.0)
    with ReducedWorld(units, physics=REDUCED) as world:
        for before, target in shapes:
            composed = compose(composed, simulate_primitive(world, before, target, 0.0)[:3])
    assert math.hypot(moved[0] - composed[0], moved[1] - composed[1]) < 1e-9
    assert abs(math.remainder(moved[2] - composed[2], math.tau)) < 1e-9


# -- agreement with converged PyBullet, and the controls that must fail it ---------------
#: The two N = 15 pairs (along one walk from straight) where damping matters most: without
#: it they move 0.6% and 0.5% differently (docs/physics.md#agreement-with-converged-physics).
PAIRS_15 = [
    (
        (-15, -10, -15, -10, -15, -10, -15, -20, -25, -20, -25, -20, -15, -10, -5),
        (-10, -15, -10, -15, -10, -15, -10, -15, -20, -25, -20, -25, -20, -15, -10),
    ),
    (
        (-10, -15, -10, -15, -10, -15, -20, -25, -20, -25, -20, -15, -10, -5, -10),
        (-15, -10, -15, -10, -15, -10, -15, -20, -25, -20, -25, -20, -15, -10, -5),
    ),
]
CONVERGED = PhysicsConfig(hz=960, solver_iterations=1000, solver_iterations_per_unit=0)
#: The agreement test: per pair, displacement within 0.1% and heading within 0.01°.
#: Measured over 50 pairs at N = 15: 0.016% and 0.0012° at worst.
AGREE_DISPLACEMENT, AGREE_YAW_DEG = 1e-3, 1e-2


def _agrees(value, reference) -> bool:
    size = math.hypot(reference[0], reference[1])
    error = math.hypot(value[0] - reference[0], value[1] - reference[1]) / size
    return error <= AGREE_DISPLACEMENT and math.degrees(abs(value[2] - reference[2])) <= (
        AGREE_YAW_DEG
    )


def _swapped(physics: PhysicsConfig) -> PhysicsConfig:
    """The coefficients exchanged (PhysicsConfig refuses mu_l <= mu_t, so set after it)."""
    swapped = dataclasses.replace(physics)
    object.__setattr__(swapped, "mu_tangential", physics.mu_lateral)
    object.__setattr__(swapped, "mu_lateral", physics.mu_tangential)
    return swapped


@pytest.mark.slow
def test_agrees_with_converged_pybullet_and_the_controls_do_not():
    """The reduced engine at 960 Hz agrees with PyBullet at 960 Hz and 1000 solver
    iterations on both pairs; without btMultiBody's damping, or with the tangential and
    lateral coefficients swapped, it does not (~7 s, the PyBullet reference)."""
    from snake_bullet.sim.bullet_world import BulletWorld

    reduced = dataclasses.replace(CONVERGED, engine="reduced")
    with BulletWorld(15, physics=CONVERGED) as world:
        references = [simulate_primitive(world, s, t, 0.1) for s, t in PAIRS_15]
    for (shape, target), reference in zip(PAIRS_15, references, strict=True):
        assert _agrees(simulate(15, None, reduced, shape, target, 0.1), reference)
        undamped = simulate(15, None, reduced, shape, target, 0.1, damping=0.0)
        assert not _agrees(undamped, reference)
        swapped = simulate(15, None, _swapped(reduced), shape, target, 0.1)
        assert not _agrees(swapped, reference)
