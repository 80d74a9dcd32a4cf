"""State/action-space sizes, eqs. (8)–(11), and ``snake-bullet spaces``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from snake_bullet.errors import ConfigError
from training import cli
from training.study.markov.spaces import format_bytes, space_sizes, space_table


@pytest.fixture
def main(monkeypatch: pytest.MonkeyPatch):
    """The real ``main`` with only this subcommand, so others' modules cannot break it."""
    monkeypatch.setattr(cli, "COMMANDS", ("spaces",))
    return cli.main


def test_subcommand_registered() -> None:
    assert "spaces" in cli.COMMANDS


def test_paper_nine_units() -> None:
    row = space_sizes(9, 60, 6, 2)
    assert row["S_os"] == 60 * 6**9 == 604_661_760
    assert row["S_oa"] == 512
    assert row["S_ps"] == 60 * 6 * 2**8 == 92_160
    assert row["S_pa"] == 2
    assert row["original_q_bytes"] == 604_661_760 * 512 * 8 == 2_476_694_568_960
    assert row["proposed_q_bytes"] == 92_160 * 2 * 8 == 1_474_560


def test_one_unit_methods_coincide() -> None:
    row = space_sizes(1, 60, 6, 2)
    assert row["S_os"] == row["S_ps"] == 360
    assert row["S_oa"] == row["S_pa"] == 2


def test_big_n_is_exact_beyond_int64() -> None:
    int64_max = 2**63 - 1
    row20 = space_table([20])[0]
    assert row20["S_os"] == 60 * 6**20 == 219_369_506_403_778_560  # still fits int64
    assert row20["original_q_bytes"] == 60 * 6**20 * 2**20 * 8 == 1_840_204_796_374_788_058_644_480
    # The dense original table passes int64 at N = 16, S_os itself at N = 23.
    assert space_sizes(15, 60, 6, 2)["original_q_bytes"] <= int64_max
    assert space_sizes(16, 60, 6, 2)["original_q_bytes"] > int64_max
    assert space_sizes(22, 60, 6, 2)["S_os"] == 7_897_302_230_536_028_160 <= int64_max
    row23 = space_sizes(23, 60, 6, 2)
    assert type(row23["S_os"]) is int
    assert row23["S_os"] == 47_383_813_383_216_168_960 > int64_max


def test_table_order_and_defaults() -> None:
    rows = space_table([3, 1, 2])
    assert [r["units"] for r in rows] == [3, 1, 2]
    assert rows[0] == space_sizes(3, 60, 6, 2)


@pytest.mark.parametrize(
    "args",
    [([0], 60, 6, 2), ([3], 0, 6, 2), ([3], 60, -1, 2), ([3], 60, 6, 0), ([], 60, 6, 2)],
)
def test_rejects_bad_counts(args: tuple) -> None:
    with pytest.raises(ConfigError):
        space_table(*args)


@pytest.mark.parametrize(
    ("size", "text"),
    [
        (0, "0 B"),
        (1023, "1023 B"),
        (1024, "1.0 KiB"),
        (1536, "1.5 KiB"),
        (1024**2 - 1, "1.0 MiB"),
        (1_474_560, "1.4 MiB"),
        (2_476_694_568_960, "2.3 TiB"),
        (1024**8, "1.0 YiB"),
        (1024**9, "1.24e+27 B"),
        (10**40, "1.00e+40 B"),
    ],
)
def test_format_bytes(size: int, text: str) -> None:
    assert format_bytes(size) == text


def test_cli_json(main, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["spaces", "--units", "1..20", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows == space_table(list(range(1, 21)))
    assert rows[-1]["original_q_bytes"] > 2**63  # JSON kept the big int exact


def test_cli_table(main, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["spaces", "--units", "1,9"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3 and len({len(line) for line in lines}) == 1  # aligned
    assert "604,661,760" in lines[2] and "92,160" in lines[2] and "2.3 TiB" in lines[2]


def test_cli_config(main, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("training.learner.config")
    path = tmp_path / "four_actions.toml"
    path.write_text("[task]\nactions_deg = [-10, -5, 5, 10]\n", encoding="utf-8")
    assert main(["spaces", "--units", "9", "--config", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == space_table([9], 60, 6, 4)


def test_cli_bad_units(main, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["spaces", "--units", "0..3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "units" in err


def test_cli_unparsable_units(main, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["spaces", "--units", "three"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_cli_missing_config(main, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("training.learner.config")
    assert main(["spaces", "--config", str(tmp_path / "nope.toml")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize(
    ("units", "message"),
    [("1..10000000000", "at most 10,000 values"), ("5,2000", "at most 1000, got 2000")],
)
def test_cli_absurd_ranges_refused_at_once(
    main, capsys: pytest.CaptureFixture[str], units: str, message: str
) -> None:
    """``1..10000000000`` used to build a ten-billion-element list before anything else."""
    try:
        code = main(["spaces", "--units", units])
    except SystemExit as exc:  # argparse's own usage error
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_largest_tabulated_body_is_exact() -> None:
    row = space_sizes(1000, 60, 6, 2)
    assert row["S_os"] == 60 * 6**1000 and row["S_ps"] == 60 * 6 * 2**999
