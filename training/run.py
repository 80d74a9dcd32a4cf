"""A training run on disk: config, checkpoints, history, Q-table, summary and figures.

Layout of a run directory::

    config.toml          the resolved config (what --resume compares against)
    checkpoint.sbc       trainer state at the last trial boundary (checked container)
    history.csv          trial, outcome, steps, return
    qtable.npz           the Q-table (checked container around an .npz payload)
    summary.json         trials, success rate over the last 10%, greedy result
    learning_curve.png   Fig. 6: successes per 50 trials
    locomotion.png       Fig. 7: the greedy gait

Every file goes through the atomic writer, so a ``kill -9`` at any moment
leaves the last checkpoint intact; ``resume`` restarts from it and gives the
same history as an uninterrupted run.

Why one module of ~530 lines: the run directory's layout, its checkpoint writer and
the train/evaluate drivers share the same invariants (what a crash may leave, what a
resume compares); ``evaluate --units M`` (transfer) already lives in
:mod:`training.study.transfer.rollout`.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from snake_bullet.cache import fill
from snake_bullet.cache.cost import (
    check_feasible,
    describe_seconds,
    estimated_seconds,
    faster_engine_hint,
)
from snake_bullet.cache.fill import default_jobs
from snake_bullet.configio import from_mapping
from snake_bullet.errors import ConfigError, RunDirError, SnakeBulletError
from snake_bullet.sim.provenance import provenance
from snake_bullet.storage import (
    atomic_write_text,
    check_writable_dir,
    check_writable_file,
    read_checked_arrays,
    write_checked_arrays,
)
from training.learner.assembly import should_prefill
from training.learner.config import TrainConfig, diff_configs, load_config
from training.learner.metrics import outcome_counts, rate_per, success_rate_last
from training.learner.qtable import QTable
from training.learner.task import OUTCOMES, SUCCESS
from training.learner.trainer import History, Trainer
from training.learners.base import LEARNER_FILE, learner_record, make_learner
from training.report import plots

CHECKPOINT = "checkpoint.sbc"
CHECKPOINT_KIND, CHECKPOINT_VERSION = "checkpoint", 1


def history_csv(history: History) -> str:
    out = io.StringIO()
    out.write("trial,outcome,steps,return\n")
    for i, (o, s, r) in enumerate(
        zip(history.outcome, history.steps, history.returns, strict=True), start=1
    ):
        out.write(f"{i},{OUTCOMES[o]},{s},{r:g}\n")
    return out.getvalue()


class _Writer:
    """At most one background write at a time, on a plain (non-daemon) thread, so an
    exiting interpreter still finishes it; its exception is raised by :meth:`wait`."""

    def __init__(self) -> None:
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    def start(self, write: Callable[[], None]) -> None:
        self.wait()

        def target() -> None:
            try:
                write()
            except BaseException as exc:  # re-raised in the owning thread
                self._error = exc

        self._thread = threading.Thread(target=target, name="checkpoint-writer")
        self._thread.start()

    def wait(self) -> None:
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self._error is not None:
            error, self._error = self._error, None
            raise error


class Run:
    """One run directory; refuses to overwrite results and to resume a different config."""

    def __init__(self, directory: str | Path, config: TrainConfig, *, resume: bool = False) -> None:
        self.dir = Path(directory)
        self.config = config
        self.checkpoint = self.dir / CHECKPOINT
        self._loaded: tuple[dict[str, Any], dict[str, Any]] | None = None  # arrays, meta
        if self.dir.exists() and not self.dir.is_dir():
            raise RunDirError(f"run directory {str(self.dir)!r} is a file; choose another --out")
        if resume:
            if not self.checkpoint.is_file():
                raise RunDirError(f"cannot resume: {str(self.dir)!r} has no {CHECKPOINT}")
            saved = load_config(self.dir / "config.toml")
            differing = [k for k in diff_configs(saved, config) if k != "learning.trials"]
            if differing:
                raise RunDirError(
                    f"cannot resume {str(self.dir)!r} with a different config; differing keys: "
                    + ", ".join(differing)
                )
            self._check_written_with(saved)
        elif self.dir.exists() and any(self.dir.iterdir()):
            raise RunDirError(
                f"run directory {str(self.dir)!r} already exists; pass --resume "
                "to continue it or choose another --out"
            )
        else:  # refuse now, not after the cache pre-fill, if it cannot be created
            ancestor = next(p for p in (self.dir.parent, *self.dir.parent.parents) if p.exists())
            if not ancestor.is_dir():
                raise RunDirError(
                    f"cannot create run directory {str(self.dir)!r}: {str(ancestor)!r} is "
                    "not a directory"
                )
        try:  # what create() and the checkpoints will do, tried now (os.access passes root)
            check_writable_dir(self.dir)
        except OSError as exc:
            raise RunDirError(
                f"cannot write run directory {str(self.dir)!r}: {exc.strerror or exc}"
            ) from None
        self.resume = resume
        self._writer = _Writer()

    def _check_written_with(self, saved: TrainConfig) -> None:
        """Refuse, before any work, a run whose ``config.toml`` no longer matches the config
        its checkpoint was written with (a hand edit), naming the differing keys; every
        ``evaluate`` mode and ``train --resume`` open a run through here.  The checkpoint
        read is kept for :meth:`load_checkpoint`."""
        self._loaded = read_checked_arrays(
            self.checkpoint, kind=CHECKPOINT_KIND, version=CHECKPOINT_VERSION
        )
        meta = self._loaded[1]
        if meta.get("config_digest") == saved.digest(exclude_trials=True):
            return
        try:
            written = from_mapping(TrainConfig, meta["config"])
            keys = [k for k in diff_configs(written, saved) if k != "learning.trials"]
            differing = "differing keys: " + (", ".join(keys) or "none (another release?)")
        except (KeyError, TypeError, SnakeBulletError):  # a checkpoint from before "config"
            differing = f"checkpoint digest {meta.get('config_digest')!r}"
        raise RunDirError(
            f"{str(self.dir)!r}: its checkpoint was written by a different config than its "
            f"config.toml now holds ({differing}); restore config.toml, or train a new run"
        )

    @classmethod
    def open_existing(cls, directory: str | Path) -> Run:
        """A run directory that ``train`` wrote, under its own ``config.toml``: to read its
        checkpoint and Q-table and rewrite its evaluation (``evaluate``)."""
        run_dir = Path(directory)
        if not (run_dir / "config.toml").is_file():
            raise RunDirError(f"{str(run_dir)!r} is not a run directory (no config.toml)")
        if not (run_dir / CHECKPOINT).is_file():
            raise RunDirError(f"{str(run_dir)!r} is not a complete run directory (no {CHECKPOINT})")
        return cls(run_dir, load_config(run_dir / "config.toml"), resume=True)

    def create(self, trainer: Trainer) -> None:
        """Create the directory all at once with ``config.toml`` and a trial-0 checkpoint.

        Both are written into a hidden sibling that is then renamed, so a crash leaves
        either no run directory or one that ``--resume`` accepts, never one that refuses
        both a fresh start and a resume.
        """
        staging = self.dir.parent / f".{self.dir.name}.{os.getpid()}-{time.time_ns()}.new"
        try:
            self.dir.parent.mkdir(parents=True, exist_ok=True)
            staging.mkdir()
        except OSError as exc:
            raise RunDirError(
                f"cannot create run directory {str(self.dir)!r}: {exc.strerror or exc}"
            ) from None
        try:
            atomic_write_text(staging / "config.toml", self.config.to_toml())
            self.save_checkpoint(trainer, staging / CHECKPOINT)
            try:
                os.rename(staging, self.dir)  # replaces an empty directory, never a full one
            except OSError as exc:
                raise RunDirError(
                    f"cannot create run directory {str(self.dir)!r}: {exc.strerror or exc}"
                ) from None
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise

    # -- checkpoints --------------------------------------------------------------
    def save_checkpoint(
        self, trainer: Trainer, path: Path | None = None, *, background: bool = False
    ) -> None:
        """Snapshot the trainer now and write it atomically.

        ``background`` hands the write (serialising, checksum, two fsyncs: most of a
        checkpoint's cost) to :class:`_Writer` and returns; learning goes on while the
        disk syncs.  Writes stay in order and at most one is in flight, so after a
        kill the file on disk is the last or the one before the last requested;
        :meth:`flush` waits for it.
        """
        arrays, meta = trainer.state_arrays()  # copies: the trainer may go on at once

        def write() -> None:
            write_checked_arrays(
                path or self.checkpoint,
                arrays,
                kind=CHECKPOINT_KIND,
                version=CHECKPOINT_VERSION,
                meta=meta,
            )

        self._writer.wait()
        if background:
            self._writer.start(write)
        else:
            write()
        trainer.backend.save()  # the primitives simulated so far survive a kill too

    def flush(self) -> None:
        """Wait for a background checkpoint write (and raise its error, if it failed)."""
        self._writer.wait()

    def load_checkpoint(self, trainer: Trainer) -> None:
        """Restore the trainer from the checkpoint, which must have been written by this
        run's config (``evaluate --engine`` rolls it out on another engine)."""
        loaded, self._loaded = self._loaded, None
        arrays, meta = loaded or read_checked_arrays(
            self.checkpoint, kind=CHECKPOINT_KIND, version=CHECKPOINT_VERSION
        )
        digest = self.config.digest(exclude_trials=True)
        if meta.get("config_digest") != digest:
            raise RunDirError(
                f"cannot resume {str(self.dir)!r}: its checkpoint was written by a different "
                f"config (expected digest {digest}, got {meta.get('config_digest')!r}); was "
                "config.toml edited by hand?"
            )
        trainer.load_state_arrays(arrays, meta)

    # -- results ------------------------------------------------------------------
    def write_results(self, trainer: Trainer, wall_s: float | None = None) -> dict[str, Any]:
        cfg = trainer.config
        atomic_write_text(self.dir / "history.csv", history_csv(trainer.history))
        trainer.qtable.save(self.dir / "qtable.npz")
        plots.learning_curve(
            trainer.history.successes(),
            self.dir / "learning_curve.png",
            f"N={cfg.robot.units}, p={cfg.encoding.past}, seed={cfg.learning.seed}",
        )
        return self.write_evaluation(trainer, wall_s)

    def write_evaluation(
        self, trainer: Trainer, wall_s: float | None = None, greedy: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        cfg = trainer.config
        greedy = greedy if greedy is not None else trainer.greedy_rollout()
        plots.locomotion(
            greedy,
            cfg.task.goal,
            cfg.task.goal_radius,
            trainer.spec.link_length,
            cfg.physics.control_dt,
            self.dir / "locomotion.png",
            f"greedy policy, N={cfg.robot.units}, p={cfg.encoding.past}",
        )
        history = trainer.history
        summary = {
            "trials": len(history),
            "success_rate_last_10pct": success_rate_last(history.outcome),
            "success_rate_per_1000": [
                {"trials": t, "rate": r} for t, r in rate_per(history.outcome)
            ],
            "outcomes": outcome_counts(history.outcome),
            "agent_steps": int(sum(history.steps)),
            "greedy": {
                "outcome": greedy["outcome"],
                "steps": greedy["steps"],
                "final_distance_m": round(greedy["final_distance"], 4),
            },
            "qtable": {
                "kind": trainer.qtable.kind,
                "states": trainer.qtable.n_states,
                "memory_bytes": trainer.qtable.memory_bytes,
                "visited_states": trainer.qtable.visited_states(),
            },
            "backend": cfg.backend,
            **provenance(cfg.physics),  # what made the numbers: engine, its version, physics
        }
        if wall_s is not None:
            summary["wall_s"] = round(wall_s, 2)
        atomic_write_text(self.dir / "summary.json", json.dumps(summary, indent=2) + "\n")
        return summary


@contextmanager
def _stop_on_sigint(trainer: Trainer) -> Iterator[None]:
    """First Ctrl-C asks the trainer to stop at the next trial boundary."""
    previous = signal.getsignal(signal.SIGINT)

    def handler(signum: int, frame: Any) -> None:
        trainer.stop_requested = True

    try:
        signal.signal(signal.SIGINT, handler)
    except ValueError:  # not in the main thread: leave Ctrl-C alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Interrupted(Exception):
    """Raised after a clean, checkpointed stop on SIGINT."""


def train(
    config: TrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    cache_dir: str | None = None,
    jobs: int | None = None,
    progress: Callable[[int, int, int], None] | None = None,
    prefill: bool | None = None,
    notify: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a training run into ``out``; returns the summary.  ``notify`` is
    handed the feasibility check's note (a run that may take hours) before any work.

    On the cached backend missing primitives are simulated by ``jobs`` workers
    (default: all cores) and journaled as they come: all reachable pairs first with
    ``prefill``, else only those the run reaches, on demand.  ``None`` chooses by the
    pair count (:func:`training.learner.task.should_prefill`; docs/cache.md
    compares the two).
    """
    if prefill is None:
        prefill = should_prefill(config)
    note = check_train_feasible(config, jobs, prefill)
    if note is not None and notify is not None:
        notify(note)
    run = Run(out, config, resume=resume)
    start = time.perf_counter()
    with Trainer(config, cache_dir=cache_dir, jobs=default_jobs(jobs)) as trainer:
        if resume:
            run.load_checkpoint(trainer)
        if prefill and config.backend == "cached":
            prefill_cache(trainer, jobs)
        if not resume:  # only now: a failed start (cache, physics) leaves nothing behind
            run.create(trainer)

        every = config.learning.checkpoint_every
        # Progress more often than checkpoints (every trial on the slow continuous backend); the
        # chunk divides the checkpoint interval, so checkpoints stay at its multiples.
        chunk = 1 if config.backend == "continuous" else math.gcd(every, 50)

        def on_chunk(t: Trainer, n: int) -> None:
            done = len(t.history)
            if done % every == 0 or done == config.learning.trials:
                run.save_checkpoint(t, background=True)
            if progress is not None:
                progress(done, n, t.history.outcome[-50:].count(SUCCESS))

        trainer.stop_requested = False
        plots.import_in_background()  # matplotlib loads while the trials run
        try:
            with _stop_on_sigint(trainer):
                trainer.learn(on_chunk=on_chunk, chunk=chunk)
            run.flush()
            if trainer.stop_requested:
                run.save_checkpoint(trainer)
                raise Interrupted(
                    f"interrupted after {len(trainer.history)} trials; checkpoint saved. Resume "
                    f"with: snake-bullet train --out {run.dir} --resume"
                )
            return run.write_results(trainer, time.perf_counter() - start)
        except KeyboardInterrupt:  # outside the trial loop (a checkpoint write, the results)
            run.flush()
            _, meta = read_checked_arrays(
                run.checkpoint, kind=CHECKPOINT_KIND, version=CHECKPOINT_VERSION
            )
            raise Interrupted(
                f"interrupted; the checkpoint at {meta['trials_done']} trials is kept. Resume "
                f"with: snake-bullet train --out {run.dir} --resume"
            ) from None


def train_learner(
    config: TrainConfig, learner: str, out: str | Path, *, cache_dir: str | None = None
) -> dict[str, Any]:
    """Train a learner other than the paper's (``train --learner NAME``) into ``out``.

    Written all at once (a hidden sibling renamed into place), so a failure leaves no run
    directory: ``config.toml``, ``learner.json`` (which learner, for loading), what the
    learner saves (its table, model or parameters), ``history.csv`` and ``summary.json``.
    These runs are not checkpointed; ``--resume`` is the paper learner's.
    """
    record = learner_record(learner)
    record.require()
    run = Run(out, config)  # the same refusals as the paper's runs, before any work
    start = time.perf_counter()
    staging = run.dir.parent / f".{run.dir.name}.{os.getpid()}-{time.time_ns()}.new"
    with make_learner(learner, config, cache_dir) as model:
        model.fit()
        greedy = model.greedy_rollout()
        history = model.history
        summary: dict[str, Any] = {
            "learner": learner,
            "trials": len(history),
            "success_rate_last_10pct": success_rate_last(history.outcome) if history else None,
            "outcomes": outcome_counts(history.outcome),
            "greedy": {"outcome": greedy["outcome"], "steps": greedy["steps"]},
            "backend": config.backend,
            "primitives_simulated": model.primitives_simulated,
            "wall_s": round(time.perf_counter() - start, 2),
        }
        try:
            run.dir.parent.mkdir(parents=True, exist_ok=True)
            staging.mkdir()
            atomic_write_text(staging / "config.toml", config.to_toml())
            atomic_write_text(staging / LEARNER_FILE, json.dumps({"learner": learner}) + "\n")
            model.save(staging)
            atomic_write_text(staging / "history.csv", history_csv(history))
            atomic_write_text(staging / "summary.json", json.dumps(summary, indent=2) + "\n")
            os.rename(staging, run.dir)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return summary


def prefill_cache(trainer: Trainer, jobs: int | None = None) -> int:
    """Simulate every reachable primitive missing from the trainer's cache, in parallel."""
    from snake_bullet.backends import CachedBackend

    if not isinstance(trainer.backend, CachedBackend):
        return 0
    return fill.prefill(trainer.backend.cache, trainer.graph, jobs)


#: A cached-backend run on demand is refused when its worst case needs more physics than
#: this (CPU-hours over the workers); from ``NOTE_HOURS`` on it says how long it may take.
MAX_ON_DEMAND_HOURS = 10.0
NOTE_HOURS = 1.0


def check_train_feasible(
    config: TrainConfig,
    jobs: int | None = None,
    prefill: bool | None = None,
    trials: int | None = None,
) -> str | None:
    """Refuse, before any work, a cached-backend run that cannot finish; return a note
    (naming a faster engine where one exists) when it may take hours.

    A prefilled run fills the whole reachable graph, so its pair count is bounded
    (:func:`snake_bullet.cache.cost.check_feasible`).  On demand only the pairs the run
    reaches are simulated: at worst a new mirror couple every step, ``trials`` trials of
    ``task.max_steps`` steps, and never more than the reachable pairs.  That worst case
    in the engine's cost model (:func:`snake_bullet.cache.cost.estimated_seconds`) is
    what is refused past :data:`MAX_ON_DEMAND_HOURS`.  A PyBullet body too long for its
    solver is refused earlier, when the config's :class:`~snake_bullet.sim.body.Body` is
    made.  Last, a cached-backend config's world is built once here
    (:func:`snake_bullet.cache.fill.check_worker_start`), so that what the simulating
    workers would refuse is refused before any of them starts, or anything is written.
    """
    if config.backend != "cached":
        return None
    note = _on_demand_note(config, jobs, prefill, trials)
    fill.check_worker_start(config.body)
    return note


def _on_demand_note(
    config: TrainConfig, jobs: int | None, prefill: bool | None, trials: int | None
) -> str | None:
    """:func:`check_train_feasible`'s bounds for the cached backend."""
    task, units, physics = config.task, config.robot.units, config.physics
    workers = default_jobs(jobs)
    reachable = config.reachable_pairs
    if prefill or (prefill is None and should_prefill(config)):
        check_feasible(
            config.start_shape,
            task.actions_deg,
            task.joint_limit_deg,
            workers,
            what="a prefilled cached-backend run",
            physics=physics,
            pairs=reachable,
        )
        return None
    trials = config.learning.trials if trials is None else trials
    pairs = 2 * trials * task.max_steps
    if reachable is not None:
        pairs = min(pairs, reachable)
    seconds = estimated_seconds(pairs, units, workers, physics)
    if seconds <= NOTE_HOURS * 3600:
        return None
    counted = "uncounted" if reachable is None else f"{reachable:,}"
    worst = (
        f"N={units} on demand may need up to {pairs // 2:,} primitives ({trials:,} trials "
        f"of up to {task.max_steps} steps; {counted} reachable pairs), about "
        f"{describe_seconds(seconds)} of {physics.engine} physics with {workers} job(s)"
    )
    hint = faster_engine_hint(pairs, units, workers, physics)
    if seconds > MAX_ON_DEMAND_HOURS * 3600:
        raise ConfigError(
            f"a cached-backend run cannot finish: {worst}, over the {MAX_ON_DEMAND_HOURS:g} h "
            f"limit{hint}; or use fewer --trials or a smaller --units"
        )
    return f"note: {worst} at worst{hint}"


@contextmanager
def _saved_policy(run: Run, config: TrainConfig, cache_dir: str | None) -> Iterator[Trainer]:
    """A trainer holding ``run``'s checkpoint and Q-table, on ``config``'s backend."""
    check_train_feasible(config, trials=1)  # one greedy rollout
    with Trainer(config, cache_dir=cache_dir, jobs=default_jobs(None)) as trainer:
        run.load_checkpoint(trainer)
        if (run.dir / "qtable.npz").is_file():
            trainer.qtable = QTable.load(run.dir / "qtable.npz", config.learning.qtable_budget_mb)
        yield trainer


def _engine_config(run: Run, engine: str | None) -> TrainConfig:
    return run.config if engine is None else run.config.replace(**{"physics.engine": engine})


def evaluate(
    directory: str | Path,
    cache_dir: str | None = None,
    gif: str | Path | None = None,
    engine: str | None = None,
) -> dict[str, Any]:
    """Reload a finished run's Q-table and rewrite its locomotion figure and summary
    (rolled out on ``engine`` when given, else on the run's own)."""
    run = Run.open_existing(directory)  # checks the run directory is writable, too
    config = _engine_config(run, engine)
    if gif is not None:
        try:  # before the rollout: the GIF is written last
            check_writable_file(gif)
        except OSError as exc:
            raise RunDirError(f"cannot write {str(gif)!r}: {exc.strerror or exc}") from None
    with _saved_policy(run, config, cache_dir) as trainer:
        greedy = trainer.greedy_rollout()  # once, for the figure, the summary and the GIF
        summary = run.write_evaluation(trainer, greedy=greedy)
        if gif is not None:
            from snake_bullet.render.frames import write_gif
            from training.report.rendering import render_rollout_frames

            write_gif(
                render_rollout_frames(config, greedy["poses"], greedy["shapes"]),
                gif,
                fps=2 / config.physics.control_dt,
            )
        return summary


def watch(
    directory: str | Path,
    *,
    speed: float = 1.0,
    cache_dir: str | None = None,
    engine: str | None = None,
) -> dict[str, Any]:
    """Play a finished run's greedy rollout in PyBullet's GUI window at ``speed`` × real
    time (one control step per ``control_dt / speed`` s), then close the window.

    Writes nothing into the run.  Without a display it raises a one-line
    ``ConfigError`` before loading anything.  Returns the greedy result as
    ``summary.json`` has it (``outcome``, ``steps``, ``final_distance_m``).
    """
    from snake_bullet.render import viewer
    from training.report.rendering import watch_rollout

    viewer.step_period(1.0, speed)  # a bad speed, then no display: refused up front
    viewer.require_display()
    run = Run.open_existing(directory)
    config = _engine_config(run, engine)
    with _saved_policy(run, config, cache_dir) as trainer:
        greedy = trainer.greedy_rollout()
    watch_rollout(config, greedy["poses"], greedy["shapes"], speed=speed)
    return {
        "outcome": greedy["outcome"],
        "steps": greedy["steps"],
        "final_distance_m": round(greedy["final_distance"], 4),
    }


__all__ = [
    "SUCCESS",
    "Interrupted",
    "Run",
    "check_train_feasible",
    "evaluate",
    "prefill_cache",
    "train",
    "watch",
]
