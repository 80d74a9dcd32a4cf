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


def select_action(q: Sequence[float], temperature: float, u: float) -> int:
    """The learner's draw, eq. (12) by inverse CDF on one uniform ``u``, float for float.

    This is the rule every recorded history used, and the compiled trial loop
    (:mod:`training.learner.kernel`) computes the same floats.  With two actions it is the
    logistic form ``p0 = 1 / (1 + exp((q1 - q0) / T))``, one ``exp`` (0 past
    ``z = 700``, where ``exp`` would overflow).  With more it is
    :func:`boltzmann_choice` with the weights summed left to right, as CPython
    3.11's ``sum`` did (3.12 compensates; an explicit loop does not change).
    """
    if len(q) == 2:
        z = (q[1] - q[0]) / temperature
        p0 = 1.0 / (1.0 + math.exp(z)) if z < 700.0 else 0.0
        return 0 if u < p0 else 1
    top = max(q)
    weights = [math.exp((v - top) / temperature) for v in q]
    total = 0.0
    for w in weights:
        total += w
    threshold, acc = u * total, 0.0
    for action, w in enumerate(weights):
        acc += w
        if threshold < acc:
            return action
    return len(weights) - 1
