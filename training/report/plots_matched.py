"""Figures of the budget-matched study: trials to 90% and success against p − (N − 1), and
against p itself.

One figure per goal family and x axis, one column per encoding; every N on one axis.
Against p − (N − 1) a Markov threshold would line the curves up at 0; against p the
table's growth (x2 per p, whatever N) lines them up instead.  Trials to 90% are on a
log axis (a constant factor per p is a straight line); a cell whose cap decided it is
drawn hollow at its cap.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from training.report.plots_sweep import _colors, _pyplot, _save


def _series(
    rows: Sequence[dict[str, Any]], n: int, enc: str, goal: str, shift: bool
) -> dict[str, Any]:
    cells = [r for r in rows if (r["units"], r["encoding"], r["goal"]) == (n, enc, goal)]
    pasts = sorted({r["past"] for r in cells})
    out: dict[str, list[float]] = {"x": [], "t90": [], "success": [], "capped_x": [], "cap": []}
    origin = n - 1 if shift else 0
    for p in pasts:
        at = [r for r in cells if r["past"] == p]
        reached = [r["trial_to_90"] for r in at if r["trial_to_90"] is not None]
        out["x"].append(p - origin)
        out["success"].append(100 * float(np.mean([r["success_rate_last10"] for r in at])))
        out["t90"].append(float(np.exp(np.mean(np.log(reached)))) if reached else np.nan)
        capped = [r for r in at if r.get("capped") and r["trial_to_90"] is None]
        if capped:
            out["capped_x"].append(p - origin)
            out["cap"].append(max(r.get("trials_run") or r["trials"] for r in capped))
    return out


def plot_matched(
    rows: Sequence[dict[str, Any]], figures: str | Path, prefix: str = "matched_"
) -> list[Path]:
    plt = _pyplot()
    units = sorted({r["units"] for r in rows})
    colors = _colors(units)
    encodings = sorted({r["encoding"] for r in rows})
    paths = []
    for goal, shift in ((g, s) for g in sorted({r["goal"] for r in rows}) for s in (True, False)):
        fig, axes = plt.subplots(
            2, len(encodings), figsize=(5.2 * len(encodings), 6.4), sharex=True, squeeze=False
        )
        for j, enc in enumerate(encodings):
            top, bottom = axes[0][j], axes[1][j]
            for n in units:
                s = _series(rows, n, enc, goal, shift)
                if not s["x"]:
                    continue
                top.plot(s["x"], s["t90"], "o-", color=colors[n], label=f"N = {n}")
                if s["capped_x"]:
                    top.plot(s["capped_x"], s["cap"], "o", mfc="none", color=colors[n])
                bottom.plot(s["x"], s["success"], "o-", color=colors[n])
            top.set_yscale("log")
            top.set_title(f"{enc or 'config'} encoding, {goal or 'config'} goal")
            top.set_ylabel("trials to 90% (geometric mean)")
            bottom.set_ylabel("success, last 10% of trials (%)")
            bottom.set_xlabel("p − (N − 1)" if shift else "p")
            bottom.set_ylim(0, 102)
            for ax in (top, bottom):
                if shift:
                    ax.axvline(0, color="0.6", lw=0.8, ls="--")
                else:
                    for n in units:
                        ax.axvline(n - 1, color=colors[n], lw=0.8, ls="--")
                ax.grid(alpha=0.3)
            top.legend(fontsize=8)
        fig.suptitle(
            "budget-matched: each cell runs until it settles (hollow: capped); dashed: "
            + ("p = N − 1" if shift else "p = N − 1 of each N")
        )
        fig.subplots_adjust(wspace=0.3)
        name = f"{prefix}{goal or 'config'}_{'threshold' if shift else 'p'}.png"
        paths.append(_save(fig, Path(figures) / name))
    return paths


__all__ = ["plot_matched"]
