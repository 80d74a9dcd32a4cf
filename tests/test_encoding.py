"""The paper's head-only state: bins at every edge, history codes, the state index."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from training.learner.config import EncodingConfig
from training.learner.encoding import (
    HistoryCodec,
    StateEncoder,
    angle_region_edges,
    bin_index,
    bin_indices,
    goal_observation,
)

PAPER = EncodingConfig()
AXES = {
    "distance": PAPER.distance_edges,
    "direction": PAPER.direction_edges,
    "angle": PAPER.angle_edges,
}


def test_paper_edges():
    assert PAPER.distance_edges == (0.0, 0.5, 1.0, 1.5, 2.0, 2.5)
    assert PAPER.direction_edges == tuple(float(v) for v in range(-90, 91, 20))
    assert PAPER.angle_edges == (-25.0, -15.0, -5.0, 5.0, 15.0, 25.0)


# -- bin_index -------------------------------------------------------------------------
@pytest.mark.parametrize("axis", sorted(AXES))
def test_bin_index_at_every_edge(axis):
    """``[e_i, e_{i+1})``, the last bin closed, outside → else (the last index)."""
    edges = AXES[axis]
    last = len(edges) - 1  # the "else" region
    for i, edge in enumerate(edges):
        below, above = math.nextafter(edge, -math.inf), math.nextafter(edge, math.inf)
        if i == 0:
            assert bin_index(edges, below) == last
            assert bin_index(edges, edge) == 0
            assert bin_index(edges, above) == 0
        elif i == last:
            assert bin_index(edges, below) == last - 1
            assert bin_index(edges, edge) == last - 1  # closed last bin
            assert bin_index(edges, above) == last
        else:
            assert bin_index(edges, below) == i - 1
            assert bin_index(edges, edge) == i
            assert bin_index(edges, above) == i


@pytest.mark.parametrize("axis", sorted(AXES))
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e300, -1e300])
def test_bin_index_non_finite_and_far_values_are_else(axis, value):
    edges = AXES[axis]
    assert bin_index(edges, value) == len(edges) - 1


@pytest.mark.parametrize("axis", sorted(AXES))
def test_bin_index_midpoints(axis):
    edges = AXES[axis]
    for i, (a, b) in enumerate(itertools.pairwise(edges)):
        assert bin_index(edges, (a + b) / 2) == i


@pytest.mark.parametrize(
    ("angle", "region"),
    [
        *[(-25, 0), (-20, 0), (-15, 1), (-10, 1), (-5, 2), (0, 2), (5, 3), (10, 3)],
        *[(15, 4), (20, 4), (25, 4), (-30, 5), (30, 5)],
    ],
)
def test_commanded_head_angles_on_the_5_degree_grid(angle, region):
    assert bin_index(PAPER.angle_edges, float(angle)) == region
    assert bin_index(PAPER.angle_edges, angle) == region  # ints, as the graph stores them


# -- HistoryCodec ---------------------------------------------------------------------
@pytest.mark.parametrize("past", [0, 1, 2, 3, 8])
def test_history_size_for_two_actions(past):
    codec = HistoryCodec(2, past)
    assert codec.size == 2 ** (past + 1) - 1
    assert codec.offsets[0] == 0
    assert len(codec.offsets) == past + 1


@pytest.mark.parametrize(("actions", "past"), [(2, 0), (2, 1), (2, 4), (3, 3), (4, 2)])
def test_history_codes_are_a_bijection(actions, past):
    """Every history of length 0..p gets its own code in ``range(size)``; decode inverts."""
    codec = HistoryCodec(actions, past)
    assert codec.size == sum(actions**k for k in range(past + 1))
    codes = {}
    for length in range(past + 1):
        for seq in itertools.product(range(actions), repeat=length):
            hl, hv = 0, 0
            for a in seq:
                hl, hv = codec.push(hl, hv, a)
            assert hl == length
            code = codec.code(hl, hv)
            assert 0 <= code < codec.size
            assert codec.decode(code) == seq
            codes[code] = seq
    assert len(codes) == codec.size  # short histories never collide with full ones


@pytest.mark.parametrize(("actions", "past"), [(2, 0), (2, 1), (2, 3), (3, 2)])
def test_history_keeps_the_last_p_actions(actions, past):
    """``decode`` (oldest first) and ``recent`` (newest first, the env's slots and the
    Markov check's digits) read the same pushed actions.  Mutation tried: ``recent``
    returning the digits oldest first fails for every p >= 2."""
    rng = np.random.default_rng(7)
    codec = HistoryCodec(actions, past)
    seq = rng.integers(0, actions, size=40).tolist()
    hl, hv = 0, 0
    for t, a in enumerate(seq, start=1):
        hl, hv = codec.push(hl, hv, a)
        assert hl == min(t, past)
        kept = tuple(seq[max(0, t - past) : t]) if past else ()
        assert codec.decode(codec.code(hl, hv)) == kept  # oldest first
        assert codec.recent(hl, hv) == tuple(reversed(kept))
        assert hv < codec.modulus


def test_history_p0_is_a_single_code():
    codec = HistoryCodec(2, 0)
    assert codec.size == 1
    state = (0, 0)
    for a in (0, 1, 1, 0):
        state = codec.push(*state, a)
        assert state == (0, 0)
        assert codec.code(*state) == 0
    assert codec.decode(0) == ()


# -- StateEncoder ---------------------------------------------------------------------
@pytest.mark.parametrize("past", [0, 2, 8])
def test_state_index_unravel_round_trip(past):
    enc = StateEncoder(EncodingConfig(past=past), 2)
    assert enc.shape == (6, 10, 6, 2 ** (past + 1) - 1)
    assert enc.n_states == math.prod(enc.shape)
    rng = np.random.default_rng(past)
    for _ in range(500):
        distance = float(rng.uniform(-0.5, 3.5))
        direction = float(rng.uniform(-180.0, 180.0))
        angle = float(rng.integers(-7, 8) * 5)
        code = int(rng.integers(0, enc.history.size))
        state = enc.index(distance, direction, angle, code)
        assert 0 <= state < enc.n_states
        assert enc.unravel(state) == (
            bin_index(enc.distance_edges, distance),
            bin_index(enc.direction_edges, direction),
            bin_index(enc.angle_edges, angle),
            code,
        )


def test_state_index_is_dense_and_injective():
    enc = StateEncoder(EncodingConfig(past=1), 2)
    seen = set()
    for parts in itertools.product(*(range(n) for n in enc.shape)):
        d, r, a, h = parts
        # representative values: the lower edge of each bin, or beyond for "else"
        dist = enc.distance_edges[d] if d < len(enc.distance_edges) - 1 else 99.0
        direc = enc.direction_edges[r] if r < len(enc.direction_edges) - 1 else 170.0
        ang = enc.angle_edges[a] if a < len(enc.angle_edges) - 1 else 30.0
        state = enc.index(dist, direc, ang, h)
        assert enc.unravel(state) == parts
        seen.add(state)
    assert seen == set(range(enc.n_states))


# -- goal_observation -----------------------------------------------------------------
def test_paper_start_observation():
    distance, direction = goal_observation(0.0, 0.0, math.pi, (-3.0, 3.0))
    assert distance == pytest.approx(3 * math.sqrt(2), abs=1e-12)
    assert round(distance, 4) == 4.2426
    assert direction == pytest.approx(-45.0, abs=1e-9)


def test_goal_observation_range_is_half_open():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        x, y = rng.uniform(-5, 5, size=2)
        yaw = float(rng.uniform(-20, 20))  # unwrapped headings, as the learner's
        _, direction = goal_observation(float(x), float(y), yaw, (1.0, -2.0))
        assert -180.0 < direction <= 180.0
    # goal exactly behind: +180, never -180, for either sign of the heading
    assert goal_observation(0.0, 0.0, 0.0, (-1.0, 0.0))[1] == 180.0
    assert goal_observation(0.0, 0.0, math.pi, (1.0, 0.0))[1] == 180.0
    assert goal_observation(0.0, 0.0, -math.pi, (1.0, 0.0))[1] == 180.0


@pytest.mark.parametrize(
    ("yaw_deg", "goal", "expected"),
    [
        *[(0, (1.0, 0.0), 0.0), (0, (0.0, 1.0), 90.0), (0, (0.0, -1.0), -90.0)],
        *[(90, (1.0, 0.0), -90.0), (720 + 90, (0.0, 1.0), 0.0), (-90, (0.0, 1.0), 180.0)],
    ],
)
def test_goal_direction_is_relative_to_the_heading(yaw_deg, goal, expected):
    distance, direction = goal_observation(0.0, 0.0, math.radians(yaw_deg), goal)
    assert distance == pytest.approx(1.0)
    assert direction == pytest.approx(expected, abs=1e-9)


# -- the vectorised form and the angle regions of the Markov check ----------------------
@pytest.mark.parametrize("axis", ["distance", "direction", "angle"])
def test_bin_indices_is_bin_index_elementwise(axis):
    """Mutation tried: dropping the closed-last-bin clamp in ``bin_indices`` sends the top
    edge to "else" and fails at that value."""
    edges = getattr(EncodingConfig(), f"{axis}_edges")
    values = sorted({*edges, *(e + d for e in edges for d in (-1e-9, 1e-9, 0.3, -0.3))})
    values += [float("nan"), float("inf"), -float("inf"), edges[0] - 5, edges[-1] + 5]
    expected = [bin_index(edges, v) for v in values]
    assert bin_indices(edges, np.array(values)).tolist() == expected


def test_angle_regions_of_the_paper_are_the_encoder_edges():
    assert angle_region_edges(10, 25, 5) == EncodingConfig().angle_edges


@pytest.mark.parametrize("width", [0.5, 1, 5, 6, 7.5, 10, 12.5, 15, 20, 33, 50, 100])
def test_angle_regions_cover_the_grid(width):
    """Every grid angle lands in a region (never "else"); a width at or below the step
    gives each its own region, wider ones are ``width`` apart from ``-limit``."""
    edges = angle_region_edges(width, 25, 5)
    regions = [bin_index(edges, a) for a in range(-25, 26, 5)]
    assert max(regions) < len(edges) - 1  # inside
    if width <= 5:
        assert regions == list(range(11))
    else:
        assert regions == [min(int((a + 25) // width), len(edges) - 2) for a in range(-25, 26, 5)]
