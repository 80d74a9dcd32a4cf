"""Transfer across N: ``snake-bullet evaluate --units M`` on a tiny trained run (N=3 -> 5)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from snake_bullet.errors import ConfigError
from training.cli import main
from training.learner.config import load_config
from training.learner.qtable import QTable
from training.learner.task import OUTCOMES
from training.study.transfer.rollout import check_applies, target_config


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A 40-trial run at N = 3, p = 2, trials capped at 30 steps (real cached physics)."""
    root = tmp_path_factory.mktemp("transfer")
    config = root / "short.toml"
    config.write_text("[task]\nmax_steps = 30\n", encoding="utf-8")
    cache, out = str(root / "cache"), root / "run"
    argv = ["train", "--config", str(config), "--units", "3", "--past", "2", "--trials", "40"]
    assert main([*argv, "--out", str(out), "--cache-dir", cache]) == 0
    return out, cache


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_native_greedy_matches_the_runs_own_rollout(trained, capsys) -> None:
    """On its own body the transfer rollout is the run's greedy rollout, step for step."""
    out, cache = trained
    got = _json(
        capsys, ["evaluate", "--run", str(out), "--units", "3", "--cache-dir", cache, "--json"]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert got["greedy"] == {k: summary["greedy"][k] for k in ("outcome", "steps")}
    assert (got["trained_units"], got["units"], got["past"]) == (3, 3, 2)


def test_transfer_to_five_units_greedy_and_stochastic(trained, capsys) -> None:
    out, cache = trained
    argv = ["evaluate", "--run", str(out), "--units", "5", "--stochastic", "--episodes", "3"]
    argv += ["--seed", "4", "--cache-dir", cache, "--json"]
    first = _json(capsys, argv)
    assert first["units"] == 5 and first["trained_units"] == 3
    assert first["greedy"]["outcome"] in OUTCOMES and 1 <= first["greedy"]["steps"] <= 30
    stochastic = first["stochastic"]
    assert sum(stochastic["outcomes"].values()) == stochastic["episodes"] == 3
    assert stochastic["success_rate"] == stochastic["outcomes"]["success"] / 3
    assert stochastic["temperature"] == 1.0
    assert _json(capsys, argv) == first  # seeded: the same episodes again


def test_human_output_and_gif_refusal(trained, capsys) -> None:
    out, cache = trained
    assert (
        main(
            ["evaluate", "--run", str(out), "--stochastic", "--episodes", "2", "--cache-dir", cache]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "on N=3: greedy" in text and "of 2 episodes" in text
    assert main(["evaluate", "--run", str(out), "--units", "5", "--gif", "x.gif"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_a_table_of_another_encoding_is_refused() -> None:
    """Mutation: without the size check a smaller table would index out of range mid-run."""
    config = load_config(None, **{"robot.units": 5, "encoding.past": 2})
    with pytest.raises(ConfigError, match="Q-table on the target body"):
        check_applies(QTable(10, 2), config)
    assert check_applies(QTable(6 * 10 * 6 * 7, 2), config).n_states == 6 * 10 * 6 * 7


def test_an_initial_shape_does_not_transfer() -> None:
    source = load_config(None, **{"robot.units": 3, "task.initial_shape": (5, 0, 0)})
    with pytest.raises(ConfigError, match="initial_shape"):
        target_config(source, 5)
    assert target_config(source, 3) == source


def test_the_transfer_study_trains_once_and_compares_with_native(tmp_path, capsys) -> None:
    """Sources at N = 3 and 5 (one p for both), each rolled out on both bodies; a second
    call reuses the finished runs instead of training again."""
    from training.cli import main

    out, cache = tmp_path / "transfer", str(tmp_path / "cache")
    argv = [
        "report",
        "transfer",
        "--units",
        "3,5",
        "--seeds",
        "1",
        "--trials",
        "20",
        "--episodes",
        "3",
        "--past",
        "4",
    ]
    argv += ["--out", str(out), "--cache-dir", cache, "--jobs", "1"]
    assert main(argv) == 0
    first = json.loads((out / "transfer.json").read_text())
    assert sorted((r["trained_units"], r["units"]) for r in first) == [
        (3, 3),
        (3, 5),
        (5, 3),
        (5, 5),
    ]
    assert {(r["past"], r["encoding"]) for r in first} == {(4, "paper")}
    for r in first:
        assert r["greedy_success"] in (0, 1) and 0 <= r["stochastic_success"] <= 1
    table = capsys.readouterr().out
    assert "| 3 | 5 |" in table and "| 5 | 3 |" in table
    stamp = (out / "N5-p4-paper-s0" / "summary.json").stat().st_mtime_ns
    assert main(argv) == 0
    assert (out / "N5-p4-paper-s0" / "summary.json").stat().st_mtime_ns == stamp  # reused
    assert json.loads((out / "transfer.json").read_text()) == first  # seeded rollouts
    with pytest.raises(SystemExit) as usage:  # argparse: exit 2, one line
        main(["report", "transfer", "--seeds", "0"])
    assert usage.value.code == 2
