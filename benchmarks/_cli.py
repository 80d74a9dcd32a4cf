"""The benchmarks' one command-line shell, so each script refuses bad input as ``snake-bullet``
does: one line on stderr, exit 2, no traceback, and no output folder left behind.

A script defines ``build_parser()`` (from :func:`parser`, with the value types of
``training.cli._types``) and a body ``run(args) -> int``; its ``main(argv)`` is
``_cli.main(build_parser(), _body, argv)``.  ``tests/test_entry_points.py`` finds every
script with a ``main`` and feeds its parser bad values, so a new script is checked too.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from snake_bullet.errors import ConfigError, SnakeBulletError
from training.cli import _Parser


def parser(doc: str | None, file: str) -> argparse.ArgumentParser:
    """An argparse parser named after the script (``benchmarks/NAME.py``) whose usage
    errors are one line and exit 2."""
    prog = f"benchmarks/{Path(file).name}"
    return _Parser(prog=prog, description=(doc or "").strip().splitlines()[0])


def main(
    parser: argparse.ArgumentParser,
    run: Callable[[argparse.Namespace], int | None],
    argv: Sequence[str] | None = None,
) -> int:
    """Parse ``argv`` and run the body; a deliberate error or an OS error is one line."""
    args = parser.parse_args(list(argv) if argv is not None else None)
    try:
        return int(run(args) or 0)
    except SnakeBulletError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
    except OSError as exc:  # the environment (disk full, permissions), not the input
        where = f": {exc.filename!r}" if exc.filename else ""
        print(f"{parser.prog}: error: {exc.strerror or exc}{where}", file=sys.stderr)
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return 130
    return 2


def names(text: str, known: Sequence[str], what: str) -> list[str]:
    """A comma-separated list of ``known`` names (``--runs a,b``), refused otherwise."""
    values = [part for part in text.split(",") if part]
    bad = [v for v in values if v not in known]
    if bad or not values:
        raise argparse.ArgumentTypeError(f"expected {what} among {', '.join(known)}, got {text!r}")
    return values


def name_list(known: Sequence[str], what: str) -> Callable[[str], list[str]]:
    """The argparse type of :func:`names`."""

    def parse(text: str) -> list[str]:
        return names(text, known, what)

    parse.__name__ = what.replace(" ", "_")
    return parse


def engine_list(text: str) -> list[str]:
    """``--engines pybullet,reduced``: physics engines by name."""
    from snake_bullet.sim.engines import ENGINES

    return names(text, ENGINES, "engines")


def require(condition: bool, message: str) -> None:
    """Refuse the arguments in one line (a combination argparse cannot check)."""
    if not condition:
        raise ConfigError(message)


def text_of(parse: Callable[[str], object]) -> Callable[[str], str]:
    """An argparse type that checks ``text`` with ``parse`` and keeps the text, for a
    script whose body splits the list itself."""

    def check(text: str) -> str:
        parse(text)
        return text

    check.__name__ = getattr(parse, "__name__", "value")
    return check


def past_list(text: str) -> list[int]:
    """``--past 4,8`` or ``8..12``: memories p >= 0."""
    from training.cli._types import int_range

    values = int_range(text)
    if any(p < 0 for p in values):
        raise argparse.ArgumentTypeError(f"expected memories p >= 0, got {text!r}")
    return values


def cell_list(text: str) -> list[str]:
    """``--cells 9:8,15:14:reduced``: ``N:p[:engine]`` cells, each checked."""
    from snake_bullet.sim.engines import ENGINES
    from training.cli._types import unit_count

    cells = text.split(",")
    for cell in cells:
        parts = cell.split(":")
        try:
            if len(parts) not in (2, 3):
                raise argparse.ArgumentTypeError("")
            unit_count(parts[0])
            past_list(parts[1])
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"expected cells like '9:8' or '15:14:reduced', got {text!r}"
            ) from None
        if len(parts) == 3 and parts[2] not in ENGINES:
            raise argparse.ArgumentTypeError(
                f"expected an engine among {', '.join(ENGINES)} in {cell!r}, got {parts[2]!r}"
            )
    return cells
