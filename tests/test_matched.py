"""The budget-matched study's tables and figures, from crafted results rows."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from training.cli import main
from training.study.sweep.matched import cell_table, factor_table, t90_factors


def _row(n: int, p: int, seed: int, t90: int | None, **extra: object) -> dict[str, object]:
    row: dict[str, object] = {
        "units": n,
        "past": p,
        "seed": seed,
        "trials": 400_000,
        "trials_run": 20_000 if t90 is not None else 400_000,
        "capped": 0 if t90 is not None else 1,
        "success_rate_last10": 0.98 if t90 is not None else 0.1,
        "trial_to_90": t90,
        "greedy_steps": 80 if t90 is not None else "fails",
        "greedy_success": int(t90 is not None),
        "aliasing_rate": 0.0,
        "encoding": "exact",
        "goal": "body",
    }
    return {**row, **extra}


def test_the_factor_per_p_is_the_paired_geometric_mean() -> None:
    rows = [
        _row(9, 7, 0, 4_000),
        _row(9, 7, 1, 5_000),
        _row(9, 8, 0, 8_000),  # x2.0 for seed 0
        _row(9, 8, 1, 12_500),  # x2.5 for seed 1
        _row(9, 9, 0, None),  # capped: no factor into p = 9 for seed 0
        _row(9, 9, 1, 20_000),
    ]
    by_p: dict[int, list[dict[str, object]]] = {}
    for r in rows:
        by_p.setdefault(r["past"], []).append(r)  # type: ignore[arg-type]
    steps = t90_factors(by_p)  # type: ignore[arg-type]
    assert [(s["from"], s["to"], s["seeds"]) for s in steps] == [(7, 8, 2), (8, 9, 1)]
    assert steps[0]["factor"] == pytest.approx(math.sqrt(2.0 * 2.5))
    assert steps[0]["low"] < steps[0]["factor"] < steps[0]["high"]
    assert steps[1]["factor"] == pytest.approx(1.6) and steps[1]["low"] is None
    table = factor_table(rows)
    assert f"**×{math.sqrt(5):.2f} [" in table  # the step into p = N - 1 = 8 is bold
    assert "×1.60 (1 seed)" in table
    cells = cell_table(rows)
    assert "| 9 | 8* | exact | body | 2 |" in cells
    assert "| 9 | 9 | exact | body | 2 | 54.0 ± 559.1% | 20,000 | 1/2 | 210,000 | 1 |" in cells


def test_the_report_and_figures_from_a_results_file(tmp_path: Path, capsys) -> None:
    from training.report.sweep_results import results_csv

    rows = [_row(n, p, s, 1_000 * (p + s + 1)) for n in (9, 11) for p in (7, 8, 9) for s in (0, 1)]
    rows += [_row(9, 8, 0, 9_000, goal="fixed")]
    path = tmp_path / "results.csv"
    path.write_text(results_csv(rows))
    assert main(["report", "matched", str(path), "--figures", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr()
    assert "## Trials to 90%" in out.out and "| 11 | exact | body |" in out.out
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == [
        "matched_body_p.png",
        "matched_body_threshold.png",
        "matched_fixed_p.png",
        "matched_fixed_threshold.png",
    ]
    assert all((tmp_path / "figs" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
    assert main(["report", "matched", str(tmp_path / "missing.csv")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_the_engine_table_pairs_cells_by_seed() -> None:
    from training.study.sweep.matched import engine_table

    mine = [_row(9, 8, s, 8_000) for s in (0, 1, 2)]
    other = [_row(9, 8, s, 10_000, success_rate_last10=0.95) for s in (0, 1)]  # seed 2 absent
    other += [_row(11, 10, 0, 30_000)]  # no partner on this engine: left out
    table = engine_table(mine, other)
    lines = table.splitlines()
    assert len(lines) == 3  # header, rule, the one shared (N, p, encoding, goal)
    assert lines[2].startswith("| 9 | 8* | exact | body | 2 | 98.0% / 95.0% | -3.0 ± 0.0 |")
    assert "×1.25 [1.25, 1.25]" in lines[2]


def test_the_sweep_summary_counts_capped_cells_of_a_plateau_sweep() -> None:
    from training.report.sweep_results import summary_markdown

    rows = [_row(9, 8, 0, 8_000, budget="plateau"), _row(9, 8, 1, None, budget="plateau")]
    for row in rows:
        row.update(window=1000, mean_steps_success_last10=None, greedy_outcome="success")
        row.update(states_visited=1, n_states=2, cache_misses=0, wall_s=1.0)
    table = summary_markdown(rows).splitlines()
    assert table[0].endswith("| capped |")
    assert table[2].endswith("| 1/2 |")
    fixed = [{**r, "budget": "fixed"} for r in rows]
    assert "capped" not in summary_markdown(fixed)  # fixed sweeps keep their table


def test_replace_swaps_whole_groups() -> None:
    from training.study.sweep.matched import replace_groups

    old = [_row(15, 14, s, None) for s in range(3)] + [_row(15, 13, 0, 9_000)]
    new = [_row(15, 14, s, 400_000, trials=1_000_000) for s in range(2)]
    merged = replace_groups(old, new)
    assert sorted((r["past"], r["seed"], r["trials"]) for r in merged) == [
        (13, 0, 400_000),
        (14, 0, 1_000_000),
        (14, 1, 1_000_000),
    ]  # the p = 14 group is the newer one whole, seed 2 of the old one included
