"""Every engine built through the seam (``snake_bullet.sim.engines.make_world``) starts in
the pose and the shape it was given, before any reset.

The only production caller that passes a shape resets the world at every trial, which
hid a seam that dropped ``shape_deg`` for one engine (the world then started straight).

Exactness: construction places the body and then holds it for the settle phase
(``physics.settle_duration``).  MuJoCo and the reduced engine hold it exactly (measured:
every difference 0.0).  PyBullet's solver moves it a little while it settles (measured at
this pose and shape: 6e-10 m, 6e-9 rad of heading and 3.5e-7° at the joints); the bounds
below are about ten times (heading and joints) to twenty times (position) those, orders of
magnitude below what a lost pose or shape would give (centimetres, degrees).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math

import pytest

from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import ENGINES, make_world

POSE = (0.7, -0.4, math.radians(30.0))
SHAPE = (20.0, -10.0, 5.0)

#: Engine -> (position m, heading rad, joint °) by which the settle phase may move the body.
SETTLE_BOUND = {
    "pybullet": (1e-8, 1e-7, 1e-5),
    "mujoco": (0.0, 0.0, 0.0),
    "reduced": (0.0, 0.0, 0.0),
}


def _engines() -> list[str]:
    """Every registered engine: a bound must be stated for each (a new engine fails here
    until it is measured)."""
    return sorted(ENGINES)


@pytest.mark.parametrize("engine", _engines())
def test_an_engine_starts_in_the_pose_and_shape_it_was_given(engine):
    """Mutation caught: the MuJoCo world's constructor dropping ``shape_deg``
    (``self.reset(pose)``: it starts straight) fails the MuJoCo case; dropping the pose
    fails each engine's case."""
    if engine == "mujoco" and importlib.util.find_spec("mujoco") is None:
        pytest.skip("the mujoco extra is not installed")
    assert engine in SETTLE_BOUND, f"measure and state the settle bound of engine {engine!r}"
    position, heading, joint = SETTLE_BOUND[engine]
    body = Body(units=len(SHAPE), physics=PhysicsConfig(engine=engine))
    with make_world(body, pose=POSE, shape_deg=SHAPE) as world:
        x, y, yaw = world.head_pose()
        angles = world.joint_angles_deg()
    assert abs(x - POSE[0]) <= position and abs(y - POSE[1]) <= position
    assert abs(yaw - POSE[2]) <= heading
    assert len(angles) == len(SHAPE)
    assert all(abs(a - s) <= joint for a, s in zip(angles, SHAPE, strict=True))


@pytest.mark.parametrize("engine", _engines())
def test_an_engine_is_built_with_the_bodys_own_unit_and_physics(engine):
    """A heavier unit and a slower settle than the defaults reach the world as given.
    Mutations caught: the factory passing None for the spec or the physics (the world
    then takes the defaults)."""
    if engine == "mujoco" and importlib.util.find_spec("mujoco") is None:
        pytest.skip("the mujoco extra is not installed")
    spec = dataclasses.replace(UnitSpec(), mass=0.75)
    physics = PhysicsConfig(engine=engine, settle_duration=0.2)
    body = Body(units=2, spec=spec, physics=physics)
    with make_world(body) as world:
        assert (world.units, world.spec, world.physics) == (2, spec, physics)
