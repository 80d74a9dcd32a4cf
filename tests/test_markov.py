"""Exact aliasing check (training.study.markov.check) and ``snake-bullet markov-check``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from snake_bullet.errors import ConfigError
from snake_bullet.propagation import propagate
from training import cli
from training.study.markov.check import (
    MAX_ENUMERATED_PAIRS,
    _count_numpy,
    _count_python,
    _starts,
    angle_bin,
    enumerate_histories,
    estimated_pairs,
    markov_check,
    markov_details,
)
from training.study.markov.packed_keys import pack

GRID = list(range(-25, 26, 5))


@pytest.fixture
def main(monkeypatch: pytest.MonkeyPatch):
    """The real ``main`` with only these subcommands, so others' modules cannot break it."""
    monkeypatch.setattr(cli, "COMMANDS", ("markov_check",))
    return cli.main


def test_subcommand_registered() -> None:
    assert "markov_check" in cli.COMMANDS


def test_angle_bin_edges() -> None:
    assert [angle_bin(a, 10) for a in GRID] == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4]
    # 5° (the action step) means the exact head angle: every grid angle is its own region.
    assert len({angle_bin(a, 5) for a in GRID}) == len(GRID)
    assert len({angle_bin(a, 1) for a in GRID}) == len(GRID)
    # A width that does not divide 2*limit: the last region ends at the limit.
    assert [angle_bin(a, 15) for a in (-25, -11, -10, 4, 5, 19, 20, 25)] == [0, 0, 1, 1, 2, 2, 3, 3]
    assert angle_bin(25, 100) == 0


@pytest.mark.parametrize("bad", [0, -5, True, "10"])
def test_angle_bin_rejects_width(bad: object) -> None:
    with pytest.raises(ConfigError, match="angle bin"):
        angle_bin(0, bad)  # type: ignore[arg-type]


def test_angle_bin_rejects_out_of_range() -> None:
    with pytest.raises(ConfigError, match="joint angle"):
        angle_bin(30, 10)


@pytest.mark.parametrize(
    ("units", "past"), [(0, 1), (-1, 1), (2, -1), (1.5, 1), (2, True), ("3", 1)]
)
def test_markov_check_rejects(units: object, past: object) -> None:
    with pytest.raises(ConfigError):
        markov_check(units, past)  # type: ignore[arg-type]


def test_markov_check_rejects_initial() -> None:
    with pytest.raises(ConfigError, match="initial"):
        markov_check(2, 1, initial="curled")


def test_result_has_exactly_the_documented_keys() -> None:
    assert markov_check(3, 2, angle_bin_deg=5) == {
        "units": 3,
        "past": 2,
        "angle_bin_deg": 5,
        "observations": 41,
        "aliased_observations": 0,
        "max_shapes_per_observation": 1,
    }


def test_enumerate_histories_is_closed_and_consistent() -> None:
    pairs = enumerate_histories(3, 2)
    assert len(pairs) == len(set(pairs))
    reached = set(pairs)
    for state, hist in pairs:
        assert all(-25 <= a <= 25 for a in state.angles)
        for index, delta in enumerate((-5, 5)):
            after = propagate(state, delta)
            if all(-25 <= a <= 25 for a in after.angles):
                assert (after, (index, *hist)[:2]) in reached
    # The start (empty history) and every short history from it are there.
    assert sum(1 for _, h in pairs if len(h) == 0) == 1
    assert sum(1 for _, h in pairs if len(h) == 1) == 2


def test_enumerate_histories_counts_match_check() -> None:
    pairs = enumerate_histories(4, 2)
    assert markov_details(4, 2)["state_history_pairs"] == len(pairs)


@pytest.mark.parametrize(
    ("initial", "units", "past", "bin_deg"),
    [
        ("straight", 1, 0, 5),
        ("straight", 3, 1, 10),
        ("straight", 5, 4, 5),
        ("straight", 6, 8, 15),
        ("random", 2, 3, 5),
        ("random", 3, 1, 10),
        ("random", 6, 5, 1),
        # Keys of these need two int64 words (11^13 * 5^6 * 2^6 > 2^62): the bytes path.
        ("straight", 13, 6, 10),
        ("random", 12, 2, 5),
    ],
)
def test_vectorised_engine_matches_reference(
    initial: str, units: int, past: int, bin_deg: int
) -> None:
    starts = _starts(units, initial, np.random.default_rng(7), 12, 25)
    fast = _count_numpy(starts, past, bin_deg)
    slow = _count_python(starts, past, bin_deg)
    assert fast is not None
    assert np.array_equal(fast[0], slow[0])
    assert np.array_equal(fast[1], slow[1])
    assert fast[2] == slow[2]


#: The paper's claim is tested for N = 2..9 and every P in 0..N+1.
CLAIM = [(n, p) for n in range(2, 10) for p in range(n + 2)]


@pytest.mark.parametrize(("units", "past"), CLAIM)
def test_paper_prediction_exact_head_angle(units: int, past: int) -> None:
    """Markov iff P >= N-1 when the head angle is observed exactly, straight start.

    1° regions are the exact angle, and so are the paper's 5° regions (no wider than
    the action step): the two give the same counts, not just the same verdict.
    Mutation tried: 5° regions binned with histogram edges (20° and 25° in one closed
    top region, see the next test) fails all 60 cases.
    """
    result = markov_check(units, past, angle_bin_deg=1)
    assert (result["aliased_observations"] == 0) == (past >= units - 1)
    five = markov_check(units, past, angle_bin_deg=5)
    assert {**five, "angle_bin_deg": 1} == result


def test_histogram_5deg_edges_would_alias_the_top_region() -> None:
    """Why 5° must mean exact: histogram-style 5° edges put 20° and 25° in one closed top
    region, and for P >= N-1 every aliased observation is exactly such a pair."""
    from training.learner.encoding import bin_index

    edges = tuple(range(-25, 26, 5))
    units, past = 4, 3
    groups: dict[tuple[int, tuple[int, ...]], set[int]] = {}
    for state, hist in enumerate_histories(units, past):
        groups.setdefault((bin_index(edges, state.angles[0]), hist), set()).add(state.angles[0])
    aliased = [heads for heads in groups.values() if len(heads) > 1]
    assert aliased and all(heads == {20, 25} for heads in aliased)


def test_large_n_runs_on_the_vectorised_engine(monkeypatch) -> None:
    """N = 12 is counted by the numpy engine alone (the per-pair Python reference would
    take minutes), and the prediction holds there too: at P = N-1 every observation
    has one state, so there are as many observations as (state, history) pairs; at
    P = N-2 there are fewer. Mutation tried: ``_count_numpy`` returning None above
    N = 10 (the Python fallback) fails on the patched fallback."""
    import training.study.markov.check as markov

    def no_fallback(*args: object) -> None:
        raise AssertionError("fell back to the per-pair Python engine")

    monkeypatch.setattr(markov, "_count_python", no_fallback)
    markov_ok = markov_details(12, 11, angle_bin_deg=1)
    assert markov_ok["aliased_observations"] == 0
    assert markov_ok["observations"] == markov_ok["state_history_pairs"]
    aliased = markov_details(12, 10, angle_bin_deg=1)
    assert aliased["aliased_observations"] > 0
    assert aliased["observations"] < aliased["state_history_pairs"]


@pytest.mark.parametrize("units", [11, 13, 15])
def test_paper_prediction_holds_up_to_fifteen_units(units: int) -> None:
    """The threshold is exact at the long bodies too: aliased at P = N-2, Markov at N-1."""
    assert markov_check(units, units - 2, angle_bin_deg=5)["aliased_observations"] > 0
    assert markov_check(units, units - 1, angle_bin_deg=5)["aliased_observations"] == 0


def test_random_start_breaks_markov_even_with_long_history() -> None:
    result = markov_check(3, 4, angle_bin_deg=1, initial="random")
    assert result["aliased_observations"] == result["observations"]
    assert result["max_shapes_per_observation"] > 1


def test_random_sampling_is_seeded() -> None:
    a = markov_check(6, 5, initial="random", rng=np.random.default_rng(3))
    b = markov_check(6, 5, initial="random", rng=np.random.default_rng(3))
    assert a == b


def test_random_sampling_follows_its_rng() -> None:
    """The random starts are drawn from the given generator: the same seed gives the same
    starts and counts, two seeds give different ones (N = 6 has 11^6 grid shapes, so 50
    draws of two seeds coincide with probability ~0).

    Mutation: ``_starts`` drawing from ``np.random.default_rng(0)`` instead of ``rng``
    (training/study/markov/check.py) fails this.
    """

    def details(seed: int) -> dict[str, int | float]:
        return markov_details(6, 5, initial="random", rng=np.random.default_rng(seed), samples=50)

    assert details(3) == details(3)
    assert details(3) != details(4)
    assert details(3)["state_history_pairs"] != details(4)["state_history_pairs"]

    def starts(seed: int) -> list[tuple[int, ...]]:
        return _starts(6, "random", np.random.default_rng(seed), 50, 25)

    assert starts(3) == starts(3)
    assert starts(3) != starts(4)


def test_cli_json(main, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["markov-check", "--units", "3", "--past", "2", "--angle-bin", "5", "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out) == markov_check(3, 2, angle_bin_deg=5)
    assert out.count("\n") == 1


@pytest.mark.parametrize(("past", "verdict"), [(3, "Markov (no aliasing)"), (1, "NOT Markov")])
def test_cli_human(main, capsys: pytest.CaptureFixture[str], past: int, verdict: str) -> None:
    """The whole line, not substrings ("0 aliased" is in "10 aliased", "Markov" in "NOT
    Markov"). Mutation tried: the verdict's condition ``aliased == 0`` as ``aliased < 25``
    fails the P = 1 case (20 aliased observations)."""
    assert main(["markov-check", "--units", "4", "--past", str(past), "--angle-bin", "1"]) == 0
    r = markov_check(4, past, angle_bin_deg=1)
    assert capsys.readouterr().out == (
        f"N=4 P={past} angle bin 1° (straight start): {r['observations']} observations, "
        f"{r['aliased_observations']} aliased, at most {r['max_shapes_per_observation']} "
        f"states per observation — {verdict}\n"
    )


def test_cli_random_seed(main, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["markov-check", "--units", "5", "--past", "4", "--initial", "random", "--json"]
    assert main([*argv, "--seed", "11"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got == markov_check(5, 4, initial="random", rng=np.random.default_rng(11))


@pytest.mark.parametrize(
    "argv",
    [
        ["--units", "0", "--past", "1"],
        ["--units", "3", "--past", "-1"],
        ["--units", "3", "--past", "1", "--angle-bin", "0"],
        ["--units", "3", "--past", "1", "--initial", "curled"],
    ],
)
def test_cli_bad_input(main, capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["markov-check", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_pack_is_exact_across_words() -> None:
    """Rows equal iff their digits are equal, also when the key spans several words;
    mutation: dropping the word split (one int64) makes the last two rows collide."""
    big = 1 << 40
    cols = [
        (np.array([1, 1, 2, 1, 1]), big),
        (np.array([3, 3, 3, 4, 3 + (1 << 22)]), big),
        (np.array([0, 0, 0, 0, 0]), 2),
    ]
    key = pack(cols)
    assert key.dtype.kind == "V"
    assert [bool(key[0] == key[i]) for i in range(5)] == [True, True, False, False, False]
    assert pack([(np.array([5, 7]), 11)]).dtype == np.int64


@pytest.mark.parametrize(
    ("units", "past", "initial"),
    [
        *[(2, 0, "straight"), (3, 5, "straight"), (6, 2, "straight"), (9, 8, "straight")],
        *[(10, 11, "straight"), (13, 4, "straight"), (2, 4, "random"), (3, 1, "random")],
        *[(5, 4, "random"), (8, 3, "random"), (9, 9, "random")],
    ],
)
def test_size_estimate_equals_the_enumerated_count(units: int, past: int, initial: str) -> None:
    """The transfer-matrix count equals the enumerated pairs exactly.  Mutations: keeping
    every joint's limit at every lag (not only joints the change has reached) is low for
    random starts; counting windows once per lag-mask instead of per offset pattern
    is low at N = 3, 4."""
    starts = _starts(units, initial, np.random.default_rng(0), 64, 25)
    pairs = markov_details(units, past, initial=initial, samples=64)["state_history_pairs"]
    assert estimated_pairs(units, past, starts) == pairs


@pytest.mark.parametrize(
    ("units", "past", "initial"), [(40, 39, "straight"), (5, 60, "straight"), (24, 30, "random")]
)
def test_beyond_enumeration_refuses_at_once(units: int, past: int, initial: str) -> None:
    """Each of these used to run without end (N = 40, P = 39 from the issue)."""
    with pytest.raises(ConfigError, match=r"would enumerate about .* pairs"):
        markov_check(units, past, initial=initial)
    if initial == "straight":
        with pytest.raises(ConfigError, match="would enumerate"):
            enumerate_histories(units, past)


def test_the_limit_sits_between_enumerable_and_not() -> None:
    """N = 15, P = 16 (the tables' corner) fits; P = 24 at N = 15 does not."""
    assert (
        estimated_pairs(15, 16, [(0,) * 15])
        < MAX_ENUMERATED_PAIRS
        < estimated_pairs(15, 24, [(0,) * 15])
    )


def test_too_many_samples_refused_before_drawing(main, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["markov-check", "--units", "5", "--past", "4", "--initial", "random"]
    assert main([*argv, "--samples", str(10**12)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "samples" in err


def test_cli_refusal_is_one_line(main, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["markov-check", "--units", "40", "--past", "39"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "would enumerate about 1.6e+12" in err
