"""The study's configs: the exact-angle encoding next to the paper's 10° bins."""

from __future__ import annotations

import pytest

from training.config import CONFIG_DIR, TrainConfig, diff_configs, load_config
from training.encoding import StateEncoder, bin_index
from training.markov import enumerate_histories, markov_check

GRID = range(-25, 26, 5)


def test_exact_angle_differs_from_the_paper_only_in_the_angle_bins() -> None:
    exact = load_config(CONFIG_DIR / "exact_angle.toml")
    assert diff_configs(exact, TrainConfig()) == ["encoding.angle_edges", "encoding.angle_regions"]
    assert load_config(CONFIG_DIR / "paper.toml").encoding.angle_regions == 6


def test_exact_angle_encoder_gives_every_grid_angle_its_own_region() -> None:
    """11 regions inside ±25° plus "else"; mutation: edges at −25..25 every 5° would put
    20° and 25° in one closed top region (10 distinct bins) and fail here."""
    encoder = StateEncoder(load_config(CONFIG_DIR / "exact_angle.toml").encoding, 2)
    edges = encoder.angle_edges
    regions = [bin_index(edges, a) for a in GRID]
    assert regions == list(range(11))
    assert encoder.shape[2] == 12
    else_region = len(edges) - 1
    assert bin_index(edges, 30.0) == bin_index(edges, -30.0) == else_region == 11


@pytest.mark.parametrize(("units", "past"), [(2, 1), (3, 2), (4, 3), (4, 4), (5, 4), (6, 6)])
def test_exact_angle_is_markov_at_p_at_least_n_minus_1(units: int, past: int) -> None:
    """With the config's own edges every (head region, history) comes from one state, and
    markov-check's exact-angle count agrees (0 aliased); at p = N-2 it is aliased."""
    edges = load_config(CONFIG_DIR / "exact_angle.toml").encoding.angle_edges
    for p, markov in ((past, True), (units - 2, False)):
        if p < 0:
            continue
        groups: dict[tuple[int, tuple[int, ...]], set[object]] = {}
        for state, hist in enumerate_histories(units, p):
            groups.setdefault((bin_index(edges, state.angles[0]), hist), set()).add(state)
        aliased = sum(1 for g in groups.values() if len(g) > 1)
        assert (aliased == 0) == markov
        assert markov_check(units, p, angle_bin_deg=5)["aliased_observations"] == aliased
