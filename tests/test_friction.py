"""A uniform rescale of both friction coefficients, checked exactly.

The ``coulomb`` law is ``F = clip(-m v / τ, ±μ m g)`` per link axis
(docs/physics.md#uniform-rescale-of-both-coefficients). Multiplying both μ by k
therefore leaves a force below its cap unchanged, multiplies a force at its cap by
k, and, once no axis is ever capped, leaves the whole motion unchanged. With k = 2
all three hold bit for bit (scaling by a power of two is exact in floating point).

Mutations tried, each failing a test here:
- the viscous gain scaled with μ (``m * mu / τ`` instead of ``m / τ``): the slow
  forces differ and the uncapped motions at k = 100 and 200 differ;
- the clip removed: the fast forces no longer scale with k, and the default-scale
  motion no longer changes with k;
- the tangential cap computed from ``mu_lateral``: the capped force has the wrong
  magnitude.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import pytest

from snake_bullet.rollout import bouncing_gait, rollout
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.friction import CoulombFriction

MASS = 0.5
#: (yaw of the link's x axis, world velocity) per link of a 3-link body.
SLOW = [(0.0, (1e-4, -2e-4)), (0.7, (-3e-4, 1e-4)), (-2.5, (2e-4, 2e-4))]
FAST = [(0.0, (50.0, -40.0)), (0.7, (-45.0, 60.0)), (-2.5, (70.0, 30.0))]
#: Fast along the link, slow across it: the default regime (tangential capped, lateral
#: viscous), with the links along the world x axis so the two axes are x and y.
MIXED = [(0.0, (5.0, 1e-3)), (0.0, (-5.0, -2e-3)), (0.0, (4.0, 0.0))]


class _Recorder:
    """Stands in for the four pybullet calls of ``CoulombFriction.apply``."""

    def __init__(self, links: list[tuple[float, tuple[float, float]]]) -> None:
        self.links = links
        self.forces: list[tuple[float, float, float]] = []

    def _state(self, i: int) -> tuple[Any, Any, Any]:
        yaw, (vx, vy) = self.links[i]
        orn = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        return (float(i), 0.0, 0.03), orn, (vx, vy, 0.0)

    def base_pose(self, body: int, cid: int) -> tuple[Any, Any]:
        pos, orn, _ = self._state(0)
        return pos, orn

    def base_velocity(self, body: int, cid: int) -> tuple[Any, Any]:
        return self._state(0)[2], (0.0, 0.0, 0.0)

    def link_states(self, body: int, links: list[int], *args: int) -> list[tuple[Any, ...]]:
        out = []
        for link in links:
            pos, orn, vel = self._state(link + 1)
            out.append((pos, orn, None, None, None, None, vel))
        return out

    def apply_force(self, body: int, link: int, force: Any, *args: Any) -> None:
        self.forces.append(tuple(force))


class _Client:
    _client = 0

    def changeDynamics(self, *args: Any, **kwargs: Any) -> None:
        return None


def _forces(physics: PhysicsConfig, links: list[tuple[float, tuple[float, float]]]) -> list:
    friction = CoulombFriction(physics)
    friction.configure(_Client(), 0, 1, len(links), [MASS] * len(links))
    recorder = _Recorder(links)
    friction._calls = (
        recorder.base_pose,
        recorder.base_velocity,
        recorder.link_states,
        recorder.apply_force,
    )
    friction.apply()
    return recorder.forces


def _scaled(k: float, base: PhysicsConfig | None = None) -> PhysicsConfig:
    base = base or PhysicsConfig()
    return replace(base, mu_tangential=k * base.mu_tangential, mu_lateral=k * base.mu_lateral)


def test_below_the_caps_a_uniform_rescale_changes_no_force():
    one, two = _forces(_scaled(1.0), SLOW), _forces(_scaled(2.0), SLOW)
    assert one == two
    assert all(f != (0.0, 0.0, 0.0) for f in one)  # the slow links do feel friction


def test_at_the_caps_a_uniform_rescale_scales_every_force_by_k():
    one, two = _forces(_scaled(1.0), FAST), _forces(_scaled(2.0), FAST)
    assert two == [(2 * fx, 2 * fy, 2 * fz) for fx, fy, fz in one]
    g = PhysicsConfig().gravity
    # Each force is the full Coulomb force: μ m g on each link axis.
    p = PhysicsConfig()
    cap = math.hypot(p.mu_tangential * MASS * g, p.mu_lateral * MASS * g)
    assert [math.hypot(fx, fy) for fx, fy, _ in one] == pytest.approx([cap] * 3, rel=1e-12)


def test_in_the_default_regime_only_the_capped_axis_scales():
    p = PhysicsConfig()
    one, two = _forces(_scaled(1.0), MIXED), _forces(_scaled(2.0), MIXED)
    g = p.gravity
    for (fx1, fy1, _), (fx2, fy2, _), (_, (vx, vy)) in zip(one, two, MIXED, strict=True):
        assert fx1 == -math.copysign(p.mu_tangential * MASS * g, vx)  # capped along the link
        assert fx2 == 2 * fx1
        assert fy1 == fy2 == -MASS / p.coulomb_time_constant * vy  # viscous across it


def test_once_no_axis_is_capped_the_motion_no_longer_depends_on_k():
    """At k = 100 and 200 the tangential cap is 1.6 and 3.3 m/s, above every slip speed
    (table K: 0 % at the cap), so the two rollouts are bit-identical. At the default
    scale the tangential axis is capped, and doubling k changes the motion: by 0.023 m
    of the 0.049 m that N = 5 travels in 20 bouncing steps (measured)."""
    units, actions = 5, bouncing_gait(20)
    heads = {
        k: rollout(units, actions, physics=_scaled(k))["head"] for k in (1.0, 2.0, 100.0, 200.0)
    }
    assert heads[100.0] == heads[200.0]
    moved = math.dist(heads[1.0][-1][:2], heads[2.0][-1][:2])
    assert moved > 0.01, moved
