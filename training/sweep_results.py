"""A sweep's results: ``results.csv`` (one row per finished cell), read back, and the
per-(N, p) summary table over seeds that docs/sweeps.md shows."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CorruptFileError, RunDirError, expected

#: The columns of ``results.csv``: the keys of every cell record's ``row``.
COLUMNS = (
    "units",
    "past",
    "seed",
    "trials",
    "window",
    "success_rate_last10",
    "trial_to_50",
    "trial_to_90",
    "mean_steps_success_last10",
    "greedy_steps",
    "greedy_outcome",
    "states_visited",
    "n_states",
    "cache_misses",
    "wall_s",
)


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def results_csv(rows: Iterable[dict[str, Any]]) -> str:
    """``results.csv`` text: one row per cell, sorted by (units, past, seed, trials)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    key = lambda r: (r["units"], r["past"], r["seed"], r["trials"])  # noqa: E731
    for row in sorted(rows, key=key):
        writer.writerow([_csv_value(row.get(c)) for c in COLUMNS])
    return buffer.getvalue()


def _parse(value: str) -> Any:
    if value == "":
        return None
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def read_results(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of a ``results.csv`` with numbers parsed (empty → ``None``)."""
    source = Path(path)
    if not source.is_file():
        raise RunDirError(f"{source}: no results.csv (run the sweep first)")
    with source.open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or ())]
        if missing:
            raise CorruptFileError(expected(f"{source} columns", ", ".join(COLUMNS), missing))
        return [{k: _parse(v) for k, v in row.items()} for row in reader]


def summarize(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One line per (N, p): seed count, success mean/min/max, trial-to-90 and greedy steps."""
    groups: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["units"], row["past"]), []).append(row)
    out = []
    for (units, past), cells in sorted(groups.items()):
        rates = [c["success_rate_last10"] for c in cells]
        t90 = [c["trial_to_90"] for c in cells if c["trial_to_90"] is not None]
        greedy = [c["greedy_steps"] for c in cells if isinstance(c["greedy_steps"], int)]
        out.append(
            {
                "units": units,
                "past": past,
                "seeds": len(cells),
                "trials": sorted({c["trials"] for c in cells}),
                "success_mean": float(np.mean(rates)),
                "success_min": float(np.min(rates)),
                "success_max": float(np.max(rates)),
                "reached_90": len(t90),
                "trial_to_90_mean": float(np.mean(t90)) if t90 else None,
                "greedy_success": len(greedy),
                "greedy_steps_mean": float(np.mean(greedy)) if greedy else None,
                "greedy_steps_min": min(greedy) if greedy else None,
                "wall_s_mean": float(np.mean([c["wall_s"] for c in cells])),
            }
        )
    return out


def summary_markdown(rows: Iterable[dict[str, Any]]) -> str:
    """The :func:`summarize` table as markdown (the ``p = N-1`` rows are marked ``*``)."""
    lines = [
        "| N | p | seeds | success last 10% mean [min, max] | reached 90% | trial to 90% "
        "(mean) | greedy reaches goal | greedy steps mean (min) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summarize(rows):
        mark = "*" if s["past"] == s["units"] - 1 else ""
        t90 = "–" if s["trial_to_90_mean"] is None else f"{s['trial_to_90_mean']:.0f}"
        steps = (
            "–"
            if s["greedy_steps_mean"] is None
            else f"{s['greedy_steps_mean']:.0f} ({s['greedy_steps_min']})"
        )
        lines.append(
            f"| {s['units']} | {s['past']}{mark} | {s['seeds']} | {s['success_mean']:.1%} "
            f"[{s['success_min']:.1%}, {s['success_max']:.1%}] | {s['reached_90']}/{s['seeds']} "
            f"| {t90} | {s['greedy_success']}/{s['seeds']} | {steps} |"
        )
    return "\n".join(lines) + "\n"
