"""Does learning change at p = N − 1?  Effect sizes at the predicted threshold, from a sweep.

For every (N, encoding, goal) of a sweep's results the steps in p around the
threshold are compared *by seed*: a cell's seed fixes the learner's random
stream, and every p of a sweep runs the same seeds, so the difference
``success(p + 1, seed) − success(p, seed)`` is paired and its mean gets a 95%
Student t interval over seeds.  Three steps are reported: into the threshold
(N − 2 → N − 1), just after it (N − 1 → N) and just before it (N − 3 → N − 2);
a threshold effect is a step into N − 1 whose interval excludes 0 and stands out
from its neighbours.  The same is done for the greedy policy's success (0/1 per
seed) and for the gap between the regimes: each seed's mean over the grid's p ≥ N − 1
minus its mean over p < N − 1.

    snake-bullet report threshold runs/study/results.csv

prints the table of docs/results.md#the-answer.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from training.report.sweep_results import mean_interval

Key = tuple[int, str, str]


def _by_seed(rows: Iterable[dict[str, Any]], column: str) -> dict[Key, dict[int, dict[int, float]]]:
    """(N, encoding, goal) -> p -> seed -> value."""
    out: dict[Key, dict[int, dict[int, float]]] = {}
    for r in rows:
        key = (r["units"], r.get("encoding") or "", r.get("goal") or "")
        out.setdefault(key, {}).setdefault(r["past"], {})[r["seed"]] = float(r[column])
    return out


def paired_step(cells: dict[int, dict[int, float]], lo: int, hi: int) -> dict[str, Any] | None:
    """Mean of ``value(hi) − value(lo)`` over the seeds both p have, with its 95% half-width."""
    if lo not in cells or hi not in cells:
        return None
    seeds = sorted(set(cells[lo]) & set(cells[hi]))
    if not seeds:
        return None
    mean, half = mean_interval([cells[hi][s] - cells[lo][s] for s in seeds])
    return {"from": lo, "to": hi, "seeds": len(seeds), "mean": mean, "ci95": half}


def regime_gap(cells: dict[int, dict[int, float]], threshold: int) -> dict[str, Any] | None:
    """Per seed: mean over the grid's p >= threshold minus mean over p < threshold."""
    above = [p for p in cells if p >= threshold]
    below = [p for p in cells if p < threshold]
    if not above or not below:
        return None
    seeds = sorted(set.intersection(*(set(cells[p]) for p in cells)))
    if not seeds:
        return None
    gaps = [
        sum(cells[p][s] for p in above) / len(above) - sum(cells[p][s] for p in below) / len(below)
        for s in seeds
    ]
    mean, half = mean_interval(gaps)
    return {"seeds": len(seeds), "mean": mean, "ci95": half}


def threshold_effects(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per (N, encoding, goal): the paired steps around p = N − 1 and the gap."""
    success = _by_seed(rows, "success_rate_last10")
    has_greedy = all(r.get("greedy_success") is not None for r in rows)
    greedy = _by_seed(rows, "greedy_success") if has_greedy else {}
    out = []
    for key in sorted(success):
        n = key[0]
        cells = success[key]
        record: dict[str, Any] = {"units": n, "encoding": key[1], "goal": key[2]}
        record["before"] = paired_step(cells, n - 3, n - 2)
        record["into"] = paired_step(cells, n - 2, n - 1)
        record["after"] = paired_step(cells, n - 1, n)
        record["gap"] = regime_gap(cells, n - 1)
        record["at"] = mean_interval(list(cells[n - 1].values())) if n - 1 in cells else None
        record["greedy_into"] = paired_step(greedy[key], n - 2, n - 1) if key in greedy else None
        record["greedy_gap"] = regime_gap(greedy[key], n - 1) if key in greedy else None
        out.append(record)
    return out


def _pp(step: dict[str, Any] | None) -> str:
    """A paired difference of rates, in percentage points, with its interval."""
    if step is None:
        return "–"
    half = "" if step["ci95"] is None else f" ± {100 * step['ci95']:.1f}"
    return f"{100 * step['mean']:+.1f}{half}"


def effects_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| N | encoding | goal | success at p = N−1 | step N−3→N−2 | step N−2→N−1 | "
        "step N−1→N | gap p ≥ N−1 vs p < N−1 | greedy: step N−2→N−1 | greedy: gap |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in threshold_effects(rows):
        at = "–" if e["at"] is None else f"{100 * e['at'][0]:.1f}%"
        lines.append(
            f"| {e['units']} | {e['encoding'] or '–'} | {e['goal'] or '–'} | {at} | "
            f"{_pp(e['before'])} | {_pp(e['into'])} | {_pp(e['after'])} | {_pp(e['gap'])} | "
            f"{_pp(e['greedy_into'])} | {_pp(e['greedy_gap'])} |"
        )
    return "\n".join(lines) + "\n"
