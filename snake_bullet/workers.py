"""Worker pools that fail once: a worker that cannot start or that dies ends the command.

Why not ``multiprocessing.Pool``: it restarts a worker whose initializer raises, which
raises again, without end (each time with a traceback), and it loses the task of a
worker that dies, so the caller waits forever.  Here a pool is a spawned
:class:`~concurrent.futures.ProcessPoolExecutor` (a forked PyBullet client is not safe)
whose initializer never raises: its error is kept and raised by every task of that
worker, so the caller gets the worker's own one-line refusal once; a worker that dies
breaks the pool, and every pending task raises :class:`WorkerError` once.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from snake_bullet.errors import WorkerError

T = TypeVar("T")
#: The error this worker process's initializer raised, if any (one per process).
_START_ERROR: list[Exception] = []


def _guarded_start(initializer: Callable[..., None], args: tuple[Any, ...]) -> None:
    try:
        initializer(*args)
    except Exception as exc:  # raised by this worker's tasks, not by the pool machinery
        _START_ERROR.append(exc)


def _guarded_call(fn: Callable[..., T], *args: Any) -> T:
    if _START_ERROR:
        raise _START_ERROR[0]
    return fn(*args)


def start_pool(
    jobs: int, initializer: Callable[..., None], initargs: tuple[Any, ...] = ()
) -> ProcessPoolExecutor:
    """``jobs`` spawned workers, each running ``initializer(*initargs)`` once."""
    import multiprocessing

    return ProcessPoolExecutor(
        jobs,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_guarded_start,
        initargs=(initializer, initargs),
    )


def submit(pool: ProcessPoolExecutor, fn: Callable[..., T], *args: Any) -> Future[T]:
    """``fn(*args)`` in a worker; it raises the worker's start error instead, if any."""
    return pool.submit(_guarded_call, fn, *args)


def result(future: Future[T], timeout: float | None = None, what: str = "a task") -> T:
    """The future's value; a dead or silent worker becomes one :class:`WorkerError` line."""
    try:
        return future.result(timeout)
    except BrokenProcessPool:
        raise WorkerError(died(what)) from None
    except TimeoutError:
        raise WorkerError(f"no worker answered within {timeout:g} s during {what}") from None


def died(what: str) -> str:
    return (
        f"a worker process died during {what} (killed, or out of memory); everything "
        "finished before is kept: rerun to resume"
    )


def terminate(pool: ProcessPoolExecutor) -> None:
    """Stop the workers now (running tasks included) and wait for them to exit."""
    stop = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if stop is not None:
        stop()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)
    for process in processes:
        process.join()
