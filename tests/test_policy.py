"""Boltzmann selection, eq. (12): values, stability, and the inverse-CDF sampler.

The trainer's inlined two-action fast path is checked against
:func:`boltzmann_choice` through the replay test in ``test_trainer.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from training.learner.policy import boltzmann_choice, boltzmann_probabilities


def test_probabilities_by_hand_t1():
    # exp(1) / (exp(1) + exp(0)) = e / (e + 1)
    p = boltzmann_probabilities([1.0, 0.0], 1.0)
    assert p[0] == pytest.approx(math.e / (math.e + 1.0), rel=1e-15)
    assert p[1] == pytest.approx(1.0 / (math.e + 1.0), rel=1e-15)
    # three actions: Q = (0, 1, 2) -> (1, e, e²) / (1 + e + e²)
    z = 1 + math.e + math.e**2
    assert boltzmann_probabilities([0.0, 1.0, 2.0], 1.0) == pytest.approx(
        [1 / z, math.e / z, math.e**2 / z], rel=1e-15
    )


def test_probabilities_by_hand_t_half():
    # T = 0.5 doubles the gaps: Q = (1, 0) -> e² / (e² + 1)
    p = boltzmann_probabilities([1.0, 0.0], 0.5)
    assert p == pytest.approx([math.e**2 / (math.e**2 + 1), 1 / (math.e**2 + 1)], rel=1e-15)
    z = 1 + math.e**2 + math.e**4
    assert boltzmann_probabilities([0.0, 1.0, 2.0], 0.5) == pytest.approx(
        [1 / z, math.e**2 / z, math.e**4 / z], rel=1e-15
    )


def test_equal_values_are_uniform():
    for n in (2, 3, 5):
        assert boltzmann_probabilities([7.0] * n, 1.0) == [1.0 / n] * n


@pytest.mark.parametrize("q", [[1e6, 1e6 + 1], [-1e6, -1e6 - 1], [1e300, 0.0], [0.0, -1e300]])
@pytest.mark.parametrize("temperature", [1.0, 0.5, 1e-3])
def test_huge_values_do_not_overflow(q, temperature):
    p = boltzmann_probabilities(q, temperature)
    assert all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in p)
    assert sum(p) == pytest.approx(1.0, abs=1e-15)
    if q == [1e6, 1e6 + 1] and temperature == 1.0:
        assert p == pytest.approx([1 / (1 + math.e), math.e / (1 + math.e)], rel=1e-12)
    for u in (0.0, 0.5, math.nextafter(1.0, 0.0)):
        assert boltzmann_choice(q, temperature, u) in range(len(q))


def test_probabilities_shift_invariant():
    rng = np.random.default_rng(1)
    for _ in range(100):
        q = rng.normal(scale=20, size=3).tolist()
        shift = float(rng.normal(scale=1e4))
        assert boltzmann_probabilities([v + shift for v in q], 2.0) == pytest.approx(
            boltzmann_probabilities(q, 2.0), rel=1e-9, abs=1e-12
        )


@pytest.mark.parametrize(("q", "temperature"), [([1.0, 0.0], 1.0), ([0.3, 2.0], 0.5)])
def test_choice_inverse_cdf_at_the_boundary(q, temperature):
    p0 = boltzmann_probabilities(q, temperature)[0]
    assert boltzmann_choice(q, temperature, 0.0) == 0
    assert boltzmann_choice(q, temperature, p0 * (1 - 1e-12)) == 0
    assert boltzmann_choice(q, temperature, p0 * (1 + 1e-12)) == 1
    assert boltzmann_choice(q, temperature, math.nextafter(1.0, 0.0)) == 1


def test_choice_inverse_cdf_three_actions():
    q, t = [0.0, 1.0, 2.0], 1.0
    cdf = np.cumsum(boltzmann_probabilities(q, t))
    for k, edge in enumerate(cdf[:-1]):
        assert boltzmann_choice(q, t, float(edge) * (1 - 1e-12)) == k
        assert boltzmann_choice(q, t, float(edge) * (1 + 1e-12)) == k + 1


@pytest.mark.parametrize("n", [2, 3, 4])
def test_choice_frequencies_match_probabilities(n):
    """Over a fine grid of u the inverse CDF selects each action with its probability."""
    q = np.linspace(-1.0, 1.5, n).tolist()
    p = boltzmann_probabilities(q, 0.7)
    grid = (np.arange(100_000) + 0.5) / 100_000
    counts = np.bincount([boltzmann_choice(q, 0.7, float(u)) for u in grid], minlength=n)
    assert counts / len(grid) == pytest.approx(p, abs=2e-5)


def test_choice_follows_a_dominant_action():
    # p0 = e^-100 / (1 + e^-100) ≈ 3.7e-44: only a smaller u picks action 0
    assert boltzmann_choice([0.0, 100.0], 1.0, 0.999999) == 1
    assert boltzmann_choice([0.0, 100.0], 1.0, 1e-40) == 1
    assert boltzmann_choice([0.0, 100.0], 1.0, 1e-45) == 0
