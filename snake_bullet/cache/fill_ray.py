"""``cache fill --executor ray``: the missing pairs in shards over a Ray cluster.

Why shards: one Ray task per primitive would cost more in scheduling than the
30-50 ms of physics it runs; a shard of a few hundred builds one world and
amortises it.  The driver adds each finished shard to the cache, which journals
it at once (:mod:`snake_bullet.cache.store`), so a driver killed midway keeps
every finished shard and the rerun simulates only the pairs still missing.  The
final compaction writes the same sorted arrays as a local fill, so the file is
byte-identical to one (``tests/test_fill.py``): a primitive is a pure function
of its pair on any node with the same PyBullet and code (the cache key covers
them).  Ray is optional; the cluster procedure is in ``docs/cluster_fill.md``.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Sequence
from typing import Any

from snake_bullet.cache.fill import (
    Result,
    check_worker_start,
    chunked,
    progress_bar,
    simulate_in,
)
from snake_bullet.cache.memo import PrimitiveCache
from snake_bullet.cache.primitive import Key, canonical_pairs
from snake_bullet.errors import ConfigError, SnakeBulletError, WorkerError, expected
from snake_bullet.interrupts import sigterm_as_interrupt
from snake_bullet.sim.body import Body


def import_ray() -> Any:
    """``ray``, or a one-line :class:`ConfigError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--executor ray needs the optional dependency ray (pip install 'snake-bullet[ray]' "
            "or pip install 'ray>=2.9')"
        ) from None
    return ray


#: Seconds a Ray ``--address`` has to answer before it is refused.
RAY_CONNECT_TIMEOUT_S = 5.0
#: What an HTTP/2 (gRPC) client sends first: the connection preface and an empty SETTINGS
#: frame.  A Ray GCS, a gRPC server, answers with its own SETTINGS frame (type 4).
_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def check_ray_address(address: str | None, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Refuse in one line a Ray address that does not answer as a gRPC server in ``timeout_s``.

    ``ray.init(address=...)`` retries an unreachable (or non-Ray) address without end,
    repeating its warnings, and Ctrl-C does not stop it; so the commands call this first,
    before any other work: a TCP connect to ``HOST:PORT`` (``ray://HOST:PORT`` too), then
    the HTTP/2 preface, which a GCS answers with a SETTINGS frame.  ``None`` (a local Ray)
    and ``auto`` (which Ray itself refuses at once when no cluster runs) are left to Ray.
    """
    if not address or address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    host = host.strip("[]")  # an IPv6 literal
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(expected("--address", "'auto', HOST:PORT or ray://HOST:PORT", address))
    deadline = time.monotonic() + timeout_s
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s) as conn:
            conn.sendall(_HTTP2_PREFACE)
            conn.settimeout(max(0.01, deadline - time.monotonic()))
            reply = conn.recv(9)
        if len(reply) < 4 or reply[3] != 4:  # not an HTTP/2 SETTINGS frame
            reason = "it answers, but not as a Ray (gRPC) server"
        else:
            return
    except TimeoutError:
        reason = "no answer"
    except OSError as exc:
        reason = exc.strerror or str(exc)
    raise ConfigError(
        f"--address {address}: no Ray cluster answers there within {timeout_s:g} s ({reason}); "
        "check the address, or start the cluster with 'ray start --head'"
    )


def task_error(exc: BaseException, what: str) -> SnakeBulletError:
    """One line for a failed Ray task: its own refusal when it raised one, else what it
    raised or what ended its worker (without Ray's remote traceback)."""
    cause = getattr(exc, "cause", None)
    if isinstance(cause, SnakeBulletError):
        return cause
    if cause is not None:
        first = (str(cause).strip().splitlines() or [""])[0]
        return WorkerError(f"a Ray task failed during {what}: {type(cause).__name__}: {first}")
    return WorkerError(
        f"a Ray worker died during {what} ({type(exc).__name__}); everything finished "
        "before is kept: rerun to resume"
    )


def simulate_shard(body: Body, coast: float, shard: Sequence[Key]) -> list[Result]:
    """One Ray task: a fresh world, the shard's primitives in order."""
    from snake_bullet.sim.engines import make_world

    world = make_world(body)
    try:
        return simulate_in(world, coast, shard)
    finally:
        world.close()


def ray_fill(
    cache: PrimitiveCache,
    pairs: Sequence[Key],
    *,
    address: str | None = None,
    cpus: int | None = None,
    shard_size: int = 256,
    progress: bool = True,
) -> int:
    """Simulate the pairs ``cache`` lacks as Ray tasks; returns how many were simulated.

    Connects to ``address`` (``auto`` or ``HOST:PORT``), or starts a local Ray with
    ``cpus`` CPUs; an already initialised Ray is used as it is.
    """
    check_ray_address(address)
    ray = import_ray()
    todo = cache.missing(pairs)
    if not todo:
        return 0
    check_worker_start(cache.body)  # what every task does first
    couples = len(canonical_pairs(pairs))  # one simulation per mirror couple
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
        started = True
    done = 0
    try:
        # No retries: a task fails once (a shard that refuses would refuse again), and
        # what finished is journaled, so a rerun resumes.
        task = ray.remote(num_cpus=1, max_retries=0)(simulate_shard)
        with (
            sigterm_as_interrupt(),
            progress_bar(
                couples,
                f"Ray fill N={cache.units}",
                progress,
                initial=couples - len(todo),
            ) as bar,
        ):
            args = (cache.body, cache.validity.coast_duration)
            waiting = [task.remote(*args, s) for s in chunked(todo, shard_size)]
            while waiting:
                ready, waiting = ray.wait(waiting, num_returns=1)
                try:
                    results = ray.get(ready[0])
                except ray.exceptions.RayError as exc:
                    for ref in waiting:  # on a cluster that outlives us, too
                        ray.cancel(ref, force=True)
                    raise task_error(exc, "a Ray fill") from None
                cache.add(results)  # journaled now: a finished shard survives a kill
                done += len(results)
                bar.update(len(results))
    finally:
        if started:
            ray.shutdown()
    return done
