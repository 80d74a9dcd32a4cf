"""Threshold effects from a sweep's rows: paired by seed, exact on a planted step."""

from __future__ import annotations

from pathlib import Path

import pytest

from training.cli import main
from training.report.sweep_results import COLUMNS, results_csv
from training.study.sweep.threshold import effects_markdown, paired_step, threshold_effects

NOISE = {0: 0.00, 1: 0.05, 2: -0.03}


def _rows(units: int, jump: float, encoding: str = "exact") -> list[dict]:
    """Success 0.2 below p = N - 1 and 0.2 + jump from it, plus a per-seed offset."""
    rows = []
    for past in range(units + 2):
        for seed, offset in NOISE.items():
            rate = 0.2 + (jump if past >= units - 1 else 0.0) + offset
            row = dict.fromkeys(COLUMNS)
            row.update(
                units=units, past=past, seed=seed, trials=100, success_rate_last10=rate,
                encoding=encoding, goal="body", greedy_success=int(past >= units - 1),
            )  # fmt: skip
            rows.append(row)
    return rows


def test_a_planted_step_is_found_exactly_where_it_is() -> None:
    (effect,) = threshold_effects(_rows(5, 0.6))
    assert effect["into"]["mean"] == pytest.approx(0.6, abs=1e-12)
    assert effect["into"]["ci95"] == pytest.approx(0.0, abs=1e-12)  # the seed offsets cancel
    assert effect["before"]["mean"] == pytest.approx(0.0, abs=1e-12)
    assert effect["after"]["mean"] == pytest.approx(0.0, abs=1e-12)
    assert effect["gap"]["mean"] == pytest.approx(0.6, abs=1e-12)
    assert effect["greedy_into"]["mean"] == 1.0 and effect["greedy_gap"]["mean"] == 1.0
    assert effect["at"][0] == pytest.approx(0.8 + sum(NOISE.values()) / 3)


def test_pairing_uses_only_common_seeds_and_unpaired_spread_shows() -> None:
    cells = {3: {0: 0.1, 1: 0.5, 2: 0.9}, 4: {0: 0.2, 1: 0.6}}
    step = paired_step(cells, 3, 4)
    assert step["seeds"] == 2 and step["mean"] == pytest.approx(0.1)
    assert paired_step(cells, 4, 5) is None


def test_the_table_and_the_command(tmp_path: Path, capsys) -> None:
    rows = _rows(5, 0.6) + _rows(7, 0.0, encoding="paper")
    text = effects_markdown(rows)
    assert "| 5 | exact | body | " in text and "+60.0 ± 0.0" in text
    assert "| 7 | paper | body | " in text
    path = tmp_path / "results.csv"
    path.write_text(results_csv(rows))
    assert main(["report", "threshold", str(path)]) == 0
    assert capsys.readouterr().out == text
    assert main(["report", "threshold", str(tmp_path / "missing.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no results.csv" in err
