"""Owning one PyBullet client: a quiet import and connection, and a deterministic close.

Every class that holds a client (the simulation ``BulletWorld``, the ``SceneRenderer``)
derives from :class:`ClientOwner`, so "many worlds in one process, each closed
exactly once" is written once.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import Any

from snake_bullet.errors import ConfigError
from snake_bullet.sim.lifecycle import ClosesOnExit


@contextlib.contextmanager
def quiet_output(fd: int = 1) -> Iterator[None]:
    """Silence C-level prints on ``fd``: Bullet's ``argv[0]=`` and URDF warnings on stdout
    would corrupt ``--json`` output, and its build-time banner on stderr clutters every
    worker process."""
    try:
        saved = os.dup(fd)
    except OSError:  # pragma: no cover - no such stream at all
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), fd)
            try:
                yield
            finally:
                os.dup2(saved, fd)
    finally:
        os.close(saved)


def quiet_stdout() -> contextlib.AbstractContextManager[None]:
    return quiet_output(1)


# The package's one import of pybullet: the banner it prints on import is silenced here,
# so the other modules take ``pybullet`` from this module.
with quiet_output(2):
    import pybullet
    from pybullet_utils.bullet_client import BulletClient


def connect_direct() -> BulletClient:
    """A new headless client; many can live side by side in one process."""
    with quiet_stdout():
        return BulletClient(connection_mode=pybullet.DIRECT)


class ClientOwner(ClosesOnExit):
    """Holds one client; ``close()`` is idempotent and ``with`` closes it."""

    _client: Any = None
    #: Used in the error raised when a closed owner is used.
    _kind = "object"

    @property
    def client(self) -> BulletClient:
        if self._client is None:
            raise ConfigError(f"this {self._kind} is closed")
        return self._client

    def _release(self) -> None:
        """Free what the owner holds besides the client (temp files); runs on close."""

    def close(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            with contextlib.suppress(pybullet.error):
                client.disconnect()
        self._release()
