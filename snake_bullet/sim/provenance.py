"""What made a result: the engine, its library versions and the physics that decide it.

Every output that carries numbers (``rollout --json``, a run's ``summary.json``, a sweep's
cell records) records :func:`provenance` beside them, so a reader can tell which engine,
which release of its library and which settings produced them without the command
line that did.  These are the facts the primitive-cache key hashes too
(:func:`snake_bullet.cache.memo.physics_key`).  This module is no part of a simulation
(nothing there imports it), so editing it never changes the cache key.
"""

from __future__ import annotations

from typing import Any

from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import engine_version


def provenance(physics: PhysicsConfig) -> dict[str, Any]:
    """``engine``, ``engine_version`` (e.g. ``pybullet 3.2.7``) and ``physics`` (every
    field of :class:`PhysicsConfig`), as JSON-ready values."""
    return {
        "engine": physics.engine,
        "engine_version": engine_version(physics),
        "physics": physics.as_dict(),
    }
