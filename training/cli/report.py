"""``snake-bullet report``: the tables and figures of finished runs, sweeps and studies.

One module per verb (``training/cli/report_*.py``), each with ``add_parser(verbs)``;
they replace the ``python -m training.study.*`` mains, so every table of docs/results.md
comes from the one console script and refuses bad input the same way.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Verb modules, in the order ``report --help`` lists them.
VERBS = (
    "report_matched",
    "report_threshold",
    "report_transfer",
    "report_task_family",
    "report_markov_tables",
    "report_plots_sweep",
)


def add_parser(sub: Any) -> None:
    parser = sub.add_parser(
        "report",
        help="tables and figures of finished sweeps and studies (docs/results.md)",
        description="Print a study's markdown tables or redraw a sweep's figures.",
    )
    verbs = parser.add_subparsers(dest="verb", required=True)
    for name in VERBS:
        importlib.import_module(f"training.cli.{name}").add_parser(verbs)
    for verb, verb_parser in verbs.choices.items():  # errors say "snake-bullet report VERB"
        verb_parser.set_defaults(command=f"report {verb}")
