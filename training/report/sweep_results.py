"""A sweep's results: ``results.csv`` (one row per finished cell), read back, and the
per-(N, p, encoding, goal) summary table over seeds, with 95% intervals."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.errors import CorruptFileError, RunDirError, expected

#: The columns of ``results.csv``: the keys of every cell record's ``row``.
#: Columns every results.csv has (sweeps from before the study axes have only these).
BASE_COLUMNS = (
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
#: The study's columns: its two axes ("" = the base config's own) and the measures
#: added with them (greedy success 0/1; aliasing of the visited observations).
STUDY_COLUMNS = (
    "encoding",
    "goal",
    "greedy_success",
    "visited_observations",
    "aliased_visited",
    "aliasing_rate",
)
#: The budget rule's columns (training/study/sweep/budget.py): the rule, the trials the cell ran
#: (under ``plateau`` its ``trials`` is the cap), what settled it ("90%", "flat" or "")
#: and whether it ended unsettled (1: its budget decided it).
BUDGET_COLUMNS = ("budget", "trials_run", "settled", "capped")
COLUMNS = BASE_COLUMNS + STUDY_COLUMNS + BUDGET_COLUMNS


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _row_key(row: dict[str, Any]) -> tuple[Any, ...]:
    return (
        row["units"],
        row["past"],
        row.get("encoding") or "",
        row.get("goal") or "",
        row["seed"],
        row["trials"],
    )


def results_csv(rows: Iterable[dict[str, Any]]) -> str:
    """``results.csv`` text: one row per cell, sorted by (units, past, encoding, goal, seed,
    trials); a study column a record lacks (a sweep from before the axes) is empty."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in sorted(rows, key=_row_key):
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


#: The columns that name a cell: integers, never empty.
KEY_COLUMNS = ("units", "past", "seed")


def read_results(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of a ``results.csv`` with numbers parsed (empty → ``None``; the axes → "").

    A file that is not one (binary, truncated mid-row, a cell's N, p or seed not an integer) is
    refused as :class:`CorruptFileError` naming the line, never a TypeError later."""
    source = Path(path)
    if not source.is_file():
        raise RunDirError(f"{source}: no results.csv (run the sweep first)")
    try:
        with source.open(newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in BASE_COLUMNS if c not in (reader.fieldnames or ())]
            if missing:
                raise CorruptFileError(expected(f"{source} columns", ", ".join(COLUMNS), missing))
            rows = [_checked_row(source, reader.line_num, row) for row in reader]
    except (UnicodeDecodeError, csv.Error) as exc:
        raise CorruptFileError(f"{source}: not a results.csv ({exc})") from None
    for row in rows:
        for column in STUDY_COLUMNS + BUDGET_COLUMNS:
            row.setdefault(column, None)
        row["encoding"], row["goal"] = row["encoding"] or "", row["goal"] or ""
    return rows


def _checked_row(source: Path, line: int, raw: dict[str | None, Any]) -> dict[str, Any]:
    """One parsed row, or a refusal naming its line (DictReader pads a short row with
    ``None`` and files a long one's extra fields under ``None``)."""
    if None in raw or None in raw.values():
        raise CorruptFileError(
            f"{source}: line {line} has {len([v for v in raw.values() if v is not None])} "
            f"fields, not the header's {len(raw) - (None in raw)} (a truncated file?)"
        )
    row = {str(k): _parse(v) for k, v in raw.items()}
    for column in KEY_COLUMNS:
        if not isinstance(row[column], int):
            raise CorruptFileError(
                expected(f"{source} line {line}, {column}", "an integer", row[column])
            )
    return row


def read_cells(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """:func:`read_results`, refusing a file with no cell (a report of nothing)."""
    rows = read_results(path)
    if not rows:
        raise RunDirError(f"{path}: no cells in this results.csv")
    return rows


#: Two-sided 95% Student t quantiles, by degrees of freedom (1..30); 1.96 beyond.
_T975 = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)  # fmt: skip


def mean_interval(values: Sequence[float]) -> tuple[float, float | None]:
    """Mean and the half-width of its two-sided 95% t interval over seeds (None for one)."""
    data = np.asarray(values, dtype=np.float64)
    mean = float(data.mean())
    if len(data) < 2:
        return mean, None
    t = _T975[len(data) - 2] if len(data) - 1 <= len(_T975) else 1.96
    return mean, float(t * data.std(ddof=1) / np.sqrt(len(data)))


def summarize(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One line per (N, p, encoding, goal): seeds, success mean with its 95% interval
    over seeds and [min, max], trial-to-90, greedy success and steps, visited aliasing."""
    groups: dict[tuple[int, int, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        key = (row["units"], row["past"], row.get("encoding") or "", row.get("goal") or "")
        groups.setdefault(key, []).append(row)
    out = []
    for (units, past, encoding, goal), cells in sorted(groups.items()):
        rates = [c["success_rate_last10"] for c in cells]
        mean, half = mean_interval(rates)
        t90 = [c["trial_to_90"] for c in cells if c["trial_to_90"] is not None]
        greedy = [c["greedy_steps"] for c in cells if isinstance(c["greedy_steps"], int)]
        aliasing = [c["aliasing_rate"] for c in cells if c.get("aliasing_rate") is not None]
        out.append(
            {
                "units": units,
                "past": past,
                "encoding": encoding,
                "goal": goal,
                "seeds": len(cells),
                "trials": sorted({c["trials"] for c in cells}),
                "success_mean": mean,
                "success_ci95": half,
                "success_min": float(np.min(rates)),
                "success_max": float(np.max(rates)),
                "reached_90": len(t90),
                "trial_to_90_mean": float(np.mean(t90)) if t90 else None,
                "greedy_success": len(greedy),
                "greedy_steps_mean": float(np.mean(greedy)) if greedy else None,
                "greedy_steps_min": min(greedy) if greedy else None,
                "aliasing_rate_mean": float(np.mean(aliasing)) if aliasing else None,
                "wall_s_mean": float(np.mean([c["wall_s"] for c in cells])),
                "plateau": any(c.get("budget") == "plateau" for c in cells),
                "capped": sum(int(c.get("capped") or 0) for c in cells),
            }
        )
    return out


def summary_markdown(rows: Iterable[dict[str, Any]]) -> str:
    """The :func:`summarize` table as markdown (the ``p = N-1`` rows are marked ``*``);
    encoding and goal columns appear when the sweep has those axes."""
    summary = summarize(rows)
    axes = any(s["encoding"] or s["goal"] for s in summary)
    plateau = any(s["plateau"] for s in summary)  # a plateau sweep says what its cap decided
    head = "| N | p | " + ("encoding | goal | " if axes else "")
    lines = [
        head + "seeds | success last 10% mean ± 95% CI [min, max] | reached 90% | trial to "
        "90% (mean) | greedy reaches goal | greedy steps mean (min) | aliased visited |"
        + (" capped |" if plateau else ""),
        "|---|---|"
        + ("---|---|" if axes else "")
        + "---|---|---|---|---|---|---|"
        + ("---|" if plateau else ""),
    ]
    for s in summary:
        mark = "*" if s["past"] == s["units"] - 1 else ""
        t90 = "–" if s["trial_to_90_mean"] is None else f"{s['trial_to_90_mean']:.0f}"
        steps = (
            "–"
            if s["greedy_steps_mean"] is None
            else f"{s['greedy_steps_mean']:.0f} ({s['greedy_steps_min']})"
        )
        ci = "" if s["success_ci95"] is None else f" ± {s['success_ci95']:.1%}"
        alias = "–" if s["aliasing_rate_mean"] is None else f"{s['aliasing_rate_mean']:.1%}"
        cols = f"{s['encoding'] or '–'} | {s['goal'] or '–'} | " if axes else ""
        lines.append(
            f"| {s['units']} | {s['past']}{mark} | {cols}{s['seeds']} | {s['success_mean']:.1%}"
            f"{ci} [{s['success_min']:.1%}, {s['success_max']:.1%}] | "
            f"{s['reached_90']}/{s['seeds']} | {t90} | {s['greedy_success']}/{s['seeds']} | "
            f"{steps} | {alias} |" + (f" {s['capped']}/{s['seeds']} |" if plateau else "")
        )
    return "\n".join(lines) + "\n"
