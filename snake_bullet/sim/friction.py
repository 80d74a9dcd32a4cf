"""Per-link anisotropic friction models, selected by name.

``coulomb`` (default) is the Yamauchi-style model of the paper: the ground
contact carries no friction, and every substep each link gets a force in its
*own* tangential/lateral frame.  Per axis it is the force that would cancel
that velocity component within ``coulomb_time_constant``, clipped to
±μ·m·g (a smooth ``tanh`` law is too stiff for an explicit force at these substeps:
the derivation is in docs/physics.md#why-a-capped-viscous-law-not-tanh).  It
depends only on link-frame quantities, so the motion is exactly rotation invariant.

``native`` is PyBullet's ``anisotropicFriction``; its friction directions come
from the contact normal alone, so the result depends on the world heading.
Kept as an option because users compare against it.
"""

from __future__ import annotations

from typing import Any, Protocol

from snake_bullet.errors import ConfigError, expected
from snake_bullet.sim.client import pybullet
from snake_bullet.sim.config import PhysicsConfig


class FrictionModel(Protocol):
    def configure(
        self, client: Any, body: int, plane: int, n_links: int, masses: list[float]
    ) -> None: ...

    def apply(self) -> None:
        """Called once before every substep."""


class NativeFriction:
    """PyBullet's contact friction scaled per link-frame axis (x is the link axis)."""

    def __init__(self, physics: PhysicsConfig) -> None:
        self._physics = physics

    def configure(
        self, client: Any, body: int, plane: int, n_links: int, masses: list[float]
    ) -> None:
        ratio = self._physics.mu_tangential / self._physics.mu_lateral
        client.changeDynamics(
            plane, -1, lateralFriction=1.0, spinningFriction=0.0, rollingFriction=0.0
        )
        for link in range(-1, n_links - 1):
            client.changeDynamics(
                body,
                link,
                lateralFriction=self._physics.mu_lateral,
                anisotropicFriction=[ratio, 1.0, 1.0],
                spinningFriction=0.0,
                rollingFriction=0.0,
            )

    def apply(self) -> None:
        return None


class CoulombFriction:
    """Explicit, velocity-capped anisotropic Coulomb force on each link's centre of mass."""

    def __init__(self, physics: PhysicsConfig) -> None:
        self._physics = physics
        self._calls: tuple[Any, ...] = ()

    def configure(
        self, client: Any, body: int, plane: int, n_links: int, masses: list[float]
    ) -> None:
        for link in range(-1, n_links - 1):
            client.changeDynamics(
                body, link, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0
            )
        client.changeDynamics(
            plane, -1, lateralFriction=0.0, spinningFriction=0.0, rollingFriction=0.0
        )
        p = self._physics
        g = p.gravity
        # Per link: (link index, velocity→force gain, tangential cap, lateral cap).
        self._links = [
            (link, m / p.coulomb_time_constant, p.mu_tangential * m * g, p.mu_lateral * m * g)
            for link, m in zip(range(-1, n_links - 1), masses, strict=True)
        ]
        self._body = body
        self._child_indices = list(range(n_links - 1))
        # The raw pybullet functions with the client id passed positionally: a
        # BulletClient attribute is a functools.partial with a keyword merge on every
        # call, and apply() makes N + 3 calls per substep (benchmarks/sim_speed.py).
        self._cid = client._client
        self._calls = (
            pybullet.getBasePositionAndOrientation,
            pybullet.getBaseVelocity,
            pybullet.getLinkStates,
            pybullet.applyExternalForce,
        )

    def apply(self) -> None:
        base_pose, base_velocity, link_states, apply_force = self._calls
        body, cid = self._body, self._cid
        world = pybullet.WORLD_FRAME
        com, orn = base_pose(body, cid)
        frames = [(com, orn, base_velocity(body, cid)[0])]
        # getLinkStates(body, links, computeLinkVelocity, computeForwardKinematics, client)
        frames += [(s[0], s[1], s[6]) for s in link_states(body, self._child_indices, 1, 0, cid)]
        for (link, gain, cap_t, cap_n), (pos, (qx, qy, qz, qw), (vx, vy, _vz)) in zip(
            self._links, frames, strict=True
        ):
            # Link x axis in the world, projected on the ground plane.
            tx = 1.0 - 2.0 * (qy * qy + qz * qz)
            ty = 2.0 * (qx * qy + qw * qz)
            norm = (tx * tx + ty * ty) ** 0.5
            tx /= norm
            ty /= norm
            ft = -gain * (vx * tx + vy * ty)
            fn = -gain * (vy * tx - vx * ty)
            ft = cap_t if ft > cap_t else -cap_t if ft < -cap_t else ft
            fn = cap_n if fn > cap_n else -cap_n if fn < -cap_n else fn
            apply_force(body, link, (ft * tx - fn * ty, ft * ty + fn * tx, 0.0), pos, world, cid)


def make_friction(physics: PhysicsConfig) -> FrictionModel:
    """The friction model named by ``physics.friction``."""
    models: dict[str, type[CoulombFriction] | type[NativeFriction]] = {
        "coulomb": CoulombFriction,
        "native": NativeFriction,
    }
    try:
        return models[physics.friction](physics)
    except KeyError:
        raise ConfigError(
            expected("friction", f"one of {sorted(models)}", physics.friction)
        ) from None
