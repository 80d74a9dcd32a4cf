"""The engine seam's table and helpers (snake_bullet/sim/engines.py), each at its exact
output: the help text, registration and its refusal, whether a record's libraries are
installed, the version line, the scene refusal with and without an engine that can, the
factory call, and the cost models.  The table is replaced where a text lists the engines,
so engines others register do not change it.  Written for the survivors of
``benchmarks/mutants.sh`` on the module (docs/reliability.md#mutation-testing)."""

from __future__ import annotations

from importlib import metadata

import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.sim import engines
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import (
    Capabilities,
    EngineRecord,
    _bullet_ms,
    check_scene,
    engine_help,
    engine_version,
    linear_cost,
    make_world,
    register,
    unregister,
)
from snake_bullet.sim.scene import Peg, Scene

PEGS = Scene((Peg(1.0, 1.0, 0.1),))


def _record(name: str, obstacles: bool = False, distributions=(), factory=None) -> EngineRecord:
    return EngineRecord(
        name=name,
        module=f"{name}_module",
        distributions=distributions,
        install_hint=f"pip install {name}",
        summary=f"the {name} engine",
        cost_ms=linear_cost(1.0, 0.0),
        capabilities=Capabilities(friction_laws=("coulomb",), obstacles=obstacles),
        factory=factory or (lambda *args: args),
    )


@pytest.fixture
def table(monkeypatch):
    """An empty engine table in place of the real one."""
    monkeypatch.setattr(engines, "ENGINES", {})
    return engines.ENGINES


def test_the_help_text_lists_the_records_the_first_as_default(table):
    """Mutations killed: each literal of the text, the join, and the default mark on another
    record than the first (``i == 0`` negated, ``== 1``, ``and False``, ``or True``)."""
    register(_record("a"))
    register(_record("b"))
    assert engine_help() == "physics engine: a (default): the a engine; b: the b engine"


def test_register_refuses_a_name_twice_unless_replacing_and_unregister_forgets(table):
    """Mutations killed: ``not replace and ...`` as ``replace and ...``, the refusal's line,
    and ``ENGINES.pop(name, None)`` as ``pop(name)`` (an unknown name raised)."""
    first = register(_record("a"))
    with pytest.raises(ConfigError) as info:
        register(_record("a"))
    assert str(info.value) == "engine 'a' is already registered"
    second = register(_record("a", obstacles=True), replace=True)
    assert table == {"a": second} and second is not first
    unregister("a")
    unregister("a")  # an unknown name is no error
    assert table == {}


def test_installed_asks_for_every_library():
    """Mutations killed: ``find_spec(name) is not None`` negated or asked for None, and
    ``all(...)`` of None."""
    assert _record("x", distributions=("numpy", "numba")).installed()
    assert not _record("x", distributions=("numpy", "no_such_library_here")).installed()
    assert _record("x").installed()


def test_the_version_line_names_each_library():
    """Mutation killed: the ``", "`` join re-spelled."""
    expected = f"numba {metadata.version('numba')}, numpy {metadata.version('numpy')}"
    assert engine_version(PhysicsConfig(engine="reduced")) == expected


def test_a_scene_refusal_names_the_engines_that_can_or_none(table):
    """Mutations killed: the list of able engines or the alternative replaced, its branch
    forced either way, and each literal of both alternatives."""
    register(_record("flat"))
    with pytest.raises(ConfigError) as info:
        check_scene("flat", PEGS)
    none_line = (
        "engine 'flat' has no contacts beyond the flat ground, so it cannot simulate "
        "a scene with 1 peg(s); no engine models them yet"
    )
    assert str(info.value) == none_line
    register(_record("p", obstacles=True))
    register(_record("q", obstacles=True))
    with pytest.raises(ConfigError) as info:
        check_scene("flat", PEGS)
    assert str(info.value) == none_line.replace("no engine models them yet", "use --engine p or q")
    check_scene("p", PEGS)  # an engine with obstacles builds it
    check_scene("flat", Scene())  # and every engine builds flat ground


def test_make_world_hands_the_factory_the_body_scene_pose_and_shape(monkeypatch):
    """Mutation killed: the scene replaced by None on its way to the factory."""
    calls = []
    record = _record("capture", obstacles=True, factory=lambda *args: calls.append(args))
    monkeypatch.setitem(engines.ENGINES, "capture", record)
    body = Body(units=3, physics=PhysicsConfig(engine="capture"))
    make_world(body, PEGS, (1.0, 2.0, 0.5), (5.0, 0.0, -5.0))
    assert calls == [(body, PEGS, (1.0, 2.0, 0.5), (5.0, 0.0, -5.0))]


def test_the_cost_models_exactly():
    """PyBullet: 36 ms up to N = 9, x1.25 per unit beyond, scaled with the rate; a linear
    model: a fixed part plus a part per link (N + 1), scaled with the rate.  Mutations
    killed: each constant and operator of both."""
    assert _bullet_ms(9, 240.0) == 36.0
    assert _bullet_ms(5, 480.0) == 72.0
    assert _bullet_ms(11, 240.0) == 36.0 * 1.25**2
    assert _bullet_ms(11, 120.0) == 36.0 * 1.25**2 / 2
    cost = linear_cost(2.0, 0.5)
    assert cost(3, 240.0) == 4.0
    assert cost(3, 120.0) == 2.0
    assert cost(5, 480.0) == 10.0
