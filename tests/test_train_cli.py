"""``snake-bullet train`` / ``evaluate`` end to end on a tiny run: the run-directory contract."""

from __future__ import annotations

import csv
import json
from collections import Counter

import pytest

from training.cli import main
from training.learner.config import load_config
from training.learner.qtable import QTable
from training.learner.task import OUTCOMES
from training.learner.trainer import Trainer

TINY = ["--units", "3", "--past", "2", "--trials", "40", "--checkpoint-every", "10"]


@pytest.fixture
def cache(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("cache"))


def test_train_writes_the_documented_run_directory(tmp_path, cache, capsys) -> None:
    out = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(out), "--cache-dir", cache]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {
        "config.toml",
        "checkpoint.sbc",
        "history.csv",
        "qtable.npz",
        "summary.json",
        "learning_curve.png",
        "locomotion.png",
    }
    with open(out / "history.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["trial", "outcome", "steps", "return"]
    assert [int(r["trial"]) for r in rows] == list(range(1, 41))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 40
    tally = Counter(r["outcome"] for r in rows)
    assert summary["outcomes"] == {name: tally[name] for name in OUTCOMES}
    successes = sum(r["outcome"] == "success" for r in rows[-4:])
    assert summary["success_rate_last_10pct"] == successes / 4
    # The greedy result is that of the saved Q-table, rolled out again here. Mutation
    # tried: write_evaluation reporting ``greedy["steps"] + 1``.
    qtable = QTable.load(out / "qtable.npz")
    assert qtable.n_states == summary["qtable"]["states"]
    with Trainer(load_config(out / "config.toml"), cache_dir=cache) as trainer:
        trainer.qtable = qtable
        greedy = trainer.greedy_rollout()
    assert summary["greedy"] == {
        "outcome": greedy["outcome"],
        "steps": greedy["steps"],
        "final_distance_m": round(greedy["final_distance"], 4),
    }
    assert "40 trials" in capsys.readouterr().out


def test_evaluate_rewrites_figure_and_summary(tmp_path, cache, capsys) -> None:
    out = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(out), "--cache-dir", cache]) == 0
    (out / "locomotion.png").unlink()
    before = json.loads((out / "summary.json").read_text())
    assert main(["evaluate", "--run", str(out), "--greedy", "--cache-dir", cache]) == 0
    after = json.loads((out / "summary.json").read_text())
    assert (out / "locomotion.png").stat().st_size > 0
    assert after["greedy"] == before["greedy"]  # the same saved policy rolls out the same way
    assert "greedy policy" in capsys.readouterr().out


def test_native_friction_falls_back_to_the_continuous_backend(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    args = ["train", "--units", "2", "--past", "1", "--trials", "2", "--friction", "native"]
    assert main([*args, "--out", str(out)]) == 0
    assert "using the continuous backend" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "continuous"


def test_evaluate_writes_a_gif(tmp_path, cache) -> None:
    import imageio.v3 as iio

    out = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(out), "--cache-dir", cache]) == 0
    gif = tmp_path / "greedy.gif"
    assert main(["evaluate", "--run", str(out), "--gif", str(gif), "--cache-dir", cache]) == 0
    frames = iio.imread(gif, index=None)
    # Bounded (write_gif subsamples to <= 120; the GIF encoder also merges identical frames).
    assert 1 < len(frames) <= 120
    assert frames.shape[-1] == 3


def test_resume_refuses_a_checkpoint_from_another_config(tmp_path, cache, capsys) -> None:
    """A hand-edited config.toml cannot silently continue a checkpoint it did not write."""
    out = tmp_path / "run"
    assert main(["train", *TINY, "--out", str(out), "--cache-dir", cache]) == 0
    config = out / "config.toml"
    config.write_text(config.read_text().replace("alpha = 0.5", "alpha = 0.25"))
    checkpoint = (out / "checkpoint.sbc").read_bytes()
    capsys.readouterr()
    code = main(["train", "--out", str(out), "--resume", "--trials", "50", "--cache-dir", cache])
    err = capsys.readouterr().err
    assert code == 2 and "different config" in err and len(err.strip().splitlines()) == 1
    assert (out / "checkpoint.sbc").read_bytes() == checkpoint


@pytest.mark.parametrize(
    ("units", "overrides", "expected"),
    [
        (9, {}, 4108),  # the paper body: prefilled
        (11, {}, 15334),  # the largest N at or under the limit
        (12, {}, None),  # 29,680 pairs: on demand
        (9, {"backend": "full"}, None),  # nothing to fill
        (3, {"task.initial_shape": [5, 0, 0]}, None),  # uncounted: on demand
    ],
)
def test_the_fill_choice_follows_the_pair_count(units, overrides, expected) -> None:
    from snake_bullet.propagation import reachable_pair_count
    from training.learner.assembly import PREFILL_MAX_PAIRS, should_prefill

    config = load_config(**{"robot.units": units, **overrides})
    assert should_prefill(config) is (expected is not None)
    if expected is not None:
        task = config.task
        assert reachable_pair_count(task.shape(units), task.actions_deg, 25) == expected
        assert expected <= PREFILL_MAX_PAIRS


@pytest.mark.parametrize(
    ("flags", "prefill"), [([], True), (["--prefill"], True), (["--on-demand"], False)]
)
def test_train_prefills_small_bodies_unless_told(
    tmp_path, cache, monkeypatch, flags, prefill
) -> None:
    """The default prefills N = 3 (36 pairs); ``--on-demand`` keeps it from doing so."""
    import training.run as run_module

    calls: list[int] = []
    real = run_module.prefill_cache
    monkeypatch.setattr(
        run_module, "prefill_cache", lambda t, j=None: calls.append(1) or real(t, j)
    )
    out = tmp_path / "run"
    assert (
        main(["train", *TINY, "--out", str(out), "--cache-dir", cache, "--jobs", "1", *flags]) == 0
    )
    assert bool(calls) is prefill


def test_prefill_and_on_demand_exclude_each_other(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["train", *TINY, "--out", str(tmp_path / "r"), "--prefill", "--on-demand"])
    assert stop.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
