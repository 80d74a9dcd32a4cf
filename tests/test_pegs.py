"""Pegs in the continuous engines: a body swung into a peg is stopped at its surface and
deflected, on PyBullet and on MuJoCo, and the two engines agree among pegs on action
strings drawn from a seed (the measured disagreement is in docs/tasks.md#pegs)."""

from __future__ import annotations

import itertools
import math
import random

import pytest

from snake_bullet.robot.unit import UnitSpec
from snake_bullet.rollout import bouncing_gait, plan_targets, rollout
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import ENGINES, make_world
from snake_bullet.sim.mujoco_world import mjcf_text
from snake_bullet.sim.scene import FLAT, Peg, Scene

pytest.importorskip("mujoco", reason="the MuJoCo engine needs the mujoco extra")

#: The head swings to y ≈ −0.058 m on flat ground under the bouncing gait at N = 5: this
#: peg stands in that swing (its surface 0.08 m from the straight body's axis at start).
SWING_PEG = Peg(0.0, -0.1, 0.02)
#: Penetration allowed (m): Bullet keeps a ~1 mm margin outside, MuJoCo's soft contact
#: (time constant 2 dt) was measured < 0.1 mm inside; 2 mm is far below the 45 mm the
#: flat-ground path goes through the peg.
PENETRATION_TOL_M = 0.002
#: Head-position disagreement between the engines, as a fraction of PyBullet's head path
#: (measured on seeds 0-3 of :func:`_walk`: 0.00%, 0.52%, 1.75%, 2.57%).
AGREEMENT_TOL = 0.03
FIELD = Scene((SWING_PEG, Peg(-0.3, 0.1, 0.03), Peg(0.15, 0.12, 0.02)))


def _clearance(peg: Peg, link_poses: list[tuple[float, float, float]], half: float) -> float:
    """The least distance from the peg's axis to any link's axis segment (m)."""
    best = math.inf
    for x, y, yaw in link_poses:
        ux, uy = math.cos(yaw), math.sin(yaw)
        t = max(-half, min(half, (peg.x - x) * ux + (peg.y - y) * uy))
        best = min(best, math.hypot(peg.x - x - t * ux, peg.y - y - t * uy))
    return best


def _swing(engine: str, scene: Scene) -> tuple[float, tuple[float, float, float]]:
    spec = UnitSpec.from_urdf()
    with make_world(Body(spec, 5, PhysicsConfig(engine=engine)), scene) as world:
        least = math.inf
        for targets in plan_targets(5, bouncing_gait(40)):
            world.step(targets)
            least = min(least, _clearance(SWING_PEG, world.link_poses(), spec.link_length / 2))
        return least, world.head_pose()


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_a_body_swung_into_a_peg_stops_at_its_surface_and_is_deflected(engine):
    """Mutation: building no peg (or a peg without contacts) lets the body through."""
    contact = SWING_PEG.radius + UnitSpec.from_urdf().radius
    flat_clearance, flat_end = _swing(engine, FLAT)
    clearance, end = _swing(engine, Scene((SWING_PEG,)))
    assert flat_clearance < contact - 0.04  # on flat ground the body sweeps through it
    assert clearance >= contact - PENETRATION_TOL_M
    # Pushed off the peg (+y): the head ends ~0.1 m further to +y and ahead in +x.
    assert end[1] - flat_end[1] > 0.05 and end[0] > flat_end[0]


def _walk(seed: int, steps: int = 40) -> str:
    """A random head walk within ±25°: a hidden action string, drawn, not chosen."""
    rng, angle, out = random.Random(seed), 0, []
    for _ in range(steps):
        sign = rng.choice((1, -1))
        if abs(angle + sign) > 5:
            sign = -sign
        angle += sign
        out.append("+" if sign > 0 else "-")
    return "".join(out)


@pytest.mark.parametrize("seed", [1, 3])
def test_pybullet_and_mujoco_agree_among_pegs(seed):
    actions = _walk(seed)
    heads = {
        e: rollout(5, actions, physics=PhysicsConfig(engine=e), scene=FIELD)["head"]
        for e in ("pybullet", "mujoco")
    }
    a, b = heads["pybullet"], heads["mujoco"]
    path = sum(math.hypot(q[0] - p[0], q[1] - p[1]) for p, q in itertools.pairwise(a))
    gap = max(math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(a, b, strict=True))
    assert gap <= AGREEMENT_TOL * path


def test_a_flat_scene_generates_the_mjcf_of_before():
    spec, physics = UnitSpec.from_urdf(), PhysicsConfig(engine="mujoco")
    before = mjcf_text(spec, 5, physics, integrator="Euler")
    assert mjcf_text(spec, 5, physics, integrator="Euler", scene=FLAT) == before
    assert "peg_" not in before and 'contact="disable"' in before
    assert mjcf_text(spec, 5, physics, scene=FIELD).count('name="peg_') == 3


def test_the_records_say_which_engines_build_pegs():
    assert ENGINES["pybullet"].capabilities.obstacles
    assert ENGINES["mujoco"].capabilities.obstacles
    assert not ENGINES["reduced"].capabilities.obstacles
