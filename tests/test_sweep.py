"""Learning sweep: resumability, results.csv, metrics, plots, CLI errors and the Ray executor."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

import training.study.sweep.cells as cells_module
from snake_bullet.errors import ConfigError, RunDirError
from training.cli import main
from training.learner.config import load_config
from training.learner.metrics import learning_window
from training.report.sweep_results import COLUMNS, read_results
from training.study.sweep.cells import Cell, plan_cells
from training.study.sweep.driver import Sweep

TINY = {"units": [2], "pasts": [0, 1], "seeds": [0], "trials": 30}


def _sweep(out: Path, cache: Path, jobs: int = 1, **kwargs: object) -> Sweep:
    cells = plan_cells(TINY["units"], TINY["pasts"], TINY["seeds"], TINY["trials"])
    return Sweep(
        out, load_config(), cells, cache_dir=str(cache), jobs=jobs, progress=False, **kwargs
    )


def _snapshot(directory: Path) -> dict[str, tuple[int, bytes]]:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in directory.glob("*.json")}


def _rows_without_wall(path: Path) -> list[dict[str, object]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_results(path)]


@pytest.fixture
def tiny(tmp_path: Path) -> tuple[Path, Path, list[dict[str, object]]]:
    out, cache = tmp_path / "sweep", tmp_path / "cache"
    rows = _sweep(out, cache).run()
    return out, cache, rows


def test_resume_skips_finished_cells(tiny, monkeypatch) -> None:
    out, cache, rows = tiny
    assert len(rows) == 2
    before = _snapshot(out / "cells")
    assert sorted(before) == ["N2-p0-s0-t30.json", "N2-p1-s0-t30.json"]

    def must_not_run(*args: object, **kwargs: object) -> None:
        raise AssertionError("a finished cell ran again")

    monkeypatch.setattr(cells_module, "run_cell", must_not_run)
    again = _sweep(out, cache)
    assert again.pending() == []
    assert again.run() == rows
    assert _snapshot(out / "cells") == before  # same bytes, same mtimes: nothing rewritten


def test_resume_runs_only_missing_cells(tiny, monkeypatch) -> None:
    out, cache, _ = tiny
    (out / "cells" / "N2-p1-s0-t30.json").unlink()
    kept = _snapshot(out / "cells")
    calls: list[str] = []
    real = cells_module.run_cell

    def counting(base, cell, *args, **kwargs):
        calls.append(cell.name)
        return real(base, cell, *args, **kwargs)

    monkeypatch.setattr(cells_module, "run_cell", counting)
    _sweep(out, cache).run()
    assert calls == ["N2-p1-s0-t30"]
    assert {k: v for k, v in _snapshot(out / "cells").items() if k in kept} == kept
    assert len(read_results(out / "results.csv")) == 2


def test_a_failing_cell_keeps_the_others_and_is_reported(tmp_path: Path, monkeypatch) -> None:
    real = cells_module.run_cell

    def failing(base, cell, *args, **kwargs):
        if cell.past == 0:
            raise ConfigError("boom")
        return real(base, cell, *args, **kwargs)

    monkeypatch.setattr(cells_module, "run_cell", failing)
    out = tmp_path / "failing"
    with pytest.raises(RunDirError, match=r"1 of 2 cells failed .*N2-p0-s0-t30: ConfigError: boom"):
        _sweep(out, tmp_path / "cache").run()
    assert sorted(p.name for p in (out / "cells").glob("*.json")) == ["N2-p1-s0-t30.json"]
    monkeypatch.setattr(cells_module, "run_cell", real)
    assert len(_sweep(out, tmp_path / "cache").run()) == 2  # the rerun retries only the failure


def test_results_csv_columns_and_values(tiny) -> None:
    """Each row's metrics are those of the same cell trained again on its own. Mutation
    tried: ``success_rate_last10`` as ``1 - rate`` in ``history_metrics``."""
    from training.learner.metrics import tail_length
    from training.learner.trainer import Trainer

    out, cache, _ = tiny
    with (out / "results.csv").open(newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        body = list(reader)
    assert tuple(header) == COLUMNS
    assert len(body) == 2
    for row in read_results(out / "results.csv"):
        assert (row["units"], row["seed"], row["trials"]) == (2, 0, 30)
        assert row["window"] == learning_window(30) == 6
        cell = Cell(row["units"], row["past"], row["seed"], row["trials"])
        with Trainer(cell.config(load_config()), cache_dir=str(cache)) as trainer:
            trainer.learn()
            tail = trainer.history.successes()[-tail_length(30, 0.1) :]
            greedy = trainer.greedy_rollout()
        assert row["success_rate_last10"] == float(tail.mean())
        assert row["greedy_outcome"] == greedy["outcome"]
        success = greedy["outcome"] == "success"
        assert row["greedy_steps"] == (greedy["steps"] if success else "fails")
        assert row["cache_misses"] == 0  # the pre-fill covered every reachable primitive
        assert row["states_visited"] >= 1 and row["wall_s"] > 0
    record = json.loads((out / "cells" / "N2-p0-s0-t30.json").read_text())
    assert record["cell"] == {
        "units": 2,
        "past": 0,
        "seed": 0,
        "trials": 30,
        "encoding": "",
        "goal": "",
    }
    assert sum(record["outcome_counts"].values()) == 30


def test_process_pool_matches_inline_run(tiny, tmp_path: Path) -> None:
    out, cache, _ = tiny
    pooled = tmp_path / "pooled"
    _sweep(pooled, cache, jobs=2).run()
    assert _rows_without_wall(pooled / "results.csv") == _rows_without_wall(out / "results.csv")


def test_directory_with_another_config_is_refused(tiny) -> None:
    out, cache, _ = tiny
    other = load_config(**{"learning.alpha": 0.25})
    cells = plan_cells([2], [0], [0], 30)
    with pytest.raises(RunDirError, match=r"learning\.alpha"):
        Sweep(out, other, cells, cache_dir=str(cache), jobs=1, progress=False).run()


def test_figures_are_small_pngs(tiny, tmp_path: Path) -> None:
    from training.report.plots_sweep import plot_sweep

    out, _, _ = tiny
    figures = plot_sweep(out, figures=tmp_path / "figs")
    assert len(figures) == 4
    for figure in figures:
        data = figure.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) < 150_000


def test_plan_cells_validates() -> None:
    cells = plan_cells([3, 2, 3], [1, 0], range(2), 10)
    assert cells[0] == Cell(2, 0, 0, 10) and len(cells) == 8
    with pytest.raises(ConfigError):
        plan_cells([], [0], [0], 10)
    with pytest.raises(ConfigError):
        plan_cells([2], [-1], [0], 10)
    with pytest.raises(ConfigError):
        plan_cells([2], [0], [0], 0)


def test_cli_sweep_and_missing_ray(tmp_path: Path, monkeypatch, capsys) -> None:
    out = tmp_path / "cli"
    args = ["sweep", "--units", "2", "--past", "0", "--seeds", "1", "--trials", "20"]
    args += ["--jobs", "1", "--out", str(out), "--cache-dir", str(tmp_path / "c"), "--no-plots"]
    assert main(args) == 0
    assert "1 cells (0 already done)" in capsys.readouterr().out
    assert main(args) == 0
    assert "1 cells (1 already done)" in capsys.readouterr().out
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main([*args, "--executor", "ray"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install" in err and "ray" in err


def test_ray_executor_matches_local(tiny, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray", reason="ray is optional: pip install 'snake-bullet[ray]'")
    out, cache, _ = tiny
    remote = tmp_path / "ray"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        _sweep(remote, cache, jobs=2, executor="ray").run()
        assert _rows_without_wall(remote / "results.csv") == _rows_without_wall(out / "results.csv")
        before = _snapshot(remote / "cells")
        again = _sweep(remote, cache, jobs=2, executor="ray")
        assert again.pending() == []
        again.run()
        assert _snapshot(remote / "cells") == before
    finally:
        ray.shutdown()
