"""The ``snake-bullet`` console script.

Each subcommand lives in its own module exposing ``add_parser(subparsers)``;
the module's handler only parses, calls library functions and prints.  Every
:class:`~snake_bullet.errors.SnakeBulletError` becomes one line on stderr and
exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from snake_bullet.errors import SnakeBulletError

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = (
    "generate",
    "rollout",
    "markov_check",
    "spaces",
    "train",
    "evaluate",
    "cache",
    "sweep",
    "baselines",
    "report",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line (exit 2), without the usage dump."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


#: What ``snake-bullet --help`` says the tool is for.
DESCRIPTION = (
    "Generate modular snake robots of any length from one unit, simulate them headless "
    "(PyBullet by default), and train them with Q-learning with propagation of motion: "
    "only the head joint learns, and every other joint copies its predecessor's change "
    "one step later."
)


def package_version() -> str:
    """The installed distribution's version (``unknown`` when run from a bare tree)."""
    from importlib import metadata

    try:
        return metadata.version("snake-bullet")
    except metadata.PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="snake-bullet", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"training.cli.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code so tests can call it in-process."""
    try:
        parser = build_parser()
    except KeyboardInterrupt:  # Ctrl-C while the subcommands import
        print("snake-bullet: interrupted", file=sys.stderr)
        return 130
    args = parser.parse_args(list(argv) if argv is not None else None)
    from snake_bullet.interrupts import Terminated, sigterm_as_interrupt

    try:
        with sigterm_as_interrupt():  # SIGTERM stops like Ctrl-C: pools shut down, one line
            return int(args.func(args) or 0)
    except SnakeBulletError as exc:
        print(f"snake-bullet {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the environment (disk full, permissions), not the input
        where = f": {exc.filename!r}" if exc.filename else ""
        print(f"snake-bullet {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except Terminated:
        print(f"snake-bullet {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"snake-bullet {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
