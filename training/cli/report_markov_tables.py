"""``snake-bullet report markov-tables``: the tables of docs/markov_tables.md."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(verbs: Any) -> None:
    p = verbs.add_parser(
        "markov-tables",
        help="the exact aliasing tables of docs/markov_tables.md",
        description="Regenerate: snake-bullet report markov-tables > docs/markov_tables.md",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from training.study.markov.tables import tables_markdown

    print(tables_markdown(), end="")
    return 0
