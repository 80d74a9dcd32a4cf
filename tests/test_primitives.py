"""The primitive memo on real PyBullet physics, kept small (N = 2 or 3, a few primitives).

Persistence, the physics key (parameters, validity bounds, source code, PyBullet
version), corruption and foreign-file recovery, validity refusals (fresh and loaded),
mirror symmetry, parallel fill, and the cache against the continuous full simulation.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil

import numpy as np
import pytest

from snake_bullet.backends import CachedBackend, ContinuousBackend, make_backend
from snake_bullet.cache import memo as primitives
from snake_bullet.cache.fill import fill
from snake_bullet.cache.memo import PrimitiveCache, physics_key
from snake_bullet.cache.primitive import (
    COLUMNS,
    DEFAULT_VALIDITY,
    Validity,
    canonical_pair,
    canonical_pairs,
    mirror_pair,
    mirror_value,
    simulate_primitive,
)
from snake_bullet.errors import CacheError, ConfigError
from snake_bullet.poses import compose
from snake_bullet.propagation import ShapeGraph, reachable_pairs
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.bullet_world import BulletWorld
from snake_bullet.sim.config import MAX_SOLVER_ITERATIONS, PhysicsConfig
from snake_bullet.storage import read_checked_arrays, write_checked_arrays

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
    return PrimitiveCache(Body(spec, units, physics), tmp_path, notify=notify, **kwargs)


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
    every = _pairs(2)
    pairs = every[:4] + every[-2:]  # sorted: the last pairs mirror the first
    canonical = canonical_pairs(pairs)
    assert 0 < len(canonical) < len(pairs)  # the sample holds a mirror couple
    deltas = [cache.get(*p) for p in pairs]
    assert cache.misses == len(canonical) and set(cache.entries) == set(canonical)
    assert cache.get(*pairs[0]) == deltas[0] and cache.misses == len(canonical)  # a hit
    assert any(abs(d[0]) + abs(d[1]) > 1e-4 for d in deltas)  # the steps move the body
    drift, turn = cache.worst_drift()
    assert 0 < drift <= DEFAULT_VALIDITY.max_drift and 0 < turn <= DEFAULT_VALIDITY.max_turn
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
    "engine": "reduced",
    "mu_tangential": 0.25,
    "mu_lateral": 19.0,
    "hz": 480.0,
    "solver_iterations": 21,
    "solver_iterations_per_unit": 19,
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
    base = physics_key(Body(spec, 2, PHYSICS))
    assert physics_key(Body(spec, 2, PhysicsConfig())) == base  # a pure function of the values
    keys = {"base": base, "units": physics_key(Body(spec, 3, PHYSICS))}
    for name, value in PHYSICS_CHANGES.items():
        keys[f"physics.{name}"] = physics_key(
            Body(spec, 2, dataclasses.replace(PHYSICS, **{name: value}))
        )
    for name, value in UNIT_CHANGES.items():
        keys[f"unit.{name}"] = physics_key(
            Body(dataclasses.replace(spec, **{name: value}), 2, PHYSICS)
        )
    for name in ("coast_duration", "max_drift", "max_turn"):
        changed = dataclasses.replace(
            DEFAULT_VALIDITY, **{name: getattr(DEFAULT_VALIDITY, name) * 2}
        )
        keys[f"validity.{name}"] = physics_key(Body(spec, 2, PHYSICS), changed)
    assert len({k[:16] for k in keys.values()}) == len(keys), keys  # the file name's prefix
    paths = {_cache(spec, tmp_path).path}
    for name, value in PHYSICS_CHANGES.items():
        if name != "friction":
            changed = dataclasses.replace(PHYSICS, **{name: value})
            paths.add(_cache(spec, tmp_path, physics=changed).path)
    paths.add(_cache(spec, tmp_path, units=3).path)
    assert len(paths) == len(PHYSICS_CHANGES) + 1


@pytest.mark.parametrize(("units", "iterations"), [(2, 20), (9, 20), (10, 40), (15, 140)])
def test_solver_iterations_grow_beyond_nine_units(units, iterations):
    """The long-body rule reaches the solver; N <= 9 keeps the paper's 20.  Mutation:
    BulletWorld passing ``solver_iterations`` itself fails at N = 10 and 15."""
    assert PHYSICS.iterations_for(units) == iterations
    assert PhysicsConfig(solver_iterations_per_unit=0).iterations_for(units) == 20
    with BulletWorld(units, physics=PHYSICS) as world:
        engine = world.client.getPhysicsEngineParameters()
    assert engine["numSolverIterations"] == iterations


def test_solver_iterations_beyond_the_bound_are_refused():
    """58 units need 20 + 49 * 20 = 1,000 iterations (the bound); 59 would need 1,020."""
    assert PHYSICS.iterations_for(58) == MAX_SOLVER_ITERATIONS
    with pytest.raises(ConfigError, match="59 units needs 1020 solver iterations"):
        PHYSICS.iterations_for(59)


def test_every_simulation_module_is_hashed():
    """The hashed set is the simulation's import closure: the world, its friction, the
    trajectory, the client, the physics config and what a primitive is."""
    names = {
        p.relative_to(primitives.PACKAGE_ROOT).as_posix() for p in primitives.simulation_sources()
    }
    assert {
        "sim/friction.py",
        "sim/bullet_world.py",
        "sim/trajectory.py",
        "cache/primitive.py",
    } <= names
    assert {"sim/client.py", "poses.py", "sim/config.py", "errors.py"} <= names
    # The memo's bookkeeping is not hashed: editing it must not discard filled caches;
    # the robot package is hashed through its output, the URDF text.
    assert not names & {"cache/memo.py", "cache/store.py", "cache/fill.py", "robot/generator.py"}


def _package_copy(tmp_path):
    root = tmp_path / "snake_bullet"
    shutil.copytree(primitives.PACKAGE_ROOT, root, ignore=shutil.ignore_patterns("__pycache__"))
    return root


def test_a_code_change_gives_a_new_key(spec, tmp_path, monkeypatch):
    """Editing one simulation module (a copy of friction.py with one constant changed)
    changes the key; an unchanged copy does not.  Mutation: drop "source" from the key
    payload and this fails."""
    base = physics_key(Body(spec, 2, PHYSICS))
    root = _package_copy(tmp_path)
    monkeypatch.setattr(primitives, "PACKAGE_ROOT", root)
    assert physics_key(Body(spec, 2, PHYSICS)) == base  # the content is hashed, not the path
    friction = root / "sim" / "friction.py"
    friction.write_text(friction.read_text(encoding="utf-8").replace("1.0 - 2.0", "1.0 - 2.00"))
    assert physics_key(Body(spec, 2, PHYSICS)) != base


def test_a_new_module_on_the_simulation_path_changes_the_key(spec, tmp_path, monkeypatch):
    """A helper the world starts to import (here from inside a function, as lazy imports
    are) joins the hashed set and changes the key, with no list to update.  Mutation:
    walk only module-level imports (``ast.iter_child_nodes``) and this fails."""
    base = physics_key(Body(spec, 2, PHYSICS))
    root = _package_copy(tmp_path)
    (root / "sim" / "helper.py").write_text("GAIN = 2.0\n", encoding="utf-8")
    world = root / "sim" / "bullet_world.py"
    text = world.read_text(encoding="utf-8")
    marker = "    def _release(self) -> None:\n"
    assert marker in text
    world.write_text(
        text.replace(marker, marker + "        from snake_bullet.sim import helper  # noqa: F401\n")
    )
    monkeypatch.setattr(primitives, "PACKAGE_ROOT", root)
    names = {p.relative_to(root).as_posix() for p in primitives.simulation_sources()}
    assert "sim/helper.py" in names
    changed = physics_key(Body(spec, 2, PHYSICS))
    (root / "sim" / "helper.py").write_text("GAIN = 3.0\n", encoding="utf-8")
    assert len({base, changed, physics_key(Body(spec, 2, PHYSICS))}) == 3


def test_a_pybullet_upgrade_gives_a_new_key(spec, monkeypatch):
    base = physics_key(Body(spec, 2, PHYSICS))
    monkeypatch.setattr(primitives, "engine_version", lambda physics: "pybullet 9.9.9")
    assert physics_key(Body(spec, 2, PHYSICS)) != base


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


@pytest.mark.parametrize("foreign", ["physics", "units", "protocol", "validity"])
def test_a_foreign_file_is_reported_and_rebuilt(spec, tmp_path, monkeypatch, foreign):
    """A file written for other physics, another N, another protocol or other validity
    bounds, renamed into place, is never used: one line, then rebuilt."""
    kwargs: dict = {}
    if foreign == "physics":
        kwargs["physics"] = dataclasses.replace(PHYSICS, gravity=9.0)
    elif foreign == "validity":
        kwargs["validity"] = Validity(max_drift=1.0)
    units = 3 if foreign == "units" else 2
    with monkeypatch.context() as patch:
        if foreign == "protocol":
            patch.setattr(primitives, "PROTOCOL", "some-other-protocol")
        other = _cache(spec, tmp_path, units=units, **kwargs)
        pair = _pairs(units, 1)[0]
        other.get(*pair)
        other.save()
        other.close()
    mine = _cache(spec, tmp_path)
    assert other.path != mine.path
    os.replace(other.path, mine.path)  # someone renamed a file
    messages: list[str] = []
    rebuilt = _cache(spec, tmp_path, messages=messages)
    assert len(rebuilt) == 0 and rebuilt.dirty
    assert len(messages) == 1 and "\n" not in messages[0]
    assert "physics key mismatch" in messages[0] and "rebuilding" in messages[0]


@pytest.mark.parametrize("content", ["another-kind", "old-version", "non-canonical", "noise"])
def test_a_malformed_file_is_reported_and_rebuilt(spec, tmp_path, content):
    path = _cache(spec, tmp_path).path
    pair = _pairs(2, 1)[0]
    key = physics_key(Body(spec, 2, PHYSICS))
    shapes = np.array([pair[0]], dtype=np.int16)
    targets = np.array([pair[1]], dtype=np.int16)
    values = np.zeros((1, len(COLUMNS)))
    arrays = {"shapes": shapes, "targets": targets, "values": values}
    meta = {"key": key}
    if content == "another-kind":
        write_checked_arrays(path, arrays, kind="qtable", version=primitives.VERSION, meta=meta)
    elif content == "old-version":
        arrays["values"] = np.zeros((1, 4))
        write_checked_arrays(path, arrays, kind=primitives.FORMAT, version=1, meta=meta)
    elif content == "non-canonical":
        image = mirror_pair(canonical_pair(pair)[0])
        arrays["shapes"] = np.array([image[0]], dtype=np.int16)
        arrays["targets"] = np.array([image[1]], dtype=np.int16)
        write_checked_arrays(
            path, arrays, kind=primitives.FORMAT, version=primitives.VERSION, meta=meta
        )
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(bytes(range(256)) * 4)
    messages: list[str] = []
    rebuilt = _cache(spec, tmp_path, messages=messages)
    assert len(rebuilt) == 0 and rebuilt.dirty
    assert len(messages) == 1 and "\n" not in messages[0] and "rebuilding" in messages[0]


# -- non-finite primitives ---------------------------------------------------------------------
@pytest.mark.parametrize(("where", "column", "bad"), [
    ("base", "dx", math.nan), ("base", "dyaw", -math.inf), ("journal", "dy", math.inf),
])  # fmt: skip
def test_a_non_finite_entry_behind_a_sound_checksum_is_dropped_and_simulated_again(
    spec, tmp_path, where, column, bad
):
    """A NaN or inf value, written by a buggy writer into a file whose checksum is sound,
    is never served: one line, the entry is dropped, simulated again on use, and the
    next save leaves a clean file.  Mutation: keep the non-finite rows in the store's
    ``_entries`` and the poisoned value is served (NaN pose)."""
    pairs = [canonical_pair(p)[0] for p in _pairs(2, 3)]
    simulated = _cache(spec, tmp_path / "simulated")
    original = {p: simulated.get(*p) for p in pairs}
    entries = dict(simulated.entries)
    simulated.close()
    poisoned = list(entries[pairs[0]])
    poisoned[COLUMNS.index(column)] = bad
    cache = _cache(spec, tmp_path)
    if where == "base":
        keys = sorted(entries)
        values = np.array([poisoned if k == pairs[0] else entries[k] for k in keys])
        arrays = {
            "shapes": np.array([k[0] for k in keys], dtype=np.int16),
            "targets": np.array([k[1] for k in keys], dtype=np.int16),
            "values": values,
        }
        write_checked_arrays(
            cache.path, arrays, kind=primitives.FORMAT, version=primitives.VERSION,
            meta=cache.store.meta,
        )  # fmt: skip
        damaged = cache.path
    else:
        records = [(k, tuple(poisoned) if k == pairs[0] else v) for k, v in entries.items()]
        cache.store.append(records)  # past the memo's check
        damaged = cache.store.journal_path
    cache.close()

    messages: list[str] = []
    loaded = _cache(spec, tmp_path, messages=messages)
    assert messages == [
        f"primitive cache {damaged} holds 1 entry(ies) with a non-finite value (NaN or inf) "
        f"behind a sound checksum; dropped them (they are simulated again), "
        f"kept {len(entries) - 1}"
    ]
    assert set(loaded.entries) == set(entries) - {pairs[0]} and loaded.dirty
    assert loaded.get(*pairs[0]) == original[pairs[0]] and loaded.misses == 1
    assert loaded.entries == entries
    assert loaded.save() == cache.path
    loaded.close()
    messages.clear()
    assert _cache(spec, tmp_path, messages=messages).entries == entries
    assert messages == []


@pytest.mark.parametrize("column", ["dx", "residual_speed"])
def test_a_simulation_that_returns_a_non_finite_value_is_refused(
    spec, tmp_path, monkeypatch, column
):
    """A diverged simulation (here a patched one) is refused in one line before anything
    is stored, on the on-demand path and on the fill path.  The drift bounds alone pass
    a NaN ``dx``.  Mutation: drop the finiteness test in ``PrimitiveCache._check`` and
    both paths store and serve it."""
    pair = canonical_pair(_pairs(2, 1)[0])[0]
    value = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    value[COLUMNS.index(column)] = math.nan
    assert DEFAULT_VALIDITY.accepts(tuple(value)) == (column != "drift")

    def diverged(world, shape, target, coast):
        return tuple(value)

    monkeypatch.setattr(primitives, "simulate_primitive", diverged)
    monkeypatch.setattr("snake_bullet.cache.fill.simulate_primitive", diverged)
    cache = _cache(spec, tmp_path)
    for attempt in (lambda: cache.get(*pair), lambda: fill(cache, [pair])):
        with pytest.raises(CacheError) as refused:
            attempt()
        message = str(refused.value)
        assert "\n" not in message and "non-finite primitive" in message
        assert "--backend continuous" in message
        assert len(cache) == 0 and not cache.dirty
    cache.close()
    assert not cache.store.journal_path.exists()  # nothing journaled either


def test_rollout_never_prints_a_poisoned_primitive(tmp_path, capsys):
    """The issue's case end to end: every ``dx`` in the cache file set to NaN behind a
    sound checksum; ``rollout --json`` says so in one line and prints the same finite
    poses as from a clean cache (it was NaN poses and exit 0)."""
    from training.cli import main

    argv = ["rollout", "--units", "2", "--actions", "++-", "--json", "--cache-dir", str(tmp_path)]
    assert main(argv) == 0
    clean = json.loads(capsys.readouterr().out)
    (path,) = tmp_path.glob("primitives-*.sbc")
    kind = {"kind": primitives.FORMAT, "version": primitives.VERSION}
    arrays, meta = read_checked_arrays(path, **kind)
    arrays["values"][:, 0] = math.nan
    write_checked_arrays(path, arrays, meta=meta, **kind)
    assert main(argv) == 0
    captured = capsys.readouterr()
    again = json.loads(captured.out)
    assert again["head"] == clean["head"] and again["joints"] == clean["joints"]
    assert all(math.isfinite(x) for pose in again["head"] for x in pose)
    assert captured.err.count("\n") == 1 and "non-finite value" in captured.err


# -- validity refusals ------------------------------------------------------------------------
def test_native_friction_is_refused(spec, tmp_path):
    with pytest.raises(CacheError, match="--backend continuous"):
        _cache(spec, tmp_path, physics=PhysicsConfig(friction="native"))
    graph = ShapeGraph((0, 0), ACTIONS, LIMIT)
    with pytest.raises(CacheError):
        make_backend(
            "cached",
            Body(spec, 2, PhysicsConfig(friction="native")),
            graph,
            (0, 0, 0),
            cache_dir=str(tmp_path),
        )


@pytest.mark.parametrize("bound", ["max_drift", "max_turn"])
def test_the_drift_criterion_refuses(spec, tmp_path, bound):
    """Each bound alone refuses a step whose coast drift exceeds it (the measured drift
    at N = 2 is ~1e-12 m and ~1e-10 rad, so a 1e-15 bound must trip)."""
    pair = _pairs(2, 1)[0]
    cache = _cache(spec, tmp_path, validity=Validity(**{bound: 1e-15}))
    with pytest.raises(CacheError, match="--backend continuous") as info:
        cache.get(*pair)
    assert "still drifts" in str(info.value)
    assert len(cache) == 0 and not cache.dirty  # nothing stored
    with pytest.raises(CacheError, match="--backend continuous"):
        fill(cache, [pair])
    assert len(cache) == 0
    cache.close()


def test_loaded_entries_meet_the_same_criterion(spec, tmp_path):
    """An entry on disk that violates the bounds of the key it was filed under (written
    by a buggy or older writer) is refused on use, like a fresh one.  Mutation: skip
    the check on a hit and this fails."""
    strict = Validity(max_drift=1e-15)
    pair = canonical_pair(_pairs(2, 1)[0])[0]
    loose = _cache(spec, tmp_path / "loose")
    loose.get(*pair)
    forged = _cache(spec, tmp_path, validity=strict)
    forged.entries = dict(loose.entries)  # bypasses the check, as a foreign writer would
    forged.dirty = True
    forged.save()
    loaded = _cache(spec, tmp_path, validity=strict)
    assert loaded.entries == loose.entries  # the file itself is sound
    with pytest.raises(CacheError, match="still drifts"):
        loaded.get(*pair)
    with pytest.raises(CacheError, match="still drifts"):
        loaded.get(*mirror_pair(pair))
    loose.close()


def test_validity_bounds_are_validated():
    for name in ("coast_duration", "max_drift", "max_turn"):
        for bad in (0.0, -1.0, math.nan, math.inf, True, "1"):
            with pytest.raises(ConfigError, match=name):
                Validity(**{name: bad})


# -- mirror symmetry --------------------------------------------------------------------------
def test_canonical_pairs_halve_the_reachable_set():
    pairs = _pairs(5)
    canonical = canonical_pairs(pairs)
    assert len(canonical) * 2 == len(pairs)  # no pair is its own mirror with ±5 actions
    assert set(pairs) == set(canonical) | {mirror_pair(k) for k in canonical}
    for key in pairs:
        chosen, mirrored = canonical_pair(key)
        assert (chosen == key) != mirrored and chosen == canonical_pair(mirror_pair(key))[0]
    assert canonical_pair(((0, 0), (0, 0))) == (((0, 0), (0, 0)), False)  # a 0 action


def test_mirrored_pairs_are_derived_exactly(spec):
    """The derived value of a mirror image equals its simulation to rounding (measured
    max 4.8e-14 over all N = 3 couples; bound 1e-12).  Mutation: derive the image with
    +dy and this fails by millimetres.  Every N = 9 pair: benchmarks/mirror.py."""
    couples = canonical_pairs(_pairs(3))[::4]
    world = BulletWorld(3, spec, PHYSICS)
    sideways = 0.0
    try:
        for key in couples:
            derived = mirror_value(simulate_primitive(world, *key, 0.1))
            simulated = simulate_primitive(world, *mirror_pair(key), 0.1)
            sideways = max(sideways, abs(simulated[1]))
            assert max(abs(a - b) for a, b in zip(derived, simulated, strict=True)) < 1e-12
    finally:
        world.close()
    assert sideways > 1e-3  # dy is not trivially zero, so its sign is tested


def test_the_cache_serves_a_mirror_image_from_its_canonical_entry(spec, tmp_path):
    cache = _cache(spec, tmp_path)
    pair = _pairs(2, 1)[0]
    image = mirror_pair(pair)
    dx, dy, dyaw = cache.get(*pair)
    assert cache.get(*image) == (dx, -dy, -dyaw) and cache.misses == 1 and len(cache) == 1
    assert cache.missing([pair, image]) == []
    cache.close()


# -- parallel fill ------------------------------------------------------------------------------
def test_parallel_fill_is_bit_identical(spec, tmp_path):
    every = _pairs(2)
    pairs = every[:8] + every[-4:]
    serial = _cache(spec, tmp_path / "serial")
    progress: list[int] = []
    todo = len(canonical_pairs(pairs))
    assert todo == 8  # 12 pairs, 4 mirror couples among them
    assert fill(serial, pairs, jobs=1, progress=progress.append, chunk_size=5) == todo
    assert progress == [5, 3]
    parallel = _cache(spec, tmp_path / "parallel")
    assert fill(parallel, pairs, jobs=2, chunk_size=3) == todo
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
    full = ContinuousBackend(Body(spec, 3, PHYSICS), graph, start)
    cached = CachedBackend(PrimitiveCache(Body(spec, 3, PHYSICS), tmp_path), graph)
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
        key, mirrored = canonical_pair(shapes)
        with BulletWorld(3, spec, PHYSICS) as world:
            fresh = simulate_primitive(world, *key, DEFAULT_VALIDITY.coast_duration)
        expected = (mirror_value(fresh) if mirrored else fresh)[:3]
        assert cached.transition(graph.root, first) == expected
        misses = cached.cache.misses
        assert cached.transition(graph.root, first) == expected
        assert cached.cache.misses == misses
    finally:
        full.close()
        cached.close()
    assert cached.cache.path.exists()  # CachedBackend.close saves the memo


@pytest.mark.parametrize(("filled", "asked"), [("reduced", "pybullet"), ("pybullet", "reduced")])
def test_one_engines_cache_is_never_served_to_another(spec, tmp_path, filled, asked):
    """Primitives filled by one engine live in their own file: another engine, same
    body and physics otherwise, finds none of them and simulates its own.  Mutation: a key
    blind to the engine (``physics_key`` hashing the physics as PyBullet's) fails this."""
    pair = ((0, 0), (5, 0))
    first = PrimitiveCache(Body(spec, 2, PhysicsConfig(engine=filled)), tmp_path)
    first.get(*pair)
    first.close()
    second = PrimitiveCache(Body(spec, 2, PhysicsConfig(engine=asked)), tmp_path)
    assert second.path != first.path and not second.entries
    second.get(*pair)
    assert second.misses == 1  # simulated by its own engine, not read from the other's
    second.close()
    assert len({path.stem for path in tmp_path.glob("primitives-N2-*")}) == 2
