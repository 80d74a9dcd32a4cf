"""Physical parameters of a simulation, validated once, hashed by the primitive cache.

Defaults come from the convergence study in ``docs/physics.md``: the
rotation-invariant ``coulomb`` friction at μ_t/μ_l = 0.2/20 (ratio 100: at ratio 10 the
paper's task is never learned, docs/physics.md#ratio-10-is-not-learned; the
coefficients are scaled up so the body comes to rest within each step), 240 Hz,
20 solver iterations for bodies of up to 9 units and 20 more per further unit, and a
0.3 s cosine move followed by a 0.2 s hold in each 0.5 s control step.

Why the iterations grow with the body: the joint servos are constraints of Bullet's
iterative (projected Gauss-Seidel) solver, and a correction travels about one link per
iteration.  With a fixed 20 iterations a body of 11 or more units has not converged by
the end of the step: it still drifts ~1 mm and ~0.1° after the step at N = 11, and
1 cm and 1° at N = 15, so steps stop being independent rigid motions (docs/cache.md,
``benchmarks/validity.py``).  Up to 9 units the count is unchanged, so the paper runs
are bit-identical.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from snake_bullet.errors import ConfigError, expected

FRICTION_MODELS = ("coulomb", "native")
#: Bodies up to this many units use ``solver_iterations`` as given; each further unit adds
#: ``solver_iterations_per_unit`` (the paper's snake has 9).
SOLVER_BASE_UNITS = 9

#: Upper limits that keep one simulated control step bounded work.  At the measured
#: ~8,500 substeps per CPU second (N = 9, docs/physics.md#table-s-simulation-speed),
#: 10,000 substeps are about 1.2 CPU-s per step, so filling the 4,108 primitives of
#: N = 9 takes about 1.4 CPU-hours: already far past any setting the study needs
#: (table C converges by 960 Hz).  ``hz = 1e9`` would take years per step.
MAX_HZ = 10_000.0
MAX_SOLVER_ITERATIONS = 1_000
MAX_SUBSTEPS = 10_000


def require_positive(name: str, value: object) -> None:
    """Refuse anything but a finite number > 0 (bools are not numbers here)."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ConfigError(expected(name, "a finite number > 0", value))


@dataclass(frozen=True)
class PhysicsConfig:
    """Everything that changes the motion of the snake for a given URDF."""

    #: Which engine simulates: a name of :data:`snake_bullet.sim.engines.ENGINES`,
    #: ``pybullet`` (default), ``mujoco`` or ``reduced`` (docs/physics.md#engines).
    engine: str = "pybullet"
    #: ``coulomb``: explicit per-link anisotropic Coulomb forces in each link's own
    #: frame (rotation invariant, the default); ``native``: PyBullet's
    #: ``anisotropicFriction`` (depends on world heading: docs/physics.md, table R).
    friction: str = "coulomb"
    #: Friction coefficient along the link axis.
    mu_tangential: float = 0.2
    #: Friction coefficient across the link axis (must exceed the tangential one).
    mu_lateral: float = 20.0
    #: Physics rate (substeps per second).
    hz: float = 240.0
    #: Constraint-solver iterations per substep for a body of up to ``SOLVER_BASE_UNITS``.
    solver_iterations: int = 20
    #: Extra iterations for every unit beyond ``SOLVER_BASE_UNITS`` (see the module doc);
    #: 0 keeps the count fixed.
    solver_iterations_per_unit: int = 20
    #: Control step (s): one head action per step.
    control_dt: float = 0.5
    #: Duration of the smooth move to the new target; the joints hold for the rest.
    move_duration: float = 0.3
    #: Settling time after a reset, joints held, before the first step (s).
    settle_duration: float = 0.1
    #: Gravity (m/s²).
    gravity: float = 9.81
    #: PyBullet POSITION_CONTROL gains for the PD joint servo.
    position_gain: float = 1.0
    velocity_gain: float = 1.0
    #: Stiction time constant of the ``coulomb`` model (s): below the Coulomb cap the
    #: force cancels a link's sliding velocity over this time.  A physical constant,
    #: not a number of substeps, so the friction law does not change with ``hz``.
    coulomb_time_constant: float = 1.0 / 120.0

    def __post_init__(self) -> None:
        # The engines are the seam's records (snake_bullet/sim/engines.py), which import
        # this module: looked up at validation time, so a registered engine is known here.
        from snake_bullet.sim.engines import ENGINES, engine_record

        if not isinstance(self.engine, str):
            raise ConfigError(expected("engine", "an engine name", self.engine))
        record = engine_record(self.engine)
        if self.friction not in FRICTION_MODELS:
            raise ConfigError(expected("friction", f"one of {FRICTION_MODELS}", self.friction))
        laws = record.capabilities.friction_laws
        if self.friction not in laws:
            able = [
                r.name for r in ENGINES.values() if self.friction in r.capabilities.friction_laws
            ]
            raise ConfigError(
                f"friction: engine {self.engine!r} models {' and '.join(map(repr, laws))} only, "
                f"got {self.friction!r}; use --engine {' or '.join(able)}"
            )
        for name in (
            "mu_tangential",
            "mu_lateral",
            "hz",
            "control_dt",
            "move_duration",
            "gravity",
            "position_gain",
            "coulomb_time_constant",
        ):
            require_positive(name, getattr(self, name))
        for name in ("settle_duration", "velocity_gain"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or value < 0
            ):
                raise ConfigError(expected(name, "a finite number >= 0", value))
        if (
            isinstance(self.solver_iterations, bool)
            or not isinstance(self.solver_iterations, int)
            or self.solver_iterations < 1
        ):
            raise ConfigError(
                expected("solver_iterations", "an integer >= 1", self.solver_iterations)
            )
        if self.hz > MAX_HZ:
            raise ConfigError(expected("hz", f"<= {MAX_HZ:g} substeps per second", self.hz))
        if self.solver_iterations > MAX_SOLVER_ITERATIONS:
            raise ConfigError(
                expected(
                    "solver_iterations",
                    f"an integer <= {MAX_SOLVER_ITERATIONS}",
                    self.solver_iterations,
                )
            )
        for name in ("control_dt", "settle_duration"):
            seconds = getattr(self, name)
            if seconds * self.hz > MAX_SUBSTEPS:
                raise ConfigError(
                    expected(
                        name,
                        f"<= {MAX_SUBSTEPS} substeps = {MAX_SUBSTEPS / self.hz:g} s at "
                        f"hz = {self.hz:g}",
                        seconds,
                    )
                )
        extra = self.solver_iterations_per_unit
        if (
            isinstance(extra, bool)
            or not isinstance(extra, int)
            or not 0 <= extra <= MAX_SOLVER_ITERATIONS
        ):
            raise ConfigError(
                expected(
                    "solver_iterations_per_unit",
                    f"an integer in 0..{MAX_SOLVER_ITERATIONS}",
                    extra,
                )
            )
        if self.mu_lateral <= self.mu_tangential:
            raise ConfigError(
                expected("mu_lateral", f"> mu_tangential = {self.mu_tangential}", self.mu_lateral)
            )
        if self.move_duration > self.control_dt:
            raise ConfigError(
                expected(
                    "move_duration", f"<= control_dt = {self.control_dt} s", self.move_duration
                )
            )
        if self.coulomb_time_constant < self.dt:
            raise ConfigError(
                expected(
                    "coulomb_time_constant",
                    f">= one substep ({self.dt:g} s) for a stable explicit force",
                    self.coulomb_time_constant,
                )
            )
        if self.substeps_per_control < 1:
            raise ConfigError(
                expected("hz", f">= {1 / self.control_dt:g} (one substep per step)", self.hz)
            )

    @property
    def dt(self) -> float:
        return 1.0 / self.hz

    @property
    def substeps_per_control(self) -> int:
        return round(self.control_dt * self.hz)

    def iterations_for(self, units: int) -> int:
        """Solver iterations per substep for a body of ``units`` units."""
        extra = max(0, units - SOLVER_BASE_UNITS) * self.solver_iterations_per_unit
        total = self.solver_iterations + extra
        if total > MAX_SOLVER_ITERATIONS:
            raise ConfigError(
                f"a body of {units} units needs {total} solver iterations per substep "
                f"(solver_iterations {self.solver_iterations} + "
                f"{self.solver_iterations_per_unit} per unit beyond {SOLVER_BASE_UNITS}), "
                f"more than the {MAX_SOLVER_ITERATIONS} that keep a step bounded work"
            )
        return total

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
