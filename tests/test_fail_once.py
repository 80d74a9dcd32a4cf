"""Workers fail once: what a worker checks is checked first, and a worker that still
cannot start, or dies, ends the command once in one line (local pools and Ray).

The reported case: a physics option that only the engine (so only the worker) checks,
with ``--jobs 2``: ``multiprocessing.Pool`` restarted each refusing worker without end
(``train`` and ``cache fill`` hung, hundreds of traceback lines), and a ``--jobs 1``
sweep refused after writing its ``sweep.json``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from snake_bullet import workers
from snake_bullet.cache import fill as fill_module
from snake_bullet.cache.fill import Simulator, fill
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.cache.primitive import canonical_pairs
from snake_bullet.errors import ConfigError, WorkerError
from snake_bullet.propagation import ShapeGraph, reachable_pairs
from snake_bullet.robot.unit import UnitSpec
from snake_bullet.sim.body import Body
from snake_bullet.sim.config import PhysicsConfig
from training.study.sweep import driver as sweep_module
from training.study.sweep.cells import plan_cells
from training.study.sweep.driver import Sweep

ROOT = Path(__file__).resolve().parents[1]
ACTIONS, LIMIT = (-5, 5), 25
#: Accepted by every parent-side config check; refused by the reduced engine alone.
ENGINE_ONLY = '[physics]\nengine = "reduced"\nposition_gain = 0.5\n'
REFUSAL = "servo gains (position_gain, velocity_gain): expected (1, 1) in the reduced engine"
#: A refusal that must start a pool still comes within this.
LIMIT_S = 10.0
KILL_CHUNK = "SNAKE_BULLET_TEST_KILL_CHUNK"


@pytest.fixture(scope="module")
def spec() -> UnitSpec:
    return UnitSpec.from_urdf()


def _cli(argv: list[str], cwd: Path, timeout: float = 60.0) -> tuple[int, str, str, float]:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["PYTHONPATH"] = str(ROOT)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "training.cli", *argv],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,  # the old pool hung here without end
    )
    return done.returncode, done.stdout, done.stderr, time.perf_counter() - start


def _one_line(err: str, command: str, expect: str) -> None:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1, err
    assert err.startswith(f"snake-bullet {command}: error: "), err
    assert expect in err, err


# -- the reported case, end to end ---------------------------------------------------------
SMALL = ["--units", "3", "--cache-dir", "cache"]
CASES = {
    "cache-fill-jobs-2": (["cache", "fill", "--jobs", "2", *SMALL], None),
    "cache-fill-ray": (["cache", "fill", "--executor", "ray", "--jobs", "2", *SMALL], None),
    "train-prefill-jobs-2": (["train", "--trials", "5", "--jobs", "2", *SMALL], "run"),
    "train-on-demand-jobs-2": (["train", "--on-demand", "--trials", "5", "--jobs", "2", *SMALL],
                               "run"),
    "sweep-jobs-2": (["sweep", "--units", "3", "--past", "0", "--seeds", "1", "--trials", "5",
                      "--jobs", "2", "--cache-dir", "cache"], "sweep"),
    "sweep-jobs-1": (["sweep", "--units", "3", "--past", "0", "--seeds", "1", "--trials", "5",
                      "--jobs", "1", "--cache-dir", "cache"], "sweep"),
    "sweep-full-jobs-1": (["sweep", "--units", "3", "--past", "0", "--seeds", "1", "--trials",
                           "5", "--jobs", "1"], "sweep"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(CASES))
def test_an_option_only_the_engine_checks_is_refused_once_before_any_worker(name, tmp_path):
    """Each command exits 2 in one line naming the engine's refusal, within LIMIT_S, and
    writes nothing (no cache, no run or sweep directory, so no sweep.json).  Mutation:
    dropping the probe from ``check_train_feasible`` leaves the on-demand run directory
    behind; dropping it from ``Sweep`` leaves ``sweep.json`` behind for the full backend
    (which ``check_train_feasible`` does not probe: its world is built in-process)."""
    argv, out = CASES[name]
    backend = 'backend = "full"\n' if "full" in name else ""
    (tmp_path / "config.toml").write_text(backend + ENGINE_ONLY, encoding="utf-8")
    argv = [*argv, "--config", "config.toml"] + (["--out", out] if out else [])
    code, stdout, err, wall = _cli(argv, tmp_path)
    assert (code, stdout) == (2, ""), err
    _one_line(err, argv[0], REFUSAL)
    assert wall < LIMIT_S, f"{wall:.1f} s"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.toml"]


def test_the_parent_checks_the_world_before_it_starts_a_pool(spec, monkeypatch):
    """Mutation: dropping ``check_worker_start`` from ``Simulator.start`` starts the pool."""

    def no_pool(*args: Any) -> None:
        raise AssertionError("a pool was started for a config the engine refuses")

    monkeypatch.setattr(workers, "start_pool", no_pool)
    physics = PhysicsConfig(engine="reduced", position_gain=0.5)
    with pytest.raises(ConfigError, match=r"servo gains"):
        Simulator(Body(spec, 3, physics), 2, 0.0).start()


# -- a worker that fails at start, or dies mid-task ----------------------------------------
def refuse_at_start(*args: Any) -> None:
    """A worker initializer that raises (runs in the spawned worker)."""
    raise ConfigError("this worker refuses to start")


def die_on_chunk(chunk: list[Any]) -> Any:
    """Simulate the chunk, except the one named by KILL_CHUNK: SIGKILL this worker."""
    if repr(chunk[0]) == os.environ.get(KILL_CHUNK):
        os.kill(os.getpid(), signal.SIGKILL)
    return fill_module._simulate_chunk(chunk)


def _cache(spec: UnitSpec, directory: Path, units: int = 2) -> PrimitiveCache:
    return PrimitiveCache(Body(spec, units, PhysicsConfig()), directory, notify=lambda m: None)


def _pairs(units: int = 2) -> list[Any]:
    return reachable_pairs(ShapeGraph((0,) * units, ACTIONS, LIMIT))


def test_a_worker_that_raises_at_start_fails_the_fill_once_with_its_own_line(
    spec, tmp_path, monkeypatch
):
    """``multiprocessing.Pool`` restarted it forever.  Mutation: ``_guarded_start``
    re-raising breaks the pool instead, and the fill ends in 'a worker process died'
    rather than the worker's own refusal (after a logged traceback)."""
    monkeypatch.setattr(fill_module, "_init_worker", refuse_at_start)
    cache = _cache(spec, tmp_path)
    start = time.perf_counter()
    with pytest.raises(ConfigError) as caught:
        fill(cache, _pairs(), jobs=2, chunk_size=4)
    assert str(caught.value) == "this worker refuses to start"
    assert time.perf_counter() - start < LIMIT_S
    cache.close()


def test_a_worker_killed_mid_fill_fails_once_and_the_rerun_completes_the_same_cache(
    spec, tmp_path, monkeypatch
):
    """The pool loses the killed worker's task: it used to wait for it forever.  Now the
    fill raises one WorkerError, the journal keeps what finished, and a rerun makes the
    same file as an uninterrupted fill.  Mutation: ``workers.result`` not turning
    BrokenProcessPool into WorkerError raises BrokenProcessPool (a traceback at the CLI)."""
    todo = canonical_pairs(_pairs())
    chunks = fill_module.chunked(todo, 4)
    monkeypatch.setenv(KILL_CHUNK, repr(chunks[-1][0]))
    monkeypatch.setattr(fill_module, "_simulate_chunk", die_on_chunk)
    cache = _cache(spec, tmp_path / "killed")
    with pytest.raises(WorkerError, match=r"^a worker process died during a cache fill"):
        fill(cache, todo, jobs=2, chunk_size=4)
    cache.close()
    monkeypatch.undo()
    resumed = _cache(spec, tmp_path / "killed")
    assert chunks[-1][0] in resumed.missing(todo)  # the killed chunk was not written
    fill(resumed, todo, jobs=1)
    resumed.save()
    resumed.close()
    clean = _cache(spec, tmp_path / "clean")
    fill(clean, todo, jobs=1)
    clean.save()
    clean.close()
    assert resumed.path.read_bytes() == clean.path.read_bytes()


def test_a_sweep_worker_killed_mid_cell_ends_the_sweep_once(tmp_path, monkeypatch):
    """Mutation: the old ``Pool.imap_unordered`` waits for the lost cell forever."""
    from training.learner.config import load_config

    monkeypatch.setattr(sweep_module, "run_cell_caught", kill_this_worker)
    cells = plan_cells([2], [0, 1], [0], 5)
    sweep = Sweep(tmp_path / "sweep", load_config(), cells, jobs=2, progress=False,
                  cache_dir=str(tmp_path / "cache"), notify=lambda m: None)  # fmt: skip
    start = time.perf_counter()
    with pytest.raises(WorkerError, match=r"^a worker process died during a sweep cell"):
        sweep.run()
    assert time.perf_counter() - start < 60.0
    assert (tmp_path / "sweep" / "sweep.json").is_file()  # resumable: a rerun runs the cells
    assert not (tmp_path / "sweep" / "cells").exists()


def kill_this_worker(task: Any) -> Any:
    os.kill(os.getpid(), signal.SIGKILL)


# -- Ray -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def local_ray() -> Any:
    ray = pytest.importorskip("ray", reason="ray is optional: pip install 'snake-bullet[ray]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_a_ray_task_that_refuses_or_dies_fails_the_fill_once_in_one_line(
    local_ray, spec, tmp_path, monkeypatch
):
    """A refusal comes back as the task's own one-line error (not Ray's wrapped remote
    traceback); a killed worker as one WorkerError, with no retry.  Mutations: dropping
    ``task_error`` lets RayTaskError through (many lines); ``max_retries`` back to Ray's
    default runs the killed shard three more times before failing."""
    from snake_bullet.cache import fill_ray

    def refuse(*args: Any) -> Any:
        raise ConfigError("this shard refuses")

    monkeypatch.setattr(fill_ray, "simulate_shard", refuse)
    cache = _cache(spec, tmp_path / "refuse")
    with pytest.raises(ConfigError) as caught:
        fill_ray.ray_fill(cache, _pairs(), shard_size=8, progress=False)
    assert str(caught.value) == "this shard refuses"
    cache.close()

    runs = tmp_path / "runs"
    runs.mkdir()

    def die(*args: Any) -> Any:
        (runs / f"{time.time_ns()}").touch()
        os.kill(os.getpid(), signal.SIGKILL)

    monkeypatch.setattr(fill_ray, "simulate_shard", die)
    cache = _cache(spec, tmp_path / "die")
    with pytest.raises(WorkerError, match=r"^a Ray worker died during a Ray fill \(") as dead:
        fill_ray.ray_fill(cache, _pairs(), shard_size=1000, progress=False)
    assert "\n" not in str(dead.value)
    assert len(list(runs.iterdir())) == 1  # one shard, tried once
    cache.close()
