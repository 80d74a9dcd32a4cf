"""The body the physics simulates: one unit, how many of them, and the physics that moves them.

One frozen value, validated once when it is made, handed in this one order to the world
factory (:func:`snake_bullet.sim.engines.make_world`), the primitive cache and the
backends, so none of them re-checks N or re-derives the unit.  The engine's own limits
on a body (PyBullet's solver iterations grow with N) are checked here too, through its
capability record, so an infeasible body is refused before any graph, key or URDF.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from snake_bullet.errors import ConfigError, expected
from snake_bullet.robot.generator import validate_units
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.config import PhysicsConfig


@dataclass(frozen=True)
class Body:
    """``units`` copies of ``spec`` in a chain, simulated with ``physics``."""

    spec: UnitSpec = dataclasses.field(default_factory=UnitSpec)
    units: int = 9
    physics: PhysicsConfig = dataclasses.field(default_factory=PhysicsConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.spec, UnitSpec):
            raise ConfigError(expected("spec", "a UnitSpec", self.spec))
        if not isinstance(self.physics, PhysicsConfig):
            raise ConfigError(expected("physics", "a PhysicsConfig", self.physics))
        validate_units(self.units)
        from snake_bullet.sim.engines import engine_record

        check = engine_record(self.physics.engine).check_body
        if check is not None:
            check(self)

    @property
    def links(self) -> int:
        return self.units + 1

    @property
    def engine(self) -> str:
        return self.physics.engine

    def replace(self, **changes: Any) -> Body:
        """This body with some fields changed (validated again: it is a new body)."""
        return dataclasses.replace(self, **changes)
