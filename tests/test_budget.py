"""Sweep budget rules: the plateau criterion, early stops that only truncate a run, the
rule kept by a sweep directory, and grids whose learning cannot finish refused up front."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fakes import learner_config, steering_trainer

from snake_bullet.errors import ConfigError, RunDirError
from training.cli import main
from training.cli.sweep import BUDGET_KINDS
from training.learner.config import load_config
from training.learner.metrics import first_reaching
from training.learner.task import PENALTY_JOINT, SUCCESS
from training.study.sweep.budget import KINDS, WINDOW, BudgetRule, settle_columns
from training.study.sweep.cells import matched_pasts, plan_cells
from training.study.sweep.cost import MAX_LEARN_HOURS, check_grid
from training.study.sweep.driver import Sweep

PLATEAU = BudgetRule("plateau")


def _history(wins: np.ndarray) -> list[int]:
    return [SUCCESS if w else PENALTY_JOINT for w in wins]


@pytest.mark.parametrize("seed", range(4))
def test_the_watch_finds_trial_to_90_as_the_metrics_do(seed: int) -> None:
    """Fed in uneven chunks, the running t90 equals ``first_reaching`` on the whole history."""
    rng = np.random.default_rng(seed)
    p = np.clip(np.linspace(0.3, 1.0, 12_000) + rng.normal(0, 0.05, 12_000), 0, 1)
    wins = rng.random(12_000) < p
    outcome = _history(wins)
    watch = PLATEAU.watch()
    for end in [*sorted(rng.choice(np.arange(1, 12_000), 30, replace=False)), 12_000]:
        watch.settled(outcome[:end])
    assert watch.t90 == first_reaching(wins, WINDOW, 0.9)
    assert watch.t90 is not None  # the history does reach 90%


def test_a_cell_at_90_percent_settles_at_settle_times_its_t90() -> None:
    wins = np.zeros(100_000, dtype=bool)
    wins[30_000:] = True  # 90% over 1,000 trials first at trial 30,900
    outcome = _history(wins)
    t90 = first_reaching(wins, WINDOW, 0.9)
    assert t90 == 30_900
    watch = PLATEAU.watch()
    stops = [t for t in range(500, 100_001, 500) if watch.settled(outcome[:t])]
    assert stops[0] == 46_500  # the first check at or after 1.5 x 30,900 = 46,350
    assert watch.reason == "90%"


def test_a_flat_plateau_below_90_settles_and_a_flat_zero_never_does() -> None:
    rng = np.random.default_rng(0)
    flat = _history(rng.random(40_000) < 0.7)  # 70% throughout: flat from the start
    watch = PLATEAU.watch()
    assert not watch.settled(flat[:19_999])  # never before min_trials
    assert watch.settled(flat[:20_000]) and watch.reason == "flat"
    never = _history(np.zeros(40_000, dtype=bool))
    watch = PLATEAU.watch()
    assert not any(watch.settled(never[:t]) for t in range(500, 40_001, 500))
    assert settle_columns(PLATEAU, never) == {
        "budget": "plateau",
        "trials_run": 40_000,
        "settled": "",
        "capped": 1,
    }


def test_a_fixed_budget_row_says_whether_its_budget_decided_it() -> None:
    climbing = np.zeros(20_000, dtype=bool)
    climbing[15_000:] = True  # reaches 90% at 15,900: 20,000 < 1.5 x 15,900
    columns = settle_columns(BudgetRule(), _history(climbing))
    assert columns["settled"] == "" and columns["capped"] == 1
    early = np.zeros(20_000, dtype=bool)
    early[2_000:] = True  # 90% at 2,900: settled long before 20,000
    columns = settle_columns(BudgetRule(), _history(early))
    assert columns == {"budget": "fixed", "trials_run": 20_000, "settled": "90%", "capped": 0}


def test_an_early_stop_only_truncates_the_run() -> None:
    """The plateau rule stops a trainer at a chunk boundary; its history and the first t
    trials of the same seed's longer run are the same, trial for trial."""
    config = learner_config(**{"learning.trials": 3_000})
    stopped, _ = steering_trainer(config)
    stopped.learn(chunk=250, until=lambda h: len(h) >= 1_250)
    assert len(stopped.history) == 1_250
    full, _ = steering_trainer(config)
    full.learn()
    assert len(full.history) == 3_000
    for column in ("outcome", "steps", "returns"):
        assert getattr(stopped.history, column) == getattr(full.history, column)[:1_250]


def test_rules_validate_and_the_cli_offers_every_kind() -> None:
    assert BUDGET_KINDS == KINDS
    for bad in (
        {"kind": "forever"},
        {"min_trials": 4_999},
        {"settle": 0.5},
        {"tolerance": -0.1},
        {"check_every": 0},
        {"floor": True},
    ):
        with pytest.raises(ConfigError):
            BudgetRule(**bad)  # type: ignore[arg-type]
    assert BudgetRule.from_dict(None) == BudgetRule()  # manifests from before the rules
    with pytest.raises(ConfigError, match="budget rule"):
        BudgetRule.from_dict({"kind": "plateau", "patience": 3})


def test_the_law_predicts_more_trials_per_p_within_the_bounds() -> None:
    cap = 400_000
    exact = [PLATEAU.predicted_trials(p, "exact", cap) for p in range(4, 18)]
    assert exact[0] == PLATEAU.min_trials and exact[-1] == cap
    assert exact == sorted(exact)
    assert PLATEAU.predicted_trials(12, "exact", cap) == 117_668  # ceil(1.5 x 8,364 x 1.75^4)
    assert PLATEAU.predicted_trials(13, "paper", cap) == 117_668  # the paper's bins: one p on
    assert BudgetRule().predicted_trials(12, "exact", cap) == cap


def test_matched_pasts_span_half_the_body_to_past_the_threshold() -> None:
    assert matched_pasts(9) == [4, 5, 6, 7, 8, 9, 10]
    assert matched_pasts(15) == list(range(7, 17))


def _tiny_sweep(out: Path, budget: BudgetRule) -> Sweep:
    cells = plan_cells([2], [0], [0], 30)
    return Sweep(
        out,
        load_config(),
        cells,
        cache_dir=str(out / "cache"),
        jobs=1,
        progress=False,
        budget=budget,
    )


def test_a_sweep_resumed_under_another_rule_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    rows = _tiny_sweep(out, BudgetRule()).run()
    assert rows[0]["budget"] == "fixed" and rows[0]["trials_run"] == 30
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["budget"] == BudgetRule().to_dict()
    with pytest.raises(RunDirError, match="budget rule") as info:
        _tiny_sweep(out, PLATEAU).run()
    assert "\n" not in str(info.value)
    assert _tiny_sweep(out, BudgetRule()).run() == rows  # the same rule resumes
    # A manifest from before the rules (no "budget") is a fixed-budget sweep.
    del manifest["budget"]
    (out / "sweep.json").write_text(json.dumps(manifest))
    assert _tiny_sweep(out, BudgetRule()).run() == rows
    with pytest.raises(RunDirError, match="budget rule"):
        _tiny_sweep(out, PLATEAU).run()


def test_learning_that_cannot_finish_is_refused_with_its_estimate() -> None:
    cells = plan_cells([9], [16], range(400), 1_000_000, encodings=("exact",))
    with pytest.raises(ConfigError, match=f"over the {MAX_LEARN_HOURS:g} h limit") as info:
        check_grid(load_config(), cells, jobs=1, budget=PLATEAU)
    assert "agent steps expected" in str(info.value)
    small = check_grid(load_config(), plan_cells([9], [4], [0], 1_000_000), 1, PLATEAU)
    assert small["expected_agent_steps"] == 20_000 * 239  # min_trials x the paper's steps/trial


def test_cli_budget_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "never"
    code = main(["sweep", "--units", "2", "--min-trials", "6000", "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--min-trials needs --budget plateau" in err
    with pytest.raises(SystemExit) as info:
        main(["sweep", "--units", "2", "--budget", "forever", "--out", str(out)])
    assert info.value.code == 2
    assert not out.exists()
