"""Figures of a learning sweep (matplotlib, Agg): heatmap, success vs p, speed and gait vs p;
for a sweep with encoding/goal axes, the same per (encoding, goal) plus the threshold
figure (success and greedy steps against p - (N - 1), every N on one axis).

Every figure is drawn from the ``results.csv`` rows (plus, for learning curves,
the cell records) and written through :func:`snake_bullet.storage.atomic_write_bytes`
as a small PNG.  ``snake-bullet report plots-sweep DIR [--figures D] [--prefix P]``
redraws them.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from snake_bullet.storage import atomic_write_bytes

DPI = 100


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight")
    _pyplot().close(fig)
    return atomic_write_bytes(path, buffer.getvalue())


def _axes(rows: Sequence[dict[str, Any]]) -> tuple[list[int], list[int]]:
    return sorted({r["units"] for r in rows}), sorted({r["past"] for r in rows})


def _by_cell(rows: Iterable[dict[str, Any]], column: str) -> dict[tuple[int, int], list[Any]]:
    out: dict[tuple[int, int], list[Any]] = {}
    for r in rows:
        out.setdefault((r["units"], r["past"]), []).append(r[column])
    return out


def _colors(units: Sequence[int]) -> dict[int, Any]:
    cmap = _pyplot().get_cmap("tab10")
    return {n: cmap(i % 10) for i, n in enumerate(units)}


def _trials_label(rows: Sequence[dict[str, Any]]) -> str:
    trials = sorted({r["trials"] for r in rows})
    counts = sorted({len(v) for v in _by_cell(rows, "seed").values()})
    seeds = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    return f"{'/'.join(map(str, trials))} trials, {seeds} seeds per cell"


def heatmap(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Mean success rate over the last 10% of trials on the (p, N) grid, with p = N-1."""
    plt = _pyplot()
    units, pasts = _axes(rows)
    cells = _by_cell(rows, "success_rate_last10")
    grid = np.full((len(units), len(pasts)), np.nan)
    for i, n in enumerate(units):
        for j, p in enumerate(pasts):
            if (n, p) in cells:
                grid[i, j] = np.mean(cells[(n, p)])
    fig, ax = plt.subplots(figsize=(1.2 + 0.55 * len(pasts), 1.4 + 0.5 * len(units)))
    image = ax.imshow(grid, origin="lower", aspect="auto", vmin=0, vmax=1, cmap="magma")
    for i in range(len(units)):
        for j in range(len(pasts)):
            if not np.isnan(grid[i, j]):
                value = grid[i, j]
                ax.text(
                    j,
                    i,
                    f"{value * 100:.0f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="black" if value > 0.6 else "white",
                )
    # p = N-1 as a line through the cell centres (interpolated on the index axes).
    xs = [np.interp(n - 1, pasts, range(len(pasts)), left=np.nan, right=np.nan) for n in units]
    ax.plot(xs, range(len(units)), color="cyan", lw=1.5, ls="--", label="p = N − 1")
    ax.set_xticks(range(len(pasts)), [str(p) for p in pasts])
    ax.set_yticks(range(len(units)), [str(n) for n in units])
    ax.set_xlabel("action memory p")
    ax.set_ylabel("units N")
    ax.set_title(f"success rate, last 10% of trials (%)\n{_trials_label(rows)}", fontsize=9)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.6)
    fig.colorbar(image, ax=ax, fraction=0.04)
    return _save(fig, path)


def _spread_plot(
    ax: Any,
    rows: Sequence[dict[str, Any]],
    column: str,
    scale: float = 1.0,
    valid: Any = lambda v: v is not None,
    count_missing: bool = False,
) -> None:
    units, _ = _axes(rows)
    colors = _colors(units)
    cells = _by_cell(rows, column)
    for n in units:
        ps = sorted(p for (m, p) in cells if m == n)
        means, lows, highs, xs = [], [], [], []
        for p in ps:
            values = [v * scale for v in cells[(n, p)] if valid(v)]
            if values:
                xs.append(p)
                means.append(np.mean(values))
                lows.append(np.min(values))
                highs.append(np.max(values))
                if count_missing and len(values) < len(cells[(n, p)]):
                    ax.annotate(
                        f"{len(values)}/{len(cells[(n, p)])}",
                        (p, highs[-1]),
                        textcoords="offset points",
                        xytext=(0, 4),
                        ha="center",
                        fontsize=6,
                        color=colors[n],
                    )
            ax.scatter([p] * len(values), values, s=6, color=colors[n], alpha=0.5, linewidths=0)
        if xs:
            ax.plot(xs, means, "-o", ms=3, color=colors[n], label=f"N={n}")
            ax.fill_between(xs, lows, highs, color=colors[n], alpha=0.15, lw=0)
            ax.axvline(n - 1, color=colors[n], ls=":", lw=1)


def success_vs_past(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Success rate vs p per N: mean line, min–max band, seeds as dots, p = N-1 dotted."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    _spread_plot(ax, rows, "success_rate_last10", scale=100)
    ax.set_xlabel("action memory p (dotted: p = N − 1)")
    ax.set_ylabel("success rate, last 10% (%)")
    ax.set_ylim(-3, 103)
    ax.set_title(f"mean and min–max over seeds; {_trials_label(rows)}", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


def speed_and_gait(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Trials to a 90% rolling success rate, and greedy steps to goal, vs p per N."""
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6))
    _spread_plot(left, rows, "trial_to_90", count_missing=True)
    _spread_plot(
        right,
        rows,
        "greedy_steps",
        valid=lambda v: isinstance(v, int | float),
        count_missing=True,
    )
    window = sorted({r["window"] for r in rows})
    left.set_title(
        f"learning speed: first trial with rolling (w={'/'.join(map(str, window))}) "
        "success ≥ 90%\n(k/n: only k of n seeds reach it; the others are omitted)",
        fontsize=8,
    )
    left.set_xlabel("action memory p")
    left.set_ylabel("trials")
    right.set_title(
        "gait quality: greedy policy steps to goal\n(k/n: only k of n greedy policies reach it)",
        fontsize=8,
    )
    right.set_xlabel("action memory p")
    right.set_ylabel("steps")
    for ax in (left, right):
        handles, _ = ax.get_legend_handles_labels()
        if handles:
            ax.legend(fontsize=7)
    return _save(fig, path)


def learning_curves(
    out_dir: Path, rows: Sequence[dict[str, Any]], path: Path, units: int | None = None
) -> Path | None:
    """Mean success per block vs trial for every p at one N (default: the largest)."""
    plt = _pyplot()
    all_units, _ = _axes(rows)
    n = units if units is not None else all_units[-1]
    curves: dict[int, list[np.ndarray]] = {}
    block = 1
    axes = {(r.get("encoding") or "", r.get("goal") or "") for r in rows}
    for record_path in sorted((out_dir / "cells").glob(f"N{n}-*.json")):
        record = json.loads(record_path.read_text(encoding="utf-8"))
        cell = record["cell"]
        if (cell.get("encoding", ""), cell.get("goal", "")) not in axes:
            continue  # another encoding or goal family of a study sweep
        curve = record["curve"]
        block = curve["block"]
        curves.setdefault(record["cell"]["past"], []).append(np.asarray(curve["success"]))
    if not curves:
        return None
    fig, ax = plt.subplots(figsize=(6, 3.6))
    cmap = plt.get_cmap("viridis")
    pasts = sorted(curves)
    for i, p in enumerate(pasts):
        length = min(len(c) for c in curves[p])
        mean = np.mean([c[:length] for c in curves[p]], axis=0)
        style = "-" if p != n - 1 else "--"
        ax.plot(
            (np.arange(length) + 1) * block,
            mean * 100,
            style,
            lw=2 if p == n - 1 else 1,
            color="black" if p == n - 1 else cmap(0.92 * i / max(1, len(pasts) - 1)),
            label=f"p={p}" + (" (N−1)" if p == n - 1 else ""),
        )
    ax.set_xlabel("trial")
    ax.set_ylabel(f"success per {block} trials (%)")
    ax.set_title(f"N={n}: learning curves, mean over seeds", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def threshold_figure(rows: Sequence[dict[str, Any]], path: Path, title: str) -> Path:
    """The study's figure: success (mean and 95% t interval over seeds) and greedy steps
    (mean over the seeds whose greedy policy reaches the goal) against p - (N - 1), every
    N on one axis, so a change at the predicted threshold lines up at 0."""
    from training.report.sweep_results import mean_interval

    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6))
    units, _ = _axes(rows)
    colors = _colors(units)
    success = _by_cell(rows, "success_rate_last10")
    steps = _by_cell(rows, "greedy_steps")
    for n in units:
        ps = sorted(p for (m, p) in success if m == n)
        xs = [p - (n - 1) for p in ps]
        stats = [mean_interval([100 * v for v in success[(n, p)]]) for p in ps]
        left.errorbar(
            xs,
            [m for m, _ in stats],
            yerr=[h or 0.0 for _, h in stats],
            fmt="-o",
            ms=3,
            capsize=2,
            color=colors[n],
            label=f"N={n}",
        )
        greedy = [[v for v in steps[(n, p)] if isinstance(v, int)] for p in ps]
        gx = [x for x, g in zip(xs, greedy, strict=True) if g]
        right.plot(gx, [float(np.mean(g)) for g in greedy if g], "-o", ms=3, color=colors[n])
    for ax in (left, right):
        ax.axvline(0, color="k", ls=":", lw=1)
        ax.set_xlabel("p − (N − 1)")
    left.set_ylabel("success rate, last 10% (%)")
    left.set_ylim(-3, 103)
    left.legend(fontsize=7)
    right.set_ylabel("greedy steps to goal (successful seeds)")
    fig.suptitle(f"{title}; mean ± 95% CI over seeds; {_trials_label(rows)}", fontsize=9)
    return _save(fig, path)


def plot_sweep(
    out_dir: str | os.PathLike[str],
    rows: Sequence[dict[str, Any]] | None = None,
    figures: str | os.PathLike[str] | None = None,
    prefix: str = "sweep_",
) -> list[Path]:
    """Draw every sweep figure from ``out_dir/results.csv`` into ``figures`` (or OUT/figures).

    A sweep with encoding/goal axes gets each (encoding, goal) apart, never mixed, with
    ``PREFIX<encoding>_<goal>_`` names, plus its :func:`threshold_figure`.
    """
    from training.report.sweep_results import read_results

    out = Path(out_dir)
    rows = list(rows) if rows is not None else read_results(out / "results.csv")
    if not rows:
        return []
    target = Path(figures) if figures is not None else out / "figures"

    def axes_of(r: dict[str, Any]) -> tuple[str, str]:
        return r.get("encoding") or "", r.get("goal") or ""

    combos = sorted({axes_of(r) for r in rows})
    if combos == [("", "")]:
        return _basic_figures(out, rows, target, prefix)
    written: list[Path] = []
    for encoding, goal in combos:
        name = "_".join(v for v in (encoding, goal) if v)
        subset = [r for r in rows if axes_of(r) == (encoding, goal)]
        written += _basic_figures(out, subset, target, f"{prefix}{name}_")
        title = f"encoding {encoding or 'of the config'}, goal {goal or 'of the config'}"
        written.append(threshold_figure(subset, target / f"{prefix}{name}_threshold.png", title))
    return written


def _basic_figures(
    out: Path, rows: Sequence[dict[str, Any]], target: Path, prefix: str
) -> list[Path]:
    written = [
        heatmap(rows, target / f"{prefix}heatmap.png"),
        success_vs_past(rows, target / f"{prefix}success_vs_p.png"),
        speed_and_gait(rows, target / f"{prefix}speed_gait_vs_p.png"),
    ]
    # Learning curves for every N that learns at all (else the largest N), one file each.
    units = sorted({r["units"] for r in rows if (r["success_rate_last10"] or 0) > 0})
    for n in units or [max(r["units"] for r in rows)]:
        curves = learning_curves(out, rows, target / f"{prefix}curves_N{n}.png", units=n)
        if curves is not None:
            written.append(curves)
    return written
