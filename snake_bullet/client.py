"""Owning one PyBullet client: a quiet DIRECT connection and a deterministic close.

Every class that holds a client (the simulation ``World``, the ``SceneRenderer``)
derives from :class:`ClientOwner`, so "many worlds in one process, each closed
exactly once" is written once.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from types import TracebackType
from typing import Any, Self

import pybullet
from pybullet_utils.bullet_client import BulletClient

from snake_bullet.errors import ConfigError


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence Bullet's C-level prints (``argv[0]=``, URDF warnings), which would corrupt
    ``--json`` output on stdout."""
    try:
        fd = os.dup(1)
    except OSError:  # pragma: no cover - no stdout at all
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            try:
                yield
            finally:
                os.dup2(fd, 1)
    finally:
        os.close(fd)


def connect_direct() -> BulletClient:
    """A new headless client; many can live side by side in one process."""
    with quiet_stdout():
        return BulletClient(connection_mode=pybullet.DIRECT)


class ClientOwner:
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

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
