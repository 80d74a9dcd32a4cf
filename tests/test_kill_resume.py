"""Nothing is lost: ``snake-bullet train`` killed at a random moment resumes to the same run.

A real ``python -m training.cli train`` process (N=3, p=2, 3000 trials, a
checkpoint every 100, the cached backend on a pre-filled cache, so the run is
fast and deterministic) is started, signalled at a random moment drawn from a
seeded generator (below), and then resumed with ``--resume`` until it finishes.  The result must
equal the uninterrupted run: ``history.csv`` byte for byte, the Q-table
(``QTable.equals``), the final checkpoint's arrays and RNG state, and the
summary apart from its wall time.

While the process runs, the test reads ``checkpoint.sbc`` every few
milliseconds: every read must pass the checksum (a checkpoint is never seen torn)
and every trial count must be a multiple of the interval.  After the kill, the
checkpoint on disk must be the newest one written (at least the last one seen,
at most one interval later) with as many history rows as trials, so the resume
recomputes at most one interval.

SIGKILL is repeated three times: each time once a checkpoint past a trial count
drawn uniform in [0.3, 0.9] x the trials is seen, plus a drawn part (uniform in
[0, 1)) of one checkpoint interval of the uninterrupted run, so it lands in the
trial loop at a random phase against the checkpoint writes.  Each must have been
killed (exit -9) and resumed exactly once from a checkpoint past its drawn count:
the test used to pass when every kill came after the run had finished (the old
"at least one scenario resumed" check was always met by the SIGINT run).  Mutation
tried: a drawn trial count past the end (``TRIALS + 1``), so the run finishes
unkilled, fails the exit-code check.
SIGINT is sent once,
in the trial loop: as soon as the checkpoints pass a trial count drawn uniform in
[0.3, 0.9] x the trials (a time would often land after the loop, the loop being
fast); it must give exit code 130, one message naming ``--resume``, and a
checkpoint at exactly the trial it stopped at (nothing recomputed).  Ctrl-C after
the loop is tested in-process in ``test_reliability.py``.  The four interrupted
runs go two at a time (2 cores).

``snake-bullet sweep`` (when it is there): a 4-cell sweep killed part-way through
a cell after 1..3 finished cells keeps those cell files byte for byte (not
recomputed; the rerun reports them as already done) and ends with the same cells
and ``results.csv`` as an uninterrupted sweep, wall times aside.

The file takes ~35 s, so it is marked ``slow``.
"""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from snake_bullet.errors import CorruptFileError
from snake_bullet.storage import read_checked_arrays
from training.cli import main
from training.learner.qtable import QTable
from training.run import CHECKPOINT_KIND, CHECKPOINT_VERSION

pytestmark = pytest.mark.slow

TRIALS, EVERY = 3000, 100
CONFIG = {
    "robot": {"units": 3},
    "task": {"goal": [-1.0, 1.0], "max_steps": 600},
    "encoding": {"past": 2},
    "learning": {"trials": TRIALS, "checkpoint_every": EVERY, "seed": 7},
}
KILL_SEED = 20240601
REPEATS = 3
TIMEOUT = 120.0


@dataclass
class Scenario:
    """One interrupted run and what was seen of it."""

    signal: int
    delay: float
    out: Path
    #: Signal ``delay`` s after a checkpoint with at least this many trials is first
    #: seen (None: ``delay`` s after the start).
    at_trials: int | None = None
    #: (seconds since start, trials_done) of every checkpoint read while it ran.
    seen: list[tuple[float, int]] = field(default_factory=list)
    #: Trials in the checkpoint on disk right after the signal (None: no run dir yet).
    on_disk: int | None = None
    code: int | None = None
    stderr: str = ""
    resumes: int = 0


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path | float]:
    """The config, a pre-filled cache and the uninterrupted run with its wall time."""
    root = tmp_path_factory.mktemp("kill")
    config = root / "kill.toml"
    config.write_text(tomli_w.dumps(CONFIG), encoding="utf-8")
    cache = root / "cache"
    code = main(
        ["cache", "fill", "--config", str(config), "--cache-dir", str(cache), "--jobs", "1"]
    )
    assert code == 0
    baseline = root / "baseline"
    started = time.perf_counter()
    result = _train(config, baseline, cache)
    wall = time.perf_counter() - started
    assert result.returncode == 0, result.stderr
    return {"root": root, "config": config, "cache": cache, "baseline": baseline, "wall": wall}


def _command(config: Path, out: Path, cache: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "training.cli", "train", "--config", str(config),
            "--out", str(out), "--cache-dir", str(cache), "--jobs", "1", *extra]  # fmt: skip


def _env() -> dict[str, str]:
    return {**os.environ, "MPLBACKEND": "Agg"}


def _train(config: Path, out: Path, cache: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        _command(config, out, cache, *extra),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env=_env(),
    )


def _checkpoint(out: Path) -> tuple[dict[str, np.ndarray], dict]:
    return read_checked_arrays(
        out / "checkpoint.sbc", kind=CHECKPOINT_KIND, version=CHECKPOINT_VERSION
    )


def _interrupt(scenario: Scenario, setup: dict) -> Scenario:
    """Start the run, signal it after ``delay`` s, then resume until it finishes."""
    out, checkpoint = scenario.out, scenario.out / "checkpoint.sbc"
    err_path = out.with_suffix(".stderr")
    with err_path.open("w") as err:
        proc = subprocess.Popen(
            _command(setup["config"], out, setup["cache"]),
            stdout=subprocess.DEVNULL,
            stderr=err,
            text=True,
            env=_env(),
        )
        started = time.perf_counter()
        try:
            while proc.poll() is None:
                elapsed = time.perf_counter() - started
                if checkpoint.is_file():  # read right before the signal, so none is missed
                    try:
                        _, meta = _checkpoint(out)
                    except CorruptFileError as exc:  # a torn checkpoint: the bug to catch
                        raise AssertionError(f"torn checkpoint seen while running: {exc}") from None
                    if not scenario.seen or scenario.seen[-1][1] != meta["trials_done"]:
                        scenario.seen.append((elapsed, meta["trials_done"]))
                if scenario.at_trials is None:
                    due = elapsed >= scenario.delay
                else:  # ``delay`` s after a checkpoint past ``at_trials`` was first seen
                    reached = next((s for s, t in scenario.seen if t >= scenario.at_trials), None)
                    due = reached is not None and elapsed >= reached + scenario.delay
                if due:
                    proc.send_signal(scenario.signal)
                    break
                time.sleep(0.02)
            scenario.code = proc.wait(timeout=TIMEOUT)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    scenario.stderr = err_path.read_text()
    if checkpoint.is_file():
        arrays, meta = _checkpoint(out)
        scenario.on_disk = meta["trials_done"]
        assert len(arrays["h_outcome"]) == meta["trials_done"]  # the history saved with it
    else:
        assert not out.exists(), "a run directory without a checkpoint cannot be resumed"
    # Resume (or, if it died before the directory existed, start again) until done.
    while True:
        extra = ("--resume",) if out.exists() else ()
        result = _train(setup["config"], out, setup["cache"], *extra)
        scenario.resumes += bool(extra)
        if result.returncode == 0:
            return scenario
        assert scenario.resumes < 3, result.stderr


def _same_run(out: Path, baseline: Path) -> None:
    assert (out / "history.csv").read_bytes() == (baseline / "history.csv").read_bytes()
    assert QTable.load(out / "qtable.npz").equals(QTable.load(baseline / "qtable.npz"))
    mine, theirs = _checkpoint(out), _checkpoint(baseline)
    assert mine[0].keys() == theirs[0].keys()
    assert all(np.array_equal(mine[0][k], theirs[0][k]) for k in mine[0])
    assert mine[1] == theirs[1]  # trials_done, RNG state, draw index, config digest
    summaries = [json.loads((d / "summary.json").read_text()) for d in (out, baseline)]
    for summary in summaries:
        summary.pop("wall_s", None)
    assert summaries[0] == summaries[1]


def _check_checkpoints(scenario: Scenario) -> None:
    counts = [t for _, t in scenario.seen]
    assert counts == sorted(counts), "a checkpoint went backwards"
    assert all(t % EVERY == 0 or t == TRIALS for t in counts), counts
    if scenario.on_disk is None:
        assert not counts
        return
    if scenario.signal == signal.SIGKILL:
        # The newest checkpoint written survives: at least the last one seen, and at
        # most one more interval (written between the last read and the kill).  As one
        # is written after every EVERY trials, the resume recomputes < EVERY trials.
        last_seen = counts[-1] if counts else 0
        assert scenario.on_disk % EVERY == 0 or scenario.on_disk == TRIALS
        assert last_seen <= scenario.on_disk <= last_seen + EVERY


def test_kill_and_sigint_at_random_moments_resume_to_the_same_run(setup):
    rng = np.random.Generator(np.random.PCG64(KILL_SEED))
    wall = float(setup["wall"])
    # SIGKILL: past a drawn trial count, then a drawn part of one checkpoint interval
    # (the uninterrupted run's time per interval), so the kill lands in the trial loop
    # at a random phase against the checkpoint writes, and always before the end.
    kill_at = (rng.uniform(0.3, 0.9, size=REPEATS) * TRIALS).astype(int)
    delays = rng.uniform(0.0, 1.0, size=REPEATS) * wall * EVERY / TRIALS
    at_trials = int(rng.uniform(0.3, 0.9) * TRIALS)
    scenarios = [
        Scenario(signal.SIGKILL, float(d), setup["root"] / f"kill{i}", at_trials=int(n))
        for i, (n, d) in enumerate(zip(kill_at, delays, strict=True))
    ] + [Scenario(signal.SIGINT, 0.0, setup["root"] / "sigint", at_trials=at_trials)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        done = list(pool.map(lambda s: _interrupt(s, setup), scenarios))
    report = [f"uninterrupted: {wall:.2f}s"]
    for scenario in done:
        last = scenario.seen[-1][1] if scenario.seen else None
        moment = f"{scenario.at_trials} trials + {scenario.delay:.3f}s"
        report.append(
            f"{signal.Signals(scenario.signal).name} at {moment}: exit {scenario.code}, "
            f"checkpoint {scenario.on_disk}, resumes {scenario.resumes}, "
            f"{len(scenario.seen)} checkpoints seen, the last at {last} trials"
        )
        _check_checkpoints(scenario)
        _same_run(scenario.out, setup["baseline"])
        if scenario.signal == signal.SIGKILL:
            # Killed in the loop and resumed once from a checkpoint past the drawn count
            # (a run that had finished, or had no checkpoint yet, would prove nothing).
            assert scenario.code == -signal.SIGKILL, report[-1]
            assert scenario.resumes == 1, report[-1]
            assert scenario.on_disk is not None and scenario.on_disk >= scenario.at_trials
        else:
            assert scenario.code == 130, scenario.stderr
            assert "Traceback" not in scenario.stderr
            stopped = [line for line in scenario.stderr.splitlines() if "interrupted" in line]
            assert len(stopped) == 1, scenario.stderr
            assert "--resume" in stopped[0]
            # Stopped in the trial loop, past the drawn count, with nothing to recompute.
            assert f"after {scenario.on_disk} trials" in stopped[0], stopped[0]
            assert at_trials <= scenario.on_disk < TRIALS
    print("\n".join(report))


# -- the sweep -----------------------------------------------------------------------------
def _sweep_available() -> bool:
    import importlib.util

    from training.cli import COMMANDS

    return (
        "sweep" in COMMANDS and importlib.util.find_spec("training.study.sweep.driver") is not None
    )


SWEEP_SEED = 20240602


def _sweep(setup: dict, out: Path) -> list[str]:
    return [sys.executable, "-m", "training.cli", "sweep", "--config", str(setup["config"]),
            "--units", "3", "--past", "1,2", "--seeds", "2", "--trials", "800", "--jobs", "1",
            "--cache-dir", str(setup["cache"]), "--no-plots", "--out", str(out)]  # fmt: skip


def _rows_without_wall(path: Path) -> list[dict[str, str]]:
    import csv

    with path.open(newline="", encoding="utf-8") as handle:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(handle)]


def _cell_without_wall(path: Path) -> dict:
    record = json.loads(path.read_text(encoding="utf-8"))
    record["row"].pop("wall_s", None)
    return record


@pytest.mark.skipif(not _sweep_available(), reason="snake-bullet sweep is not there yet")
def test_a_killed_sweep_keeps_its_finished_cells_and_ends_identical(setup):
    root = Path(setup["root"])
    baseline, killed = root / "sweep-baseline", root / "sweep-killed"
    started = time.perf_counter()
    result = subprocess.run(_sweep(setup, baseline), capture_output=True, text=True,
                            timeout=TIMEOUT, env=_env())  # fmt: skip
    wall = time.perf_counter() - started
    assert result.returncode == 0, result.stderr
    cells = sorted(p.name for p in (baseline / "cells").glob("*.json"))
    assert len(cells) == 4

    # Kill after a drawn number of finished cells (1..3) plus a drawn part of the next,
    # so there are finished cells to keep and one cell is cut short.
    rng = np.random.Generator(np.random.PCG64(SWEEP_SEED))
    finished = sorted(p.stat().st_mtime for p in (baseline / "cells").glob("*.json"))
    per_cell = min(b - a for a, b in itertools.pairwise(finished))
    done_before, extra = int(rng.integers(1, 4)), float(rng.uniform(0.1, 0.8)) * per_cell
    proc = subprocess.Popen(_sweep(setup, killed), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=_env())  # fmt: skip
    try:
        while proc.poll() is None and len(list((killed / "cells").glob("*.json"))) < done_before:
            time.sleep(0.01)
        time.sleep(extra)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    kept = {p.name: p.read_bytes() for p in (killed / "cells").glob("*.json")}
    for name in kept:  # every cell file on disk is whole (atomic writes)
        _cell_without_wall(killed / "cells" / name)

    result = subprocess.run(_sweep(setup, killed), capture_output=True, text=True,
                            timeout=TIMEOUT, env=_env())  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert f"({len(kept)} already done)" in result.stdout, (len(kept), result.stdout)
    for name, data in kept.items():  # finished cells are kept, not recomputed
        assert (killed / "cells" / name).read_bytes() == data, name
    assert sorted(p.name for p in (killed / "cells").glob("*.json")) == cells
    for name in cells:
        assert _cell_without_wall(killed / "cells" / name) == _cell_without_wall(
            baseline / "cells" / name
        ), name
    assert _rows_without_wall(killed / "results.csv") == _rows_without_wall(
        baseline / "results.csv"
    )
    assert len(kept) >= done_before
    print(f"sweep: uninterrupted {wall:.2f}s, killed {extra:.2f}s after cell {done_before}, "
          f"{len(kept)} of 4 kept")  # fmt: skip
