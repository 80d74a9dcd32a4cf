"""The joint reference within one control step.

A prescribed smooth reference, updated every substep, so the joint speed is set
by ``move_duration`` rather than by the servo gains.  It is a modelling choice,
not a condition for convergence: at our servo settings a target commanded once
per step converges in dt as well, but is a different, faster gait
(docs/physics.md#table-t-the-joint-reference-and-dt-convergence).  The profile
is a cosine ease from the old to the new target over ``move_duration``, then a
hold until the step ends, so the body comes to rest and each step is a
rigid-motion primitive.
"""

from __future__ import annotations

import math


def cosine_profile(substeps: int, dt: float, move_duration: float) -> list[tuple[float, float]]:
    """``(s, ds/dt)`` at the end of each substep: progress 0→1 and its rate (1/s)."""
    profile = []
    for k in range(1, substeps + 1):
        t = k * dt
        if t >= move_duration:
            profile.append((1.0, 0.0))
        else:
            phase = math.pi * t / move_duration
            profile.append(
                ((1 - math.cos(phase)) / 2, math.pi / (2 * move_duration) * math.sin(phase))
            )
    return profile
