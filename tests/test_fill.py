"""Filling the primitive cache: journal, crash safety, on-demand, Ray, progress, refusals.

Real PyBullet on small bodies (N = 2..5).  The deliberate mutations each check
catches are named in the docstrings.
"""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from snake_bullet.cache import fill as fill_module
from snake_bullet.cache.fill import OnDemand, fill, prefill
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.cache.primitive import canonical_pair, canonical_pairs, mirror_pair
from snake_bullet.errors import ConfigError
from snake_bullet.propagation import ShapeGraph, reachable_pair_count, reachable_pairs
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from training.cli import main
from training.learner.config import load_config
from training.learner.trainer import Trainer

ACTIONS, LIMIT = (-5, 5), 25
PHYSICS = PhysicsConfig()
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def spec() -> UnitSpec:
    return UnitSpec.from_urdf()


def _cache(spec, directory, units=2, messages=None) -> PrimitiveCache:
    notify = messages.append if messages is not None else None
    return PrimitiveCache(Body(spec, units, PHYSICS), directory, notify=notify)


def _pairs(units: int) -> list:
    return reachable_pairs(ShapeGraph((0,) * units, ACTIONS, LIMIT))


# -- the pair count ------------------------------------------------------------------------
def test_reachable_pair_count_matches_the_issue_table_and_declines_other_starts():
    assert [reachable_pair_count((0,) * n, ACTIONS, LIMIT) for n in (9, 11, 13, 15, 17)] == [
        4108,
        15334,
        57230,
        213588,
        797124,
    ]
    assert reachable_pair_count((0, 5, 0), ACTIONS, LIMIT) is None  # needs the graph
    assert reachable_pair_count((10, 10, 10), ACTIONS, LIMIT) is None


# -- feasibility refusals ------------------------------------------------------------------
def _no_graph(monkeypatch):
    """Any graph expansion fails the test: the refusal must come before it."""

    def boom(*args, **kwargs):
        raise AssertionError("expanded the graph before refusing")

    monkeypatch.setattr(ShapeGraph, "expand_all", boom)
    monkeypatch.setattr(ShapeGraph, "successors", boom)


@pytest.mark.parametrize(
    "argv",
    [
        # On the reduced engine: PyBullet refuses N = 100 earlier, for its solver (its Body).
        ["cache", "fill", "--units", "100", "--engine", "reduced"],
        ["cache", "info", "--units", "100", "--engine", "reduced"],
        ["train", "--units", "45", "--trials", "5"],
        ["sweep", "--units", "45", "--past", "0", "--seeds", "1", "--trials", "5"],
    ],
    ids=["fill", "info", "train", "sweep"],
)
def test_an_infeasible_request_is_refused_before_any_graph(argv, tmp_path, monkeypatch, capsys):
    """Mutation caught: checking after ``make_graph(...).expand_all()`` (the old behaviour,
    which for N = 100 never returns)."""
    _no_graph(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--cache-dir", str(tmp_path / "cache")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot finish" in err and "reachable" in err
    assert "pairs" in err and "Traceback" not in err
    # A whole fill is bounded by the pair count (memory); a run on demand by its worst-case
    # physics time, and the refusal names the engine that would make it affordable.
    whole_fill = argv[0] == "cache"
    assert "limit 1,000,000" in err if whole_fill else "--engine reduced" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written


def test_a_long_body_on_demand_is_refused_on_pybullet_and_runs_on_the_reduced_engine(
    tmp_path, monkeypatch, capsys
):
    """N = 17 on demand: about 21 h of PyBullet physics at worst on 2 jobs, over the 10 h
    limit, so it is refused with the reduced engine's estimate; the reduced engine's
    worst case is minutes, so the same run is not refused.  Mutation caught: estimating
    every engine with PyBullet's cost model."""
    from training.learner.config import load_config
    from training.run import check_train_feasible

    config = load_config(**{"robot.units": 17})
    with pytest.raises(ConfigError, match=r"cannot finish.*--engine reduced.*about \d"):
        check_train_feasible(config, jobs=2)
    reduced = config.replace(**{"physics.engine": "reduced"})
    assert check_train_feasible(reduced, jobs=2) is None


# -- the journal ---------------------------------------------------------------------------
def test_entries_are_journaled_at_once_and_compacted_on_save(spec, tmp_path):
    """Mutation caught: ``add`` not flushing (a killed run would lose its primitives)."""
    pairs = _pairs(2)[:3]
    cache = _cache(spec, tmp_path)
    for p in pairs:
        cache.get(*p)
    # Not saved: a second reader finds everything in the journal.
    reader = _cache(spec, tmp_path)
    assert reader.entries == cache.entries and not reader.path.exists()
    assert cache.save() == cache.path
    size = cache.store.journal_path.stat().st_size
    assert size == len(cache.store.header)  # compacted: the journal is empty again
    assert _cache(spec, tmp_path).entries == cache.entries
    cache.close()


def _journaled(spec, tmp_path, count=6):
    cache = _cache(spec, tmp_path)
    for p in _pairs(2)[:count]:
        cache.get(*p)
    cache.close()
    return dict(cache.entries), cache.store


def test_a_torn_last_record_is_dropped_with_one_note(spec, tmp_path):
    """Mutation caught: not truncating the torn tail (the next append would be misframed,
    losing every later record)."""
    entries, store = _journaled(spec, tmp_path)
    path = store.journal_path
    os.truncate(path, path.stat().st_size - 5)
    messages: list[str] = []
    again = _cache(spec, tmp_path, messages=messages)
    last = list(entries)[-1]
    assert again.entries == {k: v for k, v in entries.items() if k != last}
    assert len(messages) == 1 and "dropped 1" in messages[0] and str(path) in messages[0]
    assert (path.stat().st_size - len(store.header)) % (store.record_size + 8) == 0
    again.get(*last)  # appended after the repair: the journal is whole again
    messages.clear()
    assert _cache(spec, tmp_path, messages=messages).entries == entries and messages == []


def test_a_damaged_middle_record_is_dropped_and_the_rest_kept(spec, tmp_path):
    """Mutation caught: stopping at the first bad record (losing the good ones after it)."""
    entries, store = _journaled(spec, tmp_path)
    path = store.journal_path
    raw = bytearray(path.read_bytes())
    raw[len(store.header) + 2 * (store.record_size + 8) + 3] ^= 0x10  # third record
    path.write_bytes(bytes(raw))
    messages: list[str] = []
    again = _cache(spec, tmp_path, messages=messages)
    third = list(entries)[2]
    assert again.entries == {k: v for k, v in entries.items() if k != third}
    kept = f"kept {len(entries) - 1}"
    assert len(messages) == 1 and "dropped 1" in messages[0] and kept in messages[0]


@pytest.mark.parametrize("damage", ["foreign", "garbage"])
def test_a_foreign_or_garbage_journal_is_reported_and_restarted(spec, tmp_path, damage):
    """Mutations caught: not checking the journal header's key (another physics' journal
    would be served), or crashing on a malformed one."""
    _, store = _journaled(spec, tmp_path, count=2)
    if damage == "foreign":
        other = PrimitiveCache(
            Body(spec, 2, PhysicsConfig(gravity=9.0)), tmp_path / "other", notify=lambda m: None
        )
        other.get(*_pairs(2)[0])
        other.close()
        os.replace(other.store.journal_path, store.journal_path)
    else:
        store.journal_path.write_bytes(b"\x00garbage\n" * 3)
    messages: list[str] = []
    again = _cache(spec, tmp_path, messages=messages)
    assert again.entries == {}
    assert len(messages) == 1 and "starting it again" in messages[0]
    again.get(*_pairs(2)[0])  # the restarted journal works
    assert len(_cache(spec, tmp_path).entries) == 1


def test_two_processes_sharing_a_cache_keep_each_others_primitives(spec, tmp_path):
    """Mutation caught: a compaction writing only its own entries (dropping the other's)."""
    a, b = _cache(spec, tmp_path), _cache(spec, tmp_path)
    pairs = _pairs(2)
    a.get(*pairs[0])
    assert b.poll() == 1 and not b.missing([pairs[0]])  # b adopts a's journaled primitive
    b.get(*pairs[1])
    a.get(*pairs[2])
    a.save()
    b.save()
    merged = _cache(spec, tmp_path).entries
    assert set(merged) == set(canonical_pairs(pairs[:3]))
    a.close()
    b.close()


# -- on demand -----------------------------------------------------------------------------
@pytest.mark.parametrize(("units", "jobs", "lookahead"), [(5, 1, 0), (5, 2, None)])
def test_an_on_demand_run_equals_a_prefilled_run(tmp_path, units, jobs, lookahead):
    """Histories and Q-tables equal; on demand simulates only what is reached (plus the
    look-ahead).  Mutations caught: a look-ahead result stored under the wrong pair, or
    the needed pair taken from a different step."""
    config = load_config(
        **{"robot.units": units, "learning.trials": 25, "encoding.past": 2, "learning.seed": 3}
    )
    with Trainer(config, cache_dir=str(tmp_path / "pre")) as pre:
        prefill(pre.backend.cache, pre.graph, jobs=1, progress=False)  # type: ignore[attr-defined]
        pre.learn()
    with Trainer(config, cache_dir=str(tmp_path / "od"), jobs=jobs, progress=False) as od:
        if lookahead is not None:
            od.backend.ondemand.lookahead = lookahead  # type: ignore[attr-defined]
        od.learn()
        reached = {
            (
                od.graph.states[k // 2].angles,
                od.graph.states[od.graph.successors(k // 2)[k % 2]].angles,
            )
            for k in od.backend.resolved  # type: ignore[attr-defined]
        }
        ondemand = od.backend.ondemand  # type: ignore[attr-defined]
    assert od.history == pre.history
    assert od.qtable.equals(pre.qtable)
    needed = set(canonical_pairs(reached))  # a mirror couple is simulated once
    assert needed <= set(od.backend.cache.entries)  # type: ignore[attr-defined]
    total = len(canonical_pairs(_pairs(units)))
    assert len(needed) < total  # so "only what it reaches" means something here
    if jobs == 1:
        assert ondemand.simulated == len(needed)
    else:
        assert len(needed) <= ondemand.simulated <= total
    again = PrimitiveCache(Body(config.robot.spec, units, config.physics), tmp_path / "od")
    assert set(again.entries) == set(od.backend.cache.entries)  # type: ignore[attr-defined]


def test_on_demand_look_ahead_queues_the_pairs_ahead(spec, tmp_path):
    """The look-ahead simulates the missing pairs next to the needed one (breadth first
    from it), so a later miss finds them.  Mutation caught: a frontier from the root."""
    graph = ShapeGraph((0, 0, 0), ACTIONS, LIMIT)
    cache = _cache(spec, tmp_path, units=3)
    ondemand = OnDemand(cache, graph, jobs=1, lookahead=0, progress=False)
    ondemand.lookahead = 3

    def instant(chunk, done=None):  # no physics: the test is about which pairs are asked
        if done is not None:
            done(None)
        return fill_module._Done([(k, (0.0,) * 6) for k in chunk])

    ondemand.sim.submit = instant  # type: ignore[method-assign]
    node = graph.successors(graph.successors(graph.root)[1])[1]
    state = graph.states[node]
    pair = (state.angles, graph.states[graph.successors(node)[0]].angles)
    ondemand.ensure(state, pair)
    assert canonical_pair(pair)[0] in cache.entries and ondemand.simulated == 4
    near = {state.angles} | {graph.states[s].angles for s in graph.successors(node) if s >= 0}
    for key in cache.entries:  # stored canonically: the pair or its mirror image starts near
        assert key[0] in near or mirror_pair(key)[0] in near
    ondemand.close()


# -- progress ------------------------------------------------------------------------------
class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_fill_shows_pair_counts_and_an_eta_on_a_terminal(spec, tmp_path, monkeypatch):
    """Mutation caught: a bar without ``total`` (no ETA) or on stdout."""
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    cache = _cache(spec, tmp_path)
    total = len(canonical_pairs(_pairs(2)))  # one simulation per mirror couple
    assert prefill(cache, ShapeGraph((0, 0), ACTIONS, LIMIT), jobs=1, desc="fill N=2") == total
    text = terminal.getvalue()
    assert f"{total}/{total}" in text and "pair" in text and "<" in text  # elapsed<eta
    assert "fill N=2" in text
    cache.close()


def test_no_bar_when_stderr_is_not_a_terminal(spec, tmp_path, capsys):
    cache = _cache(spec, tmp_path)
    prefill(cache, ShapeGraph((0, 0), ACTIONS, LIMIT), jobs=1)
    assert capsys.readouterr().err == ""
    cache.close()


# -- Ray -----------------------------------------------------------------------------------
def test_ray_fill_is_byte_identical_to_a_local_fill_and_resumes_by_shard(spec, tmp_path):
    """Mutations caught: an unsorted compaction (order of arrival in the file), or a resume
    that re-simulates journaled shards."""
    ray = pytest.importorskip("ray", reason="ray is optional: pip install 'snake-bullet[ray]'")
    from snake_bullet.cache.fill import chunked
    from snake_bullet.cache.fill_ray import ray_fill

    units = 2
    pairs = _pairs(units)
    local = _cache(spec, tmp_path / "local", units)
    fill(local, pairs, jobs=1)
    local.save()
    local.close()

    remote = _cache(spec, tmp_path / "ray", units)
    todo = canonical_pairs(pairs)
    fill(remote, chunked(todo, 8)[0], jobs=1)
    remote.close()  # a driver killed after its first shard: that shard is journaled
    resumed = _cache(spec, tmp_path / "ray", units)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert ray_fill(resumed, pairs, shard_size=8, progress=False) == len(todo) - 8
    finally:
        ray.shutdown()
    resumed.save()
    resumed.close()
    assert resumed.path.read_bytes() == local.path.read_bytes()


# -- killed processes ----------------------------------------------------------------------
def _fill_process(cache_dir: Path, units: int, jobs: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "training.cli",
            "cache",
            "fill",
            "--units",
            str(units),
            "--cache-dir",
            str(cache_dir),
            "--jobs",
            str(jobs),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        start_new_session=True,
    )


def _wait_for_records(cache_dir: Path, units: int, count: int, timeout: float = 120.0) -> None:
    frame = 4 * units + 4 * 8 + 8  # two int16 shapes, four float64, the 8-byte digest
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for journal in cache_dir.glob("*.journal"):
            raw = journal.read_bytes()
            if (len(raw) - raw.find(b"\n") - 1) // frame >= count:
                return
        time.sleep(0.05)
    raise AssertionError(f"the fill journaled fewer than {count} primitives in {timeout} s")


@pytest.mark.slow
def test_kill_9_mid_fill_then_the_cache_loads_and_resumes(spec, tmp_path):
    """A real ``cache fill`` (N = 5, 2 workers) killed with SIGKILL while journaling: the
    cache loads (at most a torn record dropped), keeps what was journaled, and a rerun
    completes the same file as an uninterrupted fill.  Then SIGTERM: exit 143, one line,
    no leaked-semaphore warnings.  Mutation caught: journaling only on save (nothing
    survives the kill), or a SIGTERM that skips the pool shutdown."""
    units = 5
    killed = tmp_path / "killed"
    proc = _fill_process(killed, units, 2)
    _wait_for_records(killed, units, 20)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    messages: list[str] = []
    cache = _cache(spec, killed, units, messages=messages)
    assert 0 < len(cache) < len(_pairs(units))
    assert all("corrupted" not in m for m in messages) and len(messages) <= 1
    kept = len(cache)
    cache.close()
    again = _fill_process(killed, units, 1)
    out, _ = again.communicate(timeout=300)
    assert again.returncode == 0
    assert f"{len(canonical_pairs(_pairs(units))) - kept} simulated" in out.decode()

    clean = _cache(spec, tmp_path / "clean", units)
    fill(clean, _pairs(units), jobs=1)
    clean.save()
    clean.close()
    assert (killed / clean.path.name).read_bytes() == clean.path.read_bytes()

    term = tmp_path / "term"
    proc = _fill_process(term, units, 2)
    _wait_for_records(term, units, 5)
    os.kill(proc.pid, signal.SIGTERM)  # the main process only, as `kill PID` does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    lines = [line for line in err.decode().splitlines() if line.strip()]
    assert lines == ["snake-bullet cache: terminated (SIGTERM)"]
    assert len(_cache(spec, term, units)) > 0


def test_one_job_simulators_of_other_bodies_live_side_by_side(spec):
    """Each one-job simulator owns its world: with a shared module global the second
    would have replaced the first's (N = 2 pairs simulated on a 3-unit body), and closing
    one would have removed the other's."""
    from snake_bullet.cache.fill import Simulator
    from snake_bullet.cache.primitive import DEFAULT_VALIDITY, simulate_primitive
    from snake_bullet.sim.bullet_world import BulletWorld

    physics = PhysicsConfig()
    coast = DEFAULT_VALIDITY.coast_duration
    pairs = {n: reachable_pairs(ShapeGraph((0,) * n, ACTIONS, LIMIT))[:2] for n in (2, 3)}
    two = Simulator(Body(spec, 2, physics), 1, coast).start()
    three = Simulator(Body(spec, 3, physics), 1, coast).start()
    try:
        for n, sim in ((2, two), (3, three)):
            with BulletWorld(n, spec, physics) as world:
                expected = [(k, simulate_primitive(world, *k, coast)) for k in pairs[n]]
            assert [r for chunk in sim.map(pairs[n]) for r in chunk] == expected
        three.close()
        assert two.submit(pairs[2][:1]).get() == [
            r for chunk in two.map(pairs[2][:1]) for r in chunk
        ]
    finally:
        two.close()
        three.close()


@pytest.mark.parametrize("units", [2, 4])
def test_on_demand_progress_counts_against_every_mirror_couple(spec, tmp_path, units):
    """The on-demand bar's total (its ETA's worst case) is the number of couples."""
    cache = PrimitiveCache(Body(spec, units, PhysicsConfig()), tmp_path)
    straight = ShapeGraph((0,) * units, ACTIONS, LIMIT)
    bent = ShapeGraph((5,) + (0,) * (units - 1), ACTIONS, LIMIT)
    try:
        couples = len(canonical_pairs(reachable_pairs(straight)))
        assert OnDemand(cache, straight, jobs=1, progress=False).total == couples
        assert OnDemand(cache, bent, jobs=1, progress=False).total is None
    finally:
        cache.close()
