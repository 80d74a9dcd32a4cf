"""The aliasing tables of docs/markov_tables.md, from
:func:`training.study.markov.check.markov_check`.

Regenerate with ``snake-bullet report markov-tables > docs/markov_tables.md``.
"""

from __future__ import annotations

from collections.abc import Sequence

from training.study.markov.check import DEFAULT_SAMPLES, TABLE_MAX_UNITS, markov_check


def _table(title: str, units: Sequence[int], pasts: Sequence[int], **kwargs: object) -> list[str]:
    """One markdown table; cells beyond ``P = max(10, N + 1)`` are left empty ("")."""
    lines = [f"### {title}", "", "| N \\ P | " + " | ".join(str(p) for p in pasts) + " |"]
    lines.append("|---|" + "---|" * len(pasts))
    for n in units:
        results = [
            markov_check(n, p, **kwargs) if p <= max(10, n + 1) else None  # type: ignore[arg-type]
            for p in pasts
        ]
        cells = [
            "" if r is None else f"{r['aliased_observations']}/{r['observations']}" for r in results
        ]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def tables_markdown() -> str:
    """The aliasing tables in docs/markov_tables.md (``snake-bullet report markov-tables``)."""
    units, pasts = range(2, TABLE_MAX_UNITS + 1), range(TABLE_MAX_UNITS + 2)
    out = [
        "# Markov (aliasing) check tables",
        "",
        "Regenerate: `snake-bullet report markov-tables > docs/markov_tables.md`",
        "",
        f"N = 2..{TABLE_MAX_UNITS}, P = 0..max(10, N + 1).",
        "Cells: `aliased_observations/observations`.  An observation is (head-angle",
        "region, last min(t, P) actions); it is aliased when more than one full",
        "propagation state (angles + pending changes) can produce it.  0 = Markov.",
        "Joint limit ±25°, actions ±5°.  A region width at or below the 5° action step",
        "(5° and 1° alike) is the exact head angle; wider regions follow the learner's",
        "numpy.histogram convention (last region closed).  Random starts: all 11^N grid",
        f"shapes for N <= 4, else {DEFAULT_SAMPLES} shapes drawn with default_rng(0) (a",
        "lower bound: with all starts every observation is aliased for N >= 2 and",
        "P <= N + 8, because the tail joint moves less than 50° within the history, so",
        "its start angle can be shifted by 5° without changing the observation).",
        "",
    ]
    out += _table("Exact head angle (1° regions), straight start", units, pasts, angle_bin_deg=1)
    out += _table("5° regions, straight start", units, pasts, angle_bin_deg=5)
    out += _table("10° regions, straight start", units, pasts, angle_bin_deg=10)
    out += _table("5° regions, random start", units, pasts, angle_bin_deg=5, initial="random")
    out += _table(
        "Exact head angle (1° regions), random start",
        units,
        pasts,
        angle_bin_deg=1,
        initial="random",
    )
    return "\n".join(out)
