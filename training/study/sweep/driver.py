"""Learning sweep over body length N, action memory p and seed: resumable and parallel.

Every ``(N, p, seed)`` cell is one full training run of the paper's learner on
the cached backend.  Before any cell starts, the primitive cache of each small N
(at most ``PREFILL_MAX_PAIRS`` reachable pairs) is filled once, in parallel, with
every reachable ``(shape, target)`` pair: a cell at N = 9 reaches 98% of them, and
many cells share one N.  Larger N fill on demand inside the cells, which share the
cache's journal, so a primitive one cell simulated is read by the next.

On disk, ``DIR/sweep.json`` records the base config (without the four per-cell
keys), ``DIR/cells/<cell>.json`` holds one finished cell (its row, learning
curve and greedy rollout summary), and ``DIR/results.csv`` is regenerated from
the cell files after every finished cell.  All writes are atomic, so a killed
sweep loses only the cells that were running, and a rerun skips finished cells.

Executors: ``local`` (spawned worker processes, or in-process for one job) and
``ray`` (optional dependency; the same cells as Ray tasks, results written by
the driver, the prefilled cache shipped through the object store).

One cell (its config, its training run, its record) is :mod:`training.study.sweep.cells`;
``results.csv`` and the per-(N, p) summary are :mod:`training.report.sweep_results`.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from snake_bullet.cache.fill_ray import check_ray_address, import_ray, task_error
from snake_bullet.errors import ConfigError, RunDirError, expected
from snake_bullet.storage import atomic_write_text, check_writable_dir
from training.learner.config import TrainConfig, diff_configs
from training.report.sweep_results import BASE_COLUMNS, results_csv
from training.study.sweep.budget import BudgetRule
from training.study.sweep.cells import (
    ALIASING_EPISODES,
    CELL_KEYS,
    Cell,
    base_config,
    base_digest,
    base_mapping,
    quiet_worker,
    run_cell,
    run_cell_caught,
)
from training.study.sweep.cost import check_grid

FORMAT = "snake-bullet-sweep"
VERSION = 1
EXECUTORS = ("local", "ray")


def _stderr(message: str) -> None:
    print(message, file=sys.stderr)


class Sweep:
    """A sweep directory and the cells to run in it."""

    def __init__(
        self,
        out_dir: str | os.PathLike[str],
        config: TrainConfig,
        cells: Sequence[Cell],
        cache_dir: str | None = None,
        jobs: int | None = None,
        executor: str = "local",
        address: str | None = None,
        progress: bool = True,
        notify: Callable[[str], None] = _stderr,
        aliasing_episodes: int = ALIASING_EPISODES,
        budget: BudgetRule | None = None,
    ) -> None:
        if executor not in EXECUTORS:
            raise ConfigError(expected("executor", f"one of {EXECUTORS}", executor))
        if executor == "ray":
            check_ray_address(address)  # before anything is written or pre-filled
        if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
            raise ConfigError(expected("jobs", "an integer >= 1", jobs))
        if not cells:
            raise ConfigError(expected("sweep cells", "at least one", list(cells)))
        if (
            isinstance(aliasing_episodes, bool)
            or not isinstance(aliasing_episodes, int)
            or aliasing_episodes < 1
        ):
            raise ConfigError(expected("aliasing episodes", "an integer >= 1", aliasing_episodes))
        from snake_bullet.cache.fill import check_worker_start
        from training.run import check_train_feasible

        for units in sorted({c.units for c in cells}):  # the cache's own limits first
            trials = max(c.trials for c in cells if c.units == units)
            config_n = config.replace(**{"robot.units": units})
            check_train_feasible(config_n, jobs, trials=trials)
            # What each cell's worker builds first (either backend), refused here once.
            check_worker_start(config_n.body)
        self.budget = budget if budget is not None else BudgetRule()
        # Validates every cell and refuses a grid that cannot run, before anything runs.
        self.estimate = check_grid(config, cells, jobs or os.cpu_count() or 1, self.budget)
        self.aliasing_episodes = aliasing_episodes
        self.out = Path(out_dir)
        try:  # now, not after the cache pre-fill and the first cells
            check_writable_dir(self.out)
        except OSError as exc:
            raise RunDirError(
                f"cannot write sweep directory {str(self.out)!r}: {exc.strerror or exc}"
            ) from None
        self.config, self.cells = config, list(cells)
        self.base = base_mapping(config)
        self.digest = base_digest(config)
        self.cache_dir = cache_dir
        self.jobs = jobs or os.cpu_count() or 1
        self.executor, self.address = executor, address
        self.progress, self.notify = progress, notify
        self.cells_dir = self.out / "cells"
        self.timings: dict[str, float] = {}
        self._check_directory()  # a resume refused now, before any line about its cells
        cap = min(c.trials for c in cells)
        if self.budget.kind == "plateau" and self.budget.min_trials > cap:
            raise ConfigError(  # it used to be announced, then capped without a word
                f"budget plateau: its minimum of {self.budget.min_trials:,} trials "
                f"(--min-trials) is above the cells' trial cap of {cap:,} (--trials); raise "
                "--trials or lower --min-trials"
            )

    # -- directory ------------------------------------------------------------------
    @property
    def manifest_path(self) -> Path:
        return self.out / "sweep.json"

    @property
    def results_path(self) -> Path:
        return self.out / "results.csv"

    def cell_path(self, cell: Cell) -> Path:
        return self.cells_dir / f"{cell.name}.json"

    def _claim_directory(self) -> None:
        """Write the manifest, or refuse a directory made with a different base config."""
        if not self._check_directory():
            manifest = {
                "format": FORMAT,
                "version": VERSION,
                "base_digest": self.digest,
                "cell_keys": list(CELL_KEYS),
                "base_config": self.base,
                "budget": self.budget.to_dict(),
            }
            text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
            atomic_write_text(self.manifest_path, text)

    def _check_directory(self) -> bool:
        """Refuse a directory made with a different base config or budget rule (called
        first, from ``__init__``: before any line about its cells); whether it has one."""
        if self.manifest_path.exists():
            try:
                manifest = json.loads(self.manifest_path.read_text(encoding="utf-8"))
                old = base_config(manifest["base_config"])
            except (ValueError, KeyError, TypeError, ConfigError) as exc:
                raise RunDirError(
                    f"{self.manifest_path}: unreadable sweep manifest ({exc})"
                ) from None
            if manifest.get("base_digest") != self.digest:
                keys = diff_configs(old, base_config(self.base))
                raise RunDirError(
                    f"{self.out} holds a sweep with a different config (differs in "
                    f"{', '.join(keys) or 'format'}); use another --out or the same --config"
                )
            try:
                held = BudgetRule.from_dict(manifest.get("budget"))
            except ConfigError as exc:
                raise RunDirError(f"{self.manifest_path}: unreadable budget rule ({exc})") from None
            if held != self.budget:
                raise RunDirError(
                    f"{self.out} holds a sweep run under the budget rule {held.describe()}; "
                    f"this call asks for {self.budget.describe()}; a sweep never mixes two "
                    "rules: use another --out or the same --budget"
                )
            return True
        return False

    def load_records(self) -> dict[str, dict[str, Any]]:
        """Every readable finished cell in the directory, by cell name."""
        records: dict[str, dict[str, Any]] = {}
        if not self.cells_dir.is_dir():
            return records
        for path in sorted(self.cells_dir.glob("*.json")):
            try:
                record = json.loads(path.read_text(encoding="utf-8"))
                if record.get("format") != FORMAT or record.get("base_digest") != self.digest:
                    raise ValueError("not a cell of this sweep")
                cell = Cell(**record["cell"])
                row = record["row"]
                if path.name != f"{cell.name}.json" or not all(c in row for c in BASE_COLUMNS):
                    raise ValueError("inconsistent cell record")
            except (ValueError, KeyError, TypeError) as exc:
                self.notify(f"sweep: ignoring {path} ({exc}); the cell will run again")
                continue
            records[cell.name] = record
        return records

    def pending(self) -> list[Cell]:
        done = self.load_records()
        return [c for c in self.cells if c.name not in done]

    def _write_results(self, records: dict[str, dict[str, Any]]) -> None:
        atomic_write_text(self.results_path, results_csv(r["row"] for r in records.values()))

    def _record(self, records: dict[str, dict[str, Any]], record: dict[str, Any]) -> None:
        cell = Cell(**record["cell"])
        record = {"format": FORMAT, "version": VERSION, "base_digest": self.digest, **record}
        atomic_write_text(self.cell_path(cell), json.dumps(record, indent=1) + "\n")
        records[cell.name] = record
        self._write_results(records)

    # -- pre-fill -------------------------------------------------------------------
    def prefill(self, cells: Sequence[Cell]) -> dict[int, int]:
        """Fill each N's cache once with every reachable pair; returns simulated counts."""
        units = sorted({c.units for c in cells})
        return prefill_each(
            self.config, units, self.cache_dir, self.jobs, self.progress, self.notify
        )

    # -- running --------------------------------------------------------------------
    def run(self) -> list[dict[str, Any]]:
        """Run every pending cell; returns the rows of all cells of this plan."""
        from tqdm import tqdm

        self._claim_directory()
        records = self.load_records()
        todo = [c for c in self.cells if c.name not in records]
        if records:
            self._write_results(records)
        t0 = time.perf_counter()
        self.prefill(todo)
        self.timings["prefill_s"] = time.perf_counter() - t0
        failures: list[str] = []
        t0 = time.perf_counter()
        with tqdm(
            total=len(self.cells),
            initial=len(self.cells) - len(todo),
            desc="cells",
            unit="cell",
            file=sys.stderr,
            disable=not self.progress or None,
        ) as bar:

            def done(
                record: dict[str, Any] | None, cell: Cell, error: BaseException | None
            ) -> None:
                if error is not None:
                    failures.append(f"{cell.name}: {type(error).__name__}: {error}")
                    self.notify(f"sweep: cell {cell.name} failed: {error}")
                elif record is not None:
                    self._record(records, record)
                bar.update(1)

            if todo:
                runner = self._run_ray if self.executor == "ray" else self._run_local
                runner(todo, done)
        self.timings["cells_s"] = time.perf_counter() - t0
        if failures:
            raise RunDirError(
                f"{len(failures)} of {len(todo)} cells failed (finished cells are kept; rerun "
                f"to retry): {failures[0]}"
            )
        names = {c.name for c in self.cells}
        return [r["row"] for name, r in sorted(records.items()) if name in names]

    def _task(self, cell: Cell) -> tuple[dict[str, Any], Cell, str | None, int, dict[str, Any]]:
        return (self.base, cell, self.cache_dir, self.aliasing_episodes, self.budget.to_dict())

    def _run_local(self, todo: list[Cell], done: Callable[..., None]) -> None:
        if self.jobs == 1:
            for cell in todo:
                _, record, error = run_cell_caught(self._task(cell))
                done(record, cell, error)
            return
        from concurrent.futures import as_completed

        from snake_bullet import workers

        # A worker that cannot start or dies ends the sweep once (finished cells are kept);
        # leaving the block terminates the workers at once, so an interrupted sweep stops
        # now instead of finishing (and then discarding) the running cells.
        pool = workers.start_pool(min(self.jobs, len(todo)), quiet_worker)
        try:
            futures = [workers.submit(pool, run_cell_caught, self._task(c)) for c in todo]
            for future in as_completed(futures):
                cell, record, error = workers.result(future, what="a sweep cell")
                done(record, cell, error)
        finally:
            workers.terminate(pool)

    def _run_ray(self, todo: list[Cell], done: Callable[..., None]) -> None:
        ray = import_ray()
        started = False
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, log_to_driver=False)
            else:
                ray.init(num_cpus=self.jobs, log_to_driver=False)
            started = True
        try:
            shipped = {}
            for units in sorted({c.units for c in todo}):
                payload = self._cache_bytes(units)
                shipped[units] = ray.put(payload) if payload is not None else None
            task = ray.remote(num_cpus=1, max_retries=0)(run_cell)  # a cell fails once
            refs = {
                task.remote(
                    self.base,
                    c,
                    self.cache_dir,
                    shipped[c.units],
                    self.aliasing_episodes,
                    self.budget.to_dict(),
                ): c
                for c in todo
            }
            waiting = list(refs)
            while waiting:
                ready, waiting = ray.wait(waiting, num_returns=1)
                cell = refs[ready[0]]
                try:
                    record = ray.get(ready[0])
                except ray.exceptions.RayError as exc:  # one line for the cell; go on
                    done(None, cell, task_error(exc, f"cell {cell.name}"))
                else:
                    done(record, cell, None)
        finally:
            if started:
                ray.shutdown()

    def _cache_bytes(self, units: int) -> bytes | None:
        if self.config.backend != "cached":
            return None
        from snake_bullet.cache.memo import PrimitiveCache

        config = self.config.replace(**{"robot.units": units})
        cache = PrimitiveCache(config.body, self.cache_dir, notify=lambda m: None)
        return cache.path.read_bytes() if cache.path.exists() else None


def prefill_each(
    config: TrainConfig,
    units: Iterable[int],
    cache_dir: str | None = None,
    jobs: int | None = None,
    progress: bool = True,
    notify: Callable[[str], None] = _stderr,
) -> dict[int, int]:
    """For each N with at most :data:`PREFILL_MAX_PAIRS` reachable pairs, simulate (in
    ``jobs`` processes, through :func:`snake_bullet.cache.fill.prefill`) every one the cache
    lacks; returns how many per N.  Larger N fill on demand in the cells.  A no-op for
    the ``full`` backend."""
    from snake_bullet.cache import fill
    from snake_bullet.cache.memo import PrimitiveCache
    from snake_bullet.propagation import reachable_pair_count
    from training.learner.assembly import PREFILL_MAX_PAIRS, make_graph, should_prefill

    if config.backend != "cached":
        return {}
    simulated: dict[int, int] = {}
    for n in sorted(set(units)):
        config_n = config.replace(**{"robot.units": n})
        if not should_prefill(config_n):
            task = config_n.task
            pairs = reachable_pair_count(task.shape(n), task.actions_deg, task.joint_limit_deg)
            notify(
                f"prefill: N={n} has {'an uncounted number of' if pairs is None else f'{pairs:,}'}"
                f" reachable pairs (prefill limit {PREFILL_MAX_PAIRS:,}); its cells fill on demand"
            )
            continue
        cache = PrimitiveCache(config_n.body, cache_dir)
        try:
            simulated[n] = fill.prefill(
                cache, make_graph(config_n), jobs, progress, desc=f"prefill N={n}"
            )  # which also folds the journal into the base
        finally:
            cache.close()
    return simulated
