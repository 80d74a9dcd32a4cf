"""The Body value (snake_bullet/sim/body.py): each refusal's exact line, the engine's own
check on the body, and the derived fields.  Written for the survivors of
``benchmarks/mutants.sh`` on the module (docs/reliability.md#mutation-testing)."""

from __future__ import annotations

import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig

REDUCED = PhysicsConfig(engine="reduced")
#: PyBullet's solver iterations at N = 60: 20 + 20 x (60 - 9) = 1,040 > 1,000.
TOO_LONG = (
    "a body of 60 units needs 1040 solver iterations per substep (solver_iterations 20 + "
    "20 per unit beyond 9), more than the 1000 that keep a step bounded work"
)


@pytest.mark.parametrize(
    ("fields", "line"),
    [
        ({"spec": "x"}, "spec: expected a UnitSpec, got 'x'"),
        ({"physics": {}}, "physics: expected a PhysicsConfig, got {}"),
        ({"units": 0}, "units: expected an integer >= 1, got 0"),
        ({"units": 60}, TOO_LONG),
    ],
    ids=["spec", "physics", "units", "pybullet-iterations"],
)
def test_each_refusal_is_its_exact_line(fields, line):
    """Mutations killed: the isinstance checks negated or dropped, every message argument
    replaced or re-cased, and the engine's ``check_body`` skipped (``is not None`` as
    ``is None``)."""
    with pytest.raises(ConfigError) as info:
        Body(**fields)
    assert str(info.value) == line


def test_the_engines_check_is_the_engines_own():
    """The reduced engine has no iteration bound: the same N is a body there."""
    assert Body(units=60, physics=REDUCED).units == 60


def test_links_engine_and_replace():
    """Mutations killed: ``units + 1`` as ``- 1`` or ``+ 2``, the engine property, and a
    replaced body not validated again."""
    body = Body(units=4, spec=UnitSpec())
    assert (body.links, body.engine) == (5, "pybullet")
    assert Body(units=2, physics=REDUCED).engine == "reduced"
    assert body.replace(units=5) == Body(units=5) and body.units == 4
    with pytest.raises(ConfigError) as info:
        body.replace(units=60)
    assert str(info.value) == TOO_LONG
