"""Simulating primitives in bulk: worker pools, progress with an ETA, and the one prefill.

Three callers simulate many primitives: ``cache fill`` and a sweep's optional
prefill (every reachable pair, :func:`prefill`), and a training run or rollout
that meets a missing pair (:class:`OnDemand`, used by the cached backend).  All
go through :class:`Simulator`: ``jobs`` *spawned* worker processes (a forked
PyBullet client is not safe; :mod:`snake_bullet.workers`: a worker that cannot start or
dies fails the command once), or this process for one job.  What a worker checks at
start is checked here first (:func:`check_worker_start`).  Results are added to
the :class:`~snake_bullet.cache.memo.PrimitiveCache` as they arrive, which
journals them at once, so a killed fill keeps what it finished.

While a pool is open, SIGTERM raises :class:`KeyboardInterrupt` in the main
thread, so the pool is terminated and joined on the way out (a plain SIGTERM
used to leave leaked-semaphore warnings from the workers' resource tracker).

On demand: a miss is simulated together with the missing pairs just ahead of it
in the propagation graph (breadth first from the successor, up to
``lookahead``), the needed one first; the trainer goes on as soon as *its* pair
is back, while the workers finish the look-ahead.  Every primitive is a pure
function of its pair (``BulletWorld.reset`` rebuilds the world), so the order never
changes a value and an on-demand run equals a prefilled one.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from snake_bullet import workers
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.cache.primitive import Key, Value, canonical_pairs, simulate_primitive
from snake_bullet.interrupts import sigterm_as_interrupt
from snake_bullet.propagation import (
    PropagationState,
    ShapeGraph,
    propagate,
    reachable_pair_count,
    reachable_pairs,
    within_limit,
)
from snake_bullet.sim.body import Body

Result = tuple[Key, Value]
#: Longest wait for one primitive from a worker (a dead worker would otherwise hang us).
WAIT_SECONDS = 300.0

# -- workers ----------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(body: Body, coast: float) -> None:
    from snake_bullet.sim.engines import make_world

    # Ctrl-C and SIGTERM are the parent's to handle; it terminates the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER["world"] = make_world(body)
    _WORKER["coast"] = coast


def _simulate_chunk(chunk: list[Key]) -> list[Result]:
    return simulate_in(_WORKER["world"], _WORKER["coast"], chunk)


def simulate_in(world: Any, coast: float, chunk: Sequence[Key]) -> list[Result]:
    """The primitives of ``chunk``, in order, in ``world`` (any executor's inner loop)."""
    return [(key, simulate_primitive(world, key[0], key[1], coast)) for key in chunk]


def chunked(pairs: Sequence[Key], size: int) -> list[list[Key]]:
    """``pairs`` cut into consecutive lists of ``size`` (the last may be shorter)."""
    return [list(pairs[i : i + size]) for i in range(0, len(pairs), size)]


class Simulator:
    """``jobs`` spawned PyBullet workers, or this process for one job (a context manager)."""

    def __init__(self, body: Body, jobs: int, coast: float) -> None:
        self.body, self.coast = body, coast
        self.jobs = max(1, int(jobs))
        self.pool: Any = None
        #: One job: this process's own world (not the workers' module global, so several
        #: one-job simulators, e.g. of other N, can live in one process).
        self._world: Any = None

    def start(self) -> Simulator:
        if self.jobs == 1:
            if self._world is None:
                from snake_bullet.sim.engines import make_world

                self._world = make_world(self.body)
        elif self.pool is None:
            check_worker_start(self.body)
            self.pool = workers.start_pool(self.jobs, _init_worker, (self.body, self.coast))
        return self

    def map(self, pairs: Sequence[Key], chunk_size: int = 16) -> Iterator[list[Result]]:
        """Results chunk by chunk as they finish (any order for several jobs)."""
        self.start()
        chunks = chunked(pairs, chunk_size)
        if self.pool is None:
            for chunk in chunks:
                yield simulate_in(self._world, self.coast, chunk)
        else:
            from concurrent.futures import as_completed

            futures = [workers.submit(self.pool, _simulate_chunk, c) for c in chunks]
            for future in as_completed(futures):
                yield workers.result(future, what="a cache fill")

    def submit(self, chunk: list[Key], done: Callable[[object], None] | None = None) -> Any:
        """Start one chunk in the background; ``.get()`` on the result waits for it, and
        ``done`` is called (from another thread) when it has finished without error (after
        an error the command ends: nothing more is scheduled)."""
        self.start()
        if self.pool is None:
            result = _Done(simulate_in(self._world, self.coast, chunk))
            if done is not None:
                done(None)
            return result
        future = workers.submit(self.pool, _simulate_chunk, chunk)
        if done is not None:
            future.add_done_callback(
                lambda f: None if f.cancelled() or f.exception() is not None else done(None)
            )
        return _Pending(future)

    def close(self) -> None:
        if self.pool is not None:
            workers.terminate(self.pool)
            self.pool = None
        if self._world is not None:
            self._world.close()
            self._world = None

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@functools.lru_cache(maxsize=64)
def check_worker_start(body: Body) -> None:
    """Build and close here, once, the world each worker builds at start, so that what a
    worker would refuse (the engine's library, a physics option only the engine checks)
    is refused in one line before any worker starts.  Remembered once it passes."""
    from snake_bullet.sim.engines import make_world

    make_world(body).close()


class _Pending:
    """A chunk running in a worker, with the ``AsyncResult`` interface used here."""

    def __init__(self, future: Any) -> None:
        self.future = future

    def ready(self) -> bool:
        return bool(self.future.done())

    def get(self, timeout: float | None = None) -> list[Result]:
        return workers.result(self.future, timeout, what="an on-demand simulation")


class _Done:
    """An already-finished result with the ``AsyncResult`` interface used here."""

    def __init__(self, value: list[Result]) -> None:
        self.value = value

    def ready(self) -> bool:
        return True

    def get(self, timeout: float | None = None) -> list[Result]:
        return self.value


# -- progress ---------------------------------------------------------------------
def progress_bar(total: int | None, desc: str, enabled: bool = True, **kwargs: Any) -> Any:
    """A tqdm bar on stderr with pair counts and an ETA; off when stderr is not a TTY."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit="pair",
        file=sys.stderr,
        disable=None if enabled else True,
        dynamic_ncols=True,
        **kwargs,
    )


# -- filling everything -----------------------------------------------------------
def fill(
    cache: PrimitiveCache,
    pairs: Sequence[Key],
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    chunk_size: int = 16,
) -> int:
    """Simulate every pair of ``pairs`` missing from ``cache`` in ``jobs`` processes.

    Each finished chunk is added (and so journaled) at once; returns how many were
    simulated.
    """
    todo = cache.missing(pairs)
    if not todo:
        return 0
    coast = cache.validity.coast_duration
    sim = Simulator(cache.body, jobs, coast)
    with sigterm_as_interrupt(), sim:
        for results in sim.map(todo, chunk_size):
            cache.add(results)
            if progress:
                progress(len(results))
    return len(todo)


def default_jobs(jobs: int | None) -> int:
    return jobs or os.cpu_count() or 1


def prefill(
    cache: PrimitiveCache,
    graph: ShapeGraph,
    jobs: int | None = None,
    progress: bool = True,
    desc: str | None = None,
) -> int:
    """The one prefill: every reachable pair of ``graph`` the cache lacks, then a compaction.

    The progress bar counts mirror couples (one simulation each; cached ones shown as
    done) with an ETA.
    """
    pairs = reachable_pairs(graph)
    todo = cache.missing(pairs)
    if not todo:
        return 0
    label = desc or f"filling N={cache.units} primitive cache"
    couples = len(canonical_pairs(pairs))  # what is simulated: one pair per mirror couple
    with progress_bar(couples, label, progress, initial=couples - len(todo)) as bar:
        count = fill(cache, todo, jobs=default_jobs(jobs), progress=bar.update)
    cache.save()
    return count


# -- filling on demand ------------------------------------------------------------
class OnDemand:
    """Simulates the pairs a run reaches, with a parallel look-ahead; owned by a backend.

    Scheduling: at most ``jobs`` simulations run at once, so a needed pair waits for at
    most one running primitive, never behind a queue of guesses.  The look-ahead waits in
    ``pending`` (replaced by a fresh frontier at every miss) and a worker that finishes
    takes the next one, from the pool's result thread, while the learner runs.
    """

    def __init__(
        self,
        cache: PrimitiveCache,
        graph: ShapeGraph,
        jobs: int = 1,
        lookahead: int | None = None,
        progress: bool = True,
    ) -> None:
        self.cache, self.graph = cache, graph
        self.jobs = max(1, int(jobs))
        #: Pairs kept ready beyond the one needed; 0 with one job (nothing runs beside us).
        self.lookahead = (8 * self.jobs if self.jobs > 1 else 0) if lookahead is None else lookahead
        self.sim = Simulator(cache.body, self.jobs, cache.validity.coast_duration)
        self.inflight: dict[Key, Any] = {}
        self.pending: deque[Key] = deque()
        self.simulated = 0
        self.progress = progress
        #: The bar's worst case: every mirror couple (half the reachable pairs from a
        #: straight start, whose reachable set is mirror-symmetric); unknown otherwise.
        pairs = reachable_pair_count(
            graph.states[graph.root].angles, graph.actions, graph.limit_deg
        )
        self.total = None if pairs is None else pairs // 2
        self._bar: Any = None
        self._lock = threading.RLock()  # re-entered when a one-job pool finishes at once
        self._running = 0
        self._closing = False

    def ensure(self, state: PropagationState, pair: Key) -> None:
        """Make sure ``pair`` (a step from ``state``) is in the cache, simulating if need be.

        Works on what the cache says it lacks (:meth:`PrimitiveCache.missing`), so a pair
        the cache derives from another (a mirror image) is never simulated.
        """
        need = self.cache.missing([pair])
        if not need:
            return
        self._adopt(block=False)
        self.cache.poll()  # another process sharing the cache may have made it
        need = self.cache.missing(need)
        if not need:
            return
        (key,) = need
        with self._lock:
            if key not in self.inflight:
                self._launch(key)
            self.pending = deque(self._frontier(state))
            self._fill_slots()
        handle = self.inflight[key]
        results = handle.get(WAIT_SECONDS)
        with self._lock:
            self.inflight.pop(key, None)
        self._add(results)
        self._adopt(block=False)

    def _launch(self, key: Key) -> None:
        """Start one simulation (the caller holds the lock)."""
        self._running += 1
        self.inflight[key] = self.sim.submit([key], self._finished)

    def _finished(self, _: object = None) -> None:
        """A worker is free (called from the pool's result thread): give it the next guess."""
        with self._lock:
            self._running -= 1
            self._fill_slots()

    def _fill_slots(self) -> None:
        while self._running < self.jobs and self.pending and not self._closing:
            key = self.pending.popleft()
            if key not in self.inflight and self.cache.missing([key]):
                self._launch(key)

    def _frontier(self, state: PropagationState) -> list[Key]:
        """Missing pairs ahead of ``state``, breadth first, up to the free look-ahead slots."""
        room = self.lookahead
        found: dict[Key, None] = {}
        if room <= 0:
            return []
        limit, inflight, missing = self.graph.limit_deg, self.inflight, self.cache.missing
        queue, seen = deque([state]), {state}
        visited = 0
        while queue and len(found) < room and visited < 64 * (room + 1):
            here = queue.popleft()
            visited += 1
            for delta in self.graph.actions:
                after = propagate(here, delta)
                if not within_limit(after.angles, limit):
                    continue
                for key in missing([(here.angles, after.angles)]):
                    if key not in inflight and key not in found:
                        found[key] = None
                if len(found) >= room:
                    break
                if after not in seen:
                    seen.add(after)
                    queue.append(after)
        return list(found)[:room]

    def _adopt(self, block: bool) -> None:
        with self._lock:
            done = [(k, h) for k, h in self.inflight.items() if block or h.ready()]
            for key, _ in done:
                del self.inflight[key]
        results: list[Result] = []
        for _, handle in done:
            results.extend(handle.get(WAIT_SECONDS))
        self._add(results)

    def _add(self, results: list[Result]) -> None:
        if not results:
            return
        fresh = [r for r in results if self.cache.missing([r[0]])]
        self.cache.add(fresh)
        self.simulated += len(fresh)
        if self.progress:
            if self._bar is None:
                self._bar = progress_bar(
                    self.total, f"on-demand N={self.cache.units} primitives", position=1
                )
            self._bar.update(len(fresh))

    def close(self) -> None:
        """Keep what is in flight (it is paid for), then stop the workers."""
        with self._lock:
            self._closing = True
            self.pending.clear()
        try:
            self._adopt(block=True)
        except Exception:  # a worker died (the pool was signalled): drop what was in flight
            self.inflight.clear()
        finally:
            self.sim.close()
            if self._bar is not None:
                self._bar.close()
                self._bar = None
