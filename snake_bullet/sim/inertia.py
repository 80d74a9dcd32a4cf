"""The rigid-body facts of the PyBullet snake that every other engine must copy.

PyBullet is the reference formulation, and two of its defaults are not in the URDF:

* **Inertia.** ``loadURDF`` without ``URDF_USE_INERTIA_FROM_FILE`` ignores the URDF's
  inertia tensor and gives each link the box inertia of its collision compound's
  bounding box (``btCompoundShape::calculateLocalInertia``), with half extents
  ``L/2 + 3 mm`` and ``r + 3 mm``: 9.6% more yaw inertia than the URDF's solid cylinder
  at the default unit (the 3 mm are the collision margins; ``getDynamicsInfo`` matches
  this formula to 1e-11 at two link sizes).  ``BulletWorld`` loads without that flag, so its
  numbers, and the primitive caches filled from it, rest on this inertia.
* **Damping.** Every btMultiBody link, the base included, carries linear and angular
  damping 0.04, applied as ``-m v (k1 + k2 |v|)`` and ``-I w (k1 + k2 |w|)`` with
  ``k1 = k2 = 0.04`` (btMultiBody.cpp); the URDF never sets it.

docs/physics.md#engines measures what each costs when left out.
"""

from __future__ import annotations

from snake_bullet.errors import ConfigError, expected
from snake_bullet.robot.unit import UnitSpec

#: btMultiBody's default m_linearDamping = m_angularDamping (btMultiBody.cpp constructor).
BULLET_DAMPING = 0.04
#: Margin added to each half extent of the collision AABB whose box inertia PyBullet uses.
BULLET_AABB_MARGIN = 0.003
#: ``bullet``: the inertia PyBullet's BulletWorld simulates; ``urdf``: the URDF's solid cylinder.
INERTIAS = ("bullet", "urdf")


def link_inertia(spec: UnitSpec, inertia: str = "bullet") -> tuple[float, float, float]:
    """Principal inertia (axial x, transverse y, yaw z) of one link about its COM."""
    if inertia == "urdf":
        return spec.inertia_diagonal()
    if inertia != "bullet":
        raise ConfigError(expected("inertia", f"one of {INERTIAS}", inertia))
    lx = spec.link_length + 2 * BULLET_AABB_MARGIN
    lyz = 2 * spec.radius + 2 * BULLET_AABB_MARGIN
    m = spec.mass
    transverse = m / 12 * (lx * lx + lyz * lyz)
    return m / 12 * (2 * lyz * lyz), transverse, transverse
