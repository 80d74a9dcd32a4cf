"""Boltzmann action selection, eq. (12), numerically stable."""

from __future__ import annotations

import math
from collections.abc import Sequence


def boltzmann_probabilities(q: Sequence[float], temperature: float) -> list[float]:
    """``exp(Q/T) / sum exp(Q/T)``, computed after subtracting ``max Q`` (no overflow)."""
    top = max(q)
    weights = [math.exp((v - top) / temperature) for v in q]
    total = sum(weights)
    return [w / total for w in weights]


def boltzmann_choice(q: Sequence[float], temperature: float, u: float) -> int:
    """Sample an action index with one uniform ``u`` in [0, 1) (inverse CDF)."""
    top = max(q)
    weights = [math.exp((v - top) / temperature) for v in q]
    threshold = u * sum(weights)
    acc = 0.0
    for action, w in enumerate(weights):
        acc += w
        if threshold < acc:
            return action
    return len(weights) - 1
