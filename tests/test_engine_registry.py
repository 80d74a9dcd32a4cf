"""The engine registry: a toy engine registered from inside a test, with no other file
edited, runs a rollout, a cache fill and a short cached training; the CLI's choices, the
cost model, the cache key and the refusals all come from the records."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path

import pytest
import toy_engine

from snake_bullet.cache.cost import primitive_ms
from snake_bullet.cache.fill import check_worker_start
from snake_bullet.cache.memo import PrimitiveCache, simulation_sources
from snake_bullet.errors import ConfigError
from snake_bullet.rollout import rollout
from snake_bullet.sim import engines
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from snake_bullet.sim.engines import (
    ENGINES,
    Capabilities,
    EngineRecord,
    engine_help,
    linear_cost,
    make_world,
    register,
    unregister,
)
from snake_bullet.sim.scene import Peg, Scene
from training.cli import main

TOY = "toy"


def _toy_factory(body, scene, pose, shape_deg):  # type: ignore[no-untyped-def]
    return toy_engine.ToyWorld(body.units, body.spec, body.physics, pose, shape_deg)


@pytest.fixture
def toy() -> Iterator[EngineRecord]:
    record = register(
        EngineRecord(
            name=TOY,
            module="toy_engine",
            distributions=(),
            install_hint="it is in tests/",
            summary="a kinematic toy for the registry test",
            cost_ms=linear_cost(0.001, 0.0),
            capabilities=Capabilities(friction_laws=("coulomb",), obstacles=True),
            factory=_toy_factory,
        )
    )
    toy_engine.BUILT.clear()
    # The parent's worker check is remembered per Body for the process: forget it, so a
    # second run of these tests in one process (mutmut's stats, then clean, run) builds
    # the toy world the training test counts.
    check_worker_start.cache_clear()
    yield record
    unregister(TOY)


def test_a_toy_engine_registered_in_a_test_runs_a_rollout(toy):
    physics = PhysicsConfig(engine=TOY)
    result = rollout(3, "++-", physics=physics)
    assert len(toy_engine.BUILT) == 1 and toy_engine.BUILT[0].closed  # built by the seam
    assert toy_engine.BUILT[0].steps == 3
    # The toy's motion, exactly: 5° of change at the first step is 5 cm forward.
    assert result["head"][1][0] == pytest.approx(0.05, abs=1e-12)
    assert result["joints"][-1] == [5.0, 10.0, 5.0]


def test_a_toy_engine_fills_a_cache_and_trains_through_the_cli(toy, tmp_path, capsys):
    cache = tmp_path / "cache"
    fill = ["cache", "fill", "--units", "3", "--engine", TOY, "--jobs", "1"]
    assert main([*fill, "--cache-dir", str(cache)]) == 0
    files = list(cache.glob("primitives-N3-*.sbc"))
    assert len(files) == 1
    filled = PrimitiveCache(Body(units=3, physics=PhysicsConfig(engine=TOY)), cache)
    assert len(filled) > 0 and filled.misses == 0
    filled.close()
    assert len(toy_engine.BUILT) == 1 and toy_engine.BUILT[0].steps == 39  # one per couple
    toy_engine.BUILT.clear()
    out = tmp_path / "run"
    train = ["train", "--units", "3", "--past", "2", "--trials", "30", "--engine", TOY]
    assert main([*train, "--jobs", "1", "--out", str(out), "--cache-dir", str(cache)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 30
    # Every primitive came from the filled cache: the training stepped no world (its
    # feasibility check builds one, unstepped, to refuse up front what a worker would).
    assert toy_engine.BUILT and all(w.steps == 0 and w.closed for w in toy_engine.BUILT)
    assert "toy" in (out / "config.toml").read_text()
    capsys.readouterr()


def test_the_records_decide_choices_help_cost_and_key(toy, tmp_path):
    assert TOY in engine_help() and "kinematic toy" in engine_help()
    assert primitive_ms(9, PhysicsConfig(engine=TOY)) == pytest.approx(0.001)
    sources = simulation_sources(PhysicsConfig(engine=TOY))
    assert Path(toy_engine.__file__).resolve() == sources[0].resolve()  # hashed into the key
    body = Body(units=3, physics=PhysicsConfig(engine=TOY))
    with make_world(body, Scene((Peg(1.0, 1.0, 0.1),))) as world:  # it claims obstacles
        assert world.head_pose() == (0.0, 0.0, 0.0)


def test_an_unknown_engine_is_one_line_listing_the_known_ones(capsys):
    with pytest.raises(ConfigError, match=r"^engine: expected one of pybullet, mujoco, reduced"):
        PhysicsConfig(engine="bogus")
    with pytest.raises(SystemExit) as info:
        main(["rollout", "--units", "3", "--actions", "+", "--engine", "bogus"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pybullet" in err and "reduced" in err


@pytest.mark.parametrize("engine", ["reduced"])
def test_an_engine_without_obstacles_refuses_a_scene_by_its_record(engine):
    """Mutation: ``check_scene`` returning early for every engine fails this."""
    body = Body(units=3, physics=PhysicsConfig(engine=engine))
    refusal = rf"engine '{engine}' has no contacts beyond.*use --engine pybullet or mujoco$"
    with pytest.raises(ConfigError, match=refusal):
        make_world(body, Scene((Peg(2.0, 0.0, 0.05),)))


def test_friction_a_record_lacks_is_refused_naming_the_engines_that_have_it():
    with pytest.raises(ConfigError, match=r"^friction: engine 'reduced' models 'coulomb' only"):
        PhysicsConfig(engine="reduced", friction="native")
    with pytest.raises(ConfigError, match="use --engine pybullet"):
        PhysicsConfig(engine="mujoco", friction="native")


def test_every_builtin_record_is_complete():
    for name, record in ENGINES.items():
        assert record.name == name and record.module.startswith("snake_bullet.sim.")
        assert record.distributions and record.install_hint and record.summary
        assert math.isfinite(record.cost_ms(9, 240.0)) and record.cost_ms(9, 240.0) > 0
        assert record.capabilities.friction_laws
    assert engines.engine_names()[0] == "pybullet"  # the default comes first
