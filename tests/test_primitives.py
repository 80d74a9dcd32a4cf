"""The primitive memo on real PyBullet physics, kept small (N = 2 or 3, a few primitives).

Persistence, the physics key, corruption recovery, validity refusals, parallel
fill, and the cache against the continuous full simulation.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from snake_bullet.backends import CachedBackend, FullBackend, make_backend, reachable_pairs
from snake_bullet.errors import CacheError
from snake_bullet.physics import PhysicsConfig
from snake_bullet.poses import compose
from snake_bullet.primitives import PrimitiveCache, fill, physics_key, simulate_primitive
from snake_bullet.propagation import ShapeGraph
from snake_bullet.unit import UnitSpec
from snake_bullet.world import World

ACTIONS, LIMIT = (-5, 5), 25
PHYSICS = PhysicsConfig()


@pytest.fixture(scope="module")
def spec() -> UnitSpec:
    return UnitSpec.from_urdf()


def _pairs(units: int, count: int | None = None):
    pairs = reachable_pairs(ShapeGraph((0,) * units, ACTIONS, LIMIT))
    return pairs if count is None else pairs[:count]


def _cache(spec, tmp_path, units=2, physics=PHYSICS, **kwargs) -> PrimitiveCache:
    messages = kwargs.pop("messages", None)
    notify = messages.append if messages is not None else None
    return PrimitiveCache(spec, units, physics, tmp_path, notify=notify, **kwargs)


def test_reachable_pairs():
    pairs = _pairs(3)
    assert len(pairs) == 78 == len(set(pairs))
    for shape, target in pairs:
        assert len(shape) == len(target) == 3
        assert abs(target[0] - shape[0]) == 5  # the head action
        assert all(abs(t - s) in (0, 5) for s, t in zip(shape[1:], target[1:], strict=True))
        assert all(abs(a) <= LIMIT for a in target)


# -- persistence ---------------------------------------------------------------------------------
def test_miss_simulate_save_reload(spec, tmp_path):
    cache = _cache(spec, tmp_path)
    assert len(cache) == 0 and cache.save() is None  # nothing to write
    pairs = _pairs(2, 4)
    deltas = [cache.get(*p) for p in pairs]
    assert cache.misses == 4 and len(cache) == 4
    assert cache.get(*pairs[0]) == deltas[0] and cache.misses == 4  # a hit
    assert any(abs(d[0]) + abs(d[1]) > 1e-4 for d in deltas)  # the steps move the body
    assert cache.max_residual() < 0.02
    path = cache.save()
    assert path == cache.path and path.parent == tmp_path
    assert path.name.startswith("primitives-N2-") and cache.key[:16] in path.name
    assert cache.save() is None  # not dirty any more
    cache.close()

    again = _cache(spec, tmp_path)
    assert again.entries == cache.entries  # bit-identical floats, residuals included
    assert [again.get(*p) for p in pairs] == deltas
    assert again.misses == 0 and again._world is None  # no physics on a hit
    again.close()


# -- the physics key -----------------------------------------------------------------------------
PHYSICS_CHANGES = {
    "friction": "native",
    "mu_tangential": 0.25,
    "mu_lateral": 19.0,
    "hz": 480.0,
    "solver_iterations": 21,
    "control_dt": 0.6,
    "move_duration": 0.29,
    "settle_duration": 0.15,
    "gravity": 9.8,
    "position_gain": 0.9,
    "velocity_gain": 0.9,
    "coulomb_time_constant": 0.01,
}
UNIT_CHANGES = {
    "link_length": 0.21,
    "radius": 0.031,
    "mass": 0.51,
    "joint_limit_deg": 30.0,
    "effort": 49.0,
    "velocity": 3.1,
}


def test_every_physics_field_is_covered():
    """A new PhysicsConfig/UnitSpec field must be added to the key test below."""
    assert set(PHYSICS_CHANGES) == {f.name for f in dataclasses.fields(PhysicsConfig)}
    assert set(UNIT_CHANGES) | {"rgba"} == {f.name for f in dataclasses.fields(UnitSpec)}


def test_physics_key_changes_with_every_parameter(spec, tmp_path):
    base = physics_key(spec, 2, PHYSICS)
    assert physics_key(spec, 2, PhysicsConfig()) == base  # a pure function of the values
    keys = {"base": base, "units": physics_key(spec, 3, PHYSICS)}
    for name, value in PHYSICS_CHANGES.items():
        keys[f"physics.{name}"] = physics_key(
            spec, 2, dataclasses.replace(PHYSICS, **{name: value})
        )
    for name, value in UNIT_CHANGES.items():
        keys[f"unit.{name}"] = physics_key(dataclasses.replace(spec, **{name: value}), 2, PHYSICS)
    assert len({k[:16] for k in keys.values()}) == len(keys), keys  # the file name's prefix
    paths = {_cache(spec, tmp_path).path}
    for name, value in PHYSICS_CHANGES.items():
        if name != "friction":
            changed = dataclasses.replace(PHYSICS, **{name: value})
            paths.add(_cache(spec, tmp_path, physics=changed).path)
    paths.add(_cache(spec, tmp_path, units=3).path)
    assert len(paths) == len(PHYSICS_CHANGES) + 1


def test_a_changed_parameter_never_hits_a_stale_entry(spec, tmp_path):
    pair = _pairs(2, 1)[0]
    cache = _cache(spec, tmp_path)
    cache.get(*pair)
    cache.save()
    cache.close()
    heavier = _cache(spec, tmp_path, physics=dataclasses.replace(PHYSICS, mu_lateral=10.0))
    assert len(heavier) == 0
    assert heavier.path != cache.path


# -- corruption ---------------------------------------------------------------------------------
def _flip(path, offset):
    raw = bytearray(path.read_bytes())
    raw[offset] ^= 0xFF
    path.write_bytes(bytes(raw))


@pytest.mark.parametrize("damage", ["flip-payload", "flip-header", "truncate", "empty"])
def test_corrupted_file_is_reported_and_rebuilt(spec, tmp_path, damage):
    pairs = _pairs(2, 2)
    cache = _cache(spec, tmp_path)
    original = {p: cache.get(*p) for p in pairs}
    entries = dict(cache.entries)
    path = cache.save()
    cache.close()
    size = path.stat().st_size
    if damage == "flip-payload":
        _flip(path, size - 10)
    elif damage == "flip-header":
        _flip(path, 3)
    elif damage == "truncate":
        os.truncate(path, size // 2)
    else:
        os.truncate(path, 0)

    messages: list[str] = []
    rebuilt = _cache(spec, tmp_path, messages=messages)
    assert len(messages) == 1
    assert "corrupted" in messages[0] and str(path) in messages[0]
    assert len(rebuilt) == 0 and rebuilt.dirty
    assert {p: rebuilt.get(*p) for p in pairs} == original  # re-simulated, bit for bit
    assert rebuilt.entries == entries
    assert rebuilt.save() == path
    rebuilt.close()
    messages.clear()
    assert _cache(spec, tmp_path, messages=messages).entries == entries
    assert messages == []


def test_a_file_of_other_physics_is_refused(spec, tmp_path):
    other = _cache(spec, tmp_path, physics=dataclasses.replace(PHYSICS, gravity=9.0))
    other.get(*_pairs(2, 1)[0])
    other.save()
    other.close()
    mine = _cache(spec, tmp_path)
    os.replace(other.path, mine.path)  # someone renamed a file
    messages: list[str] = []
    assert len(_cache(spec, tmp_path, messages=messages)) == 0
    assert len(messages) == 1 and "physics key mismatch" in messages[0]


# -- validity refusals ------------------------------------------------------------------------
def test_native_friction_is_refused(spec, tmp_path):
    with pytest.raises(CacheError, match="--backend full"):
        _cache(spec, tmp_path, physics=PhysicsConfig(friction="native"))
    graph = ShapeGraph((0, 0), ACTIONS, LIMIT)
    with pytest.raises(CacheError):
        make_backend(
            "cached", spec, 2, PhysicsConfig(friction="native"), graph, (0, 0, 0), str(tmp_path)
        )


def test_residual_speed_threshold_refuses(spec, tmp_path):
    pair = _pairs(2, 1)[0]
    cache = _cache(spec, tmp_path, max_residual_speed=1e-12)
    with pytest.raises(CacheError, match="--backend full") as info:
        cache.get(*pair)
    assert "still moving" in str(info.value)
    assert len(cache) == 0 and not cache.dirty  # nothing stored
    with pytest.raises(CacheError, match="--backend full"):
        fill(cache, [pair])
    assert len(cache) == 0
    cache.close()


# -- parallel fill ------------------------------------------------------------------------------
def test_parallel_fill_is_bit_identical(spec, tmp_path):
    pairs = _pairs(2, 12)
    serial = _cache(spec, tmp_path / "serial")
    progress: list[int] = []
    assert fill(serial, pairs, jobs=1, progress=progress.append, chunk_size=5) == 12
    assert progress == [5, 5, 2]
    parallel = _cache(spec, tmp_path / "parallel")
    assert fill(parallel, pairs, jobs=2, chunk_size=3) == 12
    assert parallel.entries == serial.entries
    assert fill(parallel, pairs, jobs=2) == 0  # nothing missing

    # order independence: on-demand gets in reverse order on one world agree too
    ondemand = _cache(spec, tmp_path / "ondemand")
    for p in reversed(pairs):
        ondemand.get(*p)
    assert ondemand.entries == serial.entries
    ondemand.close()


# -- the cache against the continuous simulation ----------------------------------------------
def _actions(pattern: str, graph: ShapeGraph, steps: int, seed: int) -> list[int]:
    rng = np.random.default_rng(seed)
    node, actions = graph.root, []
    for t in range(steps):
        options = [a for a, s in enumerate(graph.successors(node)) if s >= 0]
        if pattern == "zigzag":  # runs of four: the bouncing gait that makes the snake crawl
            wanted = (t // 4) % 2
            action = wanted if wanted in options else options[0]
        else:
            action = int(rng.choice(options))
        actions.append(action)
        node = graph.successors(node)[action]
    return actions


@pytest.mark.parametrize(
    ("initial", "start", "pattern"),
    [
        ((0, 0, 0), (0.0, 0.0, math.pi), "zigzag"),
        ((0, 0, 0), (1.0, -2.0, 0.7), "random"),
        ((10, 5, 0), (0.0, 0.0, -2.0), "random"),
    ],
)
def test_cached_matches_full_every_step(spec, tmp_path, initial, start, pattern):
    """Fidelity: head within 1 cm and yaw within 1° at every step of a continuous run."""
    graph = ShapeGraph(initial, ACTIONS, LIMIT)
    actions = _actions(pattern, graph, 24, seed=sum(initial) + 1)
    full = FullBackend(spec, 3, PHYSICS, graph, start)
    cached = CachedBackend(PrimitiveCache(spec, 3, PHYSICS, tmp_path), graph)
    try:
        full.begin_trial()
        cached.begin_trial()
        node = graph.root
        pose = composed = full.world.head_pose()
        assert math.hypot(pose[0] - start[0], pose[1] - start[1]) < 1e-3
        assert abs(math.remainder(pose[2] - start[2], math.tau)) < 1e-3
        travelled = 0.0
        for action in actions:
            delta_full = full.transition(node, action)
            delta_cached = cached.transition(node, action)
            node = graph.successors(node)[action]
            composed = compose(composed, delta_cached)
            x, y, yaw = full.world.head_pose()
            travelled += math.hypot(delta_full[0], delta_full[1])
            assert math.hypot(x - composed[0], y - composed[1]) < 0.01
            assert abs(math.degrees(math.remainder(yaw - composed[2], math.tau))) < 1.0
        assert travelled > 0.01  # it moved, so the comparison means something
        # The memo holds the primitive simulated from rest, bit for bit (the 1 cm bound
        # above is loose), and serves it again without simulating. Mutation tried:
        # PrimitiveCache.get rounding dyaw to float32 passes the loop, fails here.
        first, succ = actions[0], graph.successors(graph.root)[actions[0]]
        shapes = graph.states[graph.root].angles, graph.states[succ].angles
        with World(3, spec, PHYSICS) as world:
            fresh = simulate_primitive(world, *shapes)
        assert cached.transition(graph.root, first) == fresh[:3]
        misses = cached.cache.misses
        assert cached.transition(graph.root, first) == fresh[:3]
        assert cached.cache.misses == misses
    finally:
        full.close()
        cached.close()
    assert cached.cache.path.exists()  # CachedBackend.close saves the memo
