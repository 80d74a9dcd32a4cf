"""SIGTERM handled like Ctrl-C, so ``with`` blocks shut worker pools down on either.

A plain SIGTERM kills the process without unwinding, which left leaked-semaphore
warnings from the pools' resource tracker and half-written progress.  Raised as a
:class:`KeyboardInterrupt` subclass, it runs every ``finally`` on the way out; the CLI
turns it into exit code 143.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that ``with`` blocks shut pools down (CLI exit 143)."""


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; else a no-op)."""

    def handler(signum: int, frame: Any) -> None:
        raise Terminated("terminated (SIGTERM)")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
