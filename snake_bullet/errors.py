"""One exception hierarchy for the whole package.

Every error a user can provoke derives from :class:`SnakeBulletError`, so the CLI
can turn any of them into one line on stderr and exit code 2 without a
traceback, and API users can catch one base class.  Messages name the expected
and the actual value.
"""

from __future__ import annotations


class SnakeBulletError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(SnakeBulletError, ValueError):
    """A parameter, config file or CLI value is invalid."""


class URDFError(SnakeBulletError):
    """A unit or generated URDF is missing, malformed or inconsistent."""


class CorruptFileError(SnakeBulletError):
    """A file written by this package failed its checksum or format check."""


class CacheError(SnakeBulletError):
    """The primitive cache cannot be used for the requested physics."""


class RunDirError(SnakeBulletError):
    """A run directory is in a state that forbids the requested action."""


class WorkerError(SnakeBulletError):
    """A worker process (local pool or Ray task) died, or could not start."""


def expected(what: str, wanted: str, got: object) -> str:
    """Format the uniform 'expected X, got Y' message used across the package."""
    return f"{what}: expected {wanted}, got {got!r}"
