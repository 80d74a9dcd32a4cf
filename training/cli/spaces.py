"""``snake-bullet spaces``: state/action-space and Q-table sizes, eqs. (8)–(11)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from snake_bullet.errors import ConfigError
from training.cli._types import config_file, int_range

_COLUMNS = ("N", "S_os", "S_oa", "S_ps", "S_pa", "Q original", "Q proposed")


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "spaces",
        help="state/action-space sizes of the original and proposed methods",
        description=(
            "Exact state and action counts of the whole-body (original) and "
            "propagation (proposed) learners, and the size of a dense float64 Q-table."
        ),
    )
    parser.add_argument(
        "--units", type=int_range, default=list(range(1, 21)), help="N values, e.g. 1..20 or 5,9"
    )
    parser.add_argument(
        "--config",
        type=config_file,
        help="training TOML whose encoding and actions set the region counts",
    )
    parser.add_argument("--json", action="store_true", help="print a JSON list of rows")
    parser.set_defaults(func=_run)


def _region_counts(path: str | None) -> tuple[int, int, int]:
    """(position regions, angle regions, actions): the paper's unless a config is given."""
    from training.study.markov.spaces import (
        PAPER_ACTIONS,
        PAPER_ANGLE_REGIONS,
        PAPER_POSITION_REGIONS,
    )

    if path is None:
        return PAPER_POSITION_REGIONS, PAPER_ANGLE_REGIONS, PAPER_ACTIONS
    try:
        from training.learner.config import load_config
    except ImportError as exc:  # pragma: no cover - only while the module is missing
        raise ConfigError(f"--config needs training.learner.config: {exc}") from None
    cfg = load_config(path)
    enc = cfg.encoding
    return (
        enc.distance_regions * enc.direction_regions,
        enc.angle_regions,
        len(cfg.task.actions_deg),
    )


def _run(args: argparse.Namespace) -> int:
    from training.study.markov.spaces import format_bytes, space_table

    rows = space_table(args.units, *_region_counts(args.config))
    if args.json:
        print(json.dumps(rows))
        return 0
    cells = [
        [
            str(r["units"]),
            f"{r['S_os']:,}",
            f"{r['S_oa']:,}",
            f"{r['S_ps']:,}",
            f"{r['S_pa']:,}",
            format_bytes(r["original_q_bytes"]),
            format_bytes(r["proposed_q_bytes"]),
        ]
        for r in rows
    ]
    widths = [max(len(c[i]) for c in [list(_COLUMNS), *cells]) for i in range(len(_COLUMNS))]
    for line in [list(_COLUMNS), *cells]:
        print("  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)))
    return 0
