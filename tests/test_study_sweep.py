"""The study's sweep plumbing: encoding and goal axes, per-cell measures, up-front refusals."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.sim.engines import BULLET_MS_AT_9
from training.cli import main
from training.learner.config import load_config
from training.report.sweep_results import (
    BASE_COLUMNS,
    mean_interval,
    read_results,
    summarize,
    summary_markdown,
)
from training.study.sweep.aliasing import aliasing_counts
from training.study.sweep.cells import Cell, plan_cells, study_pasts
from training.study.sweep.cost import check_grid
from training.study.sweep.driver import Sweep


def test_study_pasts_is_the_issues_grid() -> None:
    assert study_pasts(7) == list(range(9))
    assert study_pasts(11) == list(range(13))
    assert study_pasts(13) == [0, 6, 9, 10, 11, 12, 13, 14]
    assert study_pasts(15) == [0, 7, 11, 12, 13, 14, 15, 16]


def test_axes_name_cells_and_set_their_configs() -> None:
    cells = plan_cells([3, 2], study_pasts, [0], 10, ("paper", "exact"), ("fixed", "body"))
    assert len(cells) == (4 + 5) * 4
    cell = Cell(3, 2, 0, 10, "exact", "body")
    assert cell.name == "N3-p2-s0-t10-exact-body"
    assert Cell(3, 2, 0, 10).name == "N3-p2-s0-t10"  # sweeps without the axes keep their names
    config = cell.config(load_config())
    assert config.encoding.angle_regions == 12
    assert config.task.goal == (-1.2, 1.2) and config.task.max_steps == 400
    paper = Cell(3, 2, 0, 10, "paper", "fixed").config(load_config(**{"task.goal_scaling": "body"}))
    assert paper.encoding.angle_regions == 6
    assert (paper.task.goal, paper.task.max_steps) == ((-3.0, 3.0), 400)
    with pytest.raises(ConfigError, match="encodings"):
        plan_cells([3], [0], [0], 10, ("metric",))


def test_mean_interval_is_the_t_interval() -> None:
    mean, half = mean_interval([0.5, 0.7])
    assert mean == pytest.approx(0.6) and half == pytest.approx(12.706 * 0.1)
    assert mean_interval([0.4]) == (0.4, None)
    assert mean_interval([1.0, 1.0, 1.0])[1] == 0.0


#: Exact two-sided 95% Student t quantiles t_{0.975, df}: scipy.stats.t.ppf(0.975, df)
#: (scipy 1.17.1), hard-coded so the test runs without scipy; 4.303 and 2.776 in printed
#: t tables.
T975_EXACT = {2: 4.302652729749464, 4: 2.7764451051977987}


@pytest.mark.parametrize(
    "values",
    [[0.2, 0.5, 0.8], [0.1, 0.3, 0.5, 0.7, 0.9]],
    ids=["3-seeds", "5-seeds"],
)
def test_mean_interval_uses_the_t_quantile_of_its_seed_count(values) -> None:
    """3 and 5 seeds use t with 2 and 4 degrees of freedom (the table keeps 3 decimals, so
    it agrees within half a unit of the third, < 2.5e-4 relative).

    Mutation: replacing the quantile in ``mean_interval`` (training/report/sweep_results.py)
    with the 2-seed constant 12.706 fails this; so does the off-by-one
    ``_T975[len(data) - 1]`` (3.182 for 3 seeds).
    """
    df = len(values) - 1
    mean, half = mean_interval(values)
    sd = float(np.std(values, ddof=1))
    assert mean == pytest.approx(float(np.mean(values)), abs=1e-15)
    assert half == pytest.approx(T975_EXACT[df] * sd / np.sqrt(len(values)), rel=2.5e-4)


def test_the_reference_t_quantiles_are_scipys() -> None:
    """The hard-coded references are scipy's quantiles (skipped without scipy).

    Mutation: a digit changed in ``T975_EXACT`` (4.302652729749464 -> 4.302662729749464)
    fails this.
    """
    stats = pytest.importorskip("scipy.stats", reason="scipy is not installed")
    for df, t in T975_EXACT.items():
        assert float(stats.t.ppf(0.975, df)) == pytest.approx(t, rel=1e-12)


def test_aliasing_counts() -> None:
    """Observation 7 came from nodes 1 and 2 (aliased); 8 only from node 3."""
    counts = aliasing_counts({(7, 1), (7, 2), (8, 3)})
    assert counts == {"visited_observations": 2, "aliased_visited": 1, "aliasing_rate": 0.5}
    assert aliasing_counts(set())["aliasing_rate"] is None


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict]]:
    root = tmp_path_factory.mktemp("study")
    cells = plan_cells([2], [1], [0, 1], 30, ("paper", "exact"), ("fixed", "body"))
    sweep = Sweep(
        root / "sweep", load_config(), cells, cache_dir=str(root / "cache"), jobs=1, progress=False
    )
    return root / "sweep", sweep.run()


def test_study_cells_record_the_new_measures(study) -> None:
    """Exact head angle at p = N-1 (N = 2, p = 1): the observation fixes the propagation
    state, so no visited observation is aliased.  Mutations: recording the node after the
    step, or keying on the history alone, break this."""
    out, rows = study
    assert len(rows) == 8
    for row in read_results(out / "results.csv"):
        assert row["encoding"] in ("paper", "exact") and row["goal"] in ("fixed", "body")
        assert row["greedy_success"] == int(row["greedy_outcome"] == "success")
        assert row["visited_observations"] >= 1
        assert 0 <= row["aliased_visited"] <= row["visited_observations"]
        assert row["aliasing_rate"] == pytest.approx(
            row["aliased_visited"] / row["visited_observations"]
        )
        if row["encoding"] == "exact":
            assert row["aliased_visited"] == 0


def test_study_summary_groups_by_axes_with_intervals(study) -> None:
    _, rows = study
    summary = summarize(rows)
    assert [(s["encoding"], s["goal"], s["seeds"]) for s in summary] == [
        ("exact", "body", 2),
        ("exact", "fixed", 2),
        ("paper", "body", 2),
        ("paper", "fixed", 2),
    ]
    assert all(s["success_ci95"] is not None for s in summary)
    text = summary_markdown(rows)
    assert "| encoding | goal |" in text and "± 95% CI" in text and "| exact | body |" in text


def test_old_results_without_the_study_columns_still_read(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(BASE_COLUMNS)
        writer.writerow([2, 0, 0, 30, 6, 0.5, "", "", "", "fails", "timeout", 3, 100, 0, 1.5])
    (row,) = read_results(path)
    assert (row["encoding"], row["goal"], row["aliasing_rate"]) == ("", "", None)
    assert summarize([row])[0]["success_ci95"] is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--units", "30", "--past", "3"], "cannot finish"),
        (["--units", "9", "--past", "60"], "must fit int64"),
        (["--units", "9", "--past", "0..10", "--seeds", "100000"], "cells, more than"),
        (["--units", "1..20000"], "at most 10,000 values"),
        (["--units", "9", "--encodings", "paper,polar"], "encodings"),
    ],
)
def test_grids_that_cannot_run_are_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    out = tmp_path / "never"
    try:
        code = main(["sweep", *argv, "--out", str(out), "--no-plots"])
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not out.exists()


def test_cost_estimate_of_a_grid() -> None:
    cells = plan_cells([7, 9], [0, 8], [0], 100)
    est = check_grid(load_config(), cells, jobs=2)
    assert est["cells"] == 4
    assert est["max_agent_steps"] == 4 * 100 * 400
    # reachable (shape, target) pairs from straight: N = 7 -> 1100, N = 9 -> 4108
    assert est["primitives_per_n"] == {7: 1100, 9: 4108}
    # The one fill cost model (the PyBullet engine record): N <= 9 costs BULLET_MS_AT_9 per
    # primitive, one primitive per mirror couple.
    expected = (1100 + 4108) / 2 * BULLET_MS_AT_9 / 1000 / 3600
    assert est["cold_fill_cpu_hours"] == pytest.approx(expected)


def test_study_figures_per_encoding_and_goal(study, tmp_path: Path) -> None:
    """Each (encoding, goal) is drawn apart, with its threshold figure; never mixed."""
    from training.report.plots_sweep import plot_sweep

    out, _ = study
    figures = plot_sweep(out, figures=tmp_path / "figs")
    names = sorted(f.name for f in figures)
    assert "sweep_exact_body_threshold.png" in names
    assert "sweep_paper_fixed_heatmap.png" in names
    assert sum(n.endswith("_threshold.png") for n in names) == 4
    for figure in figures:
        data = figure.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) < 150_000
