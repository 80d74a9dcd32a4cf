"""The goal distance: CPython 3.11's two-argument ``math.hypot``, as source numba compiles.

Every recorded history measured its goal distance with ``math.hypot`` on CPython
3.11.  That is not the C library's ``hypot``: CPython computes its own correctly
rounded-ish norm (``vector_norm`` in ``Modules/mathmodule.c``), and numba's
``math.hypot`` (the C library's) differs from it by one ulp on about 0.6% of
inputs, enough to flip a bin edge and change a history.  :func:`hypot_port`
transcribes 3.11's algorithm line by line (Veltkamp splitting, three compensated
sums, one Newton correction; 3.12 switched to ``fma`` and gives other last
bits), so the compiled trial loop and the readable path compute the same float.

:data:`hypot` is the function the readable path calls: ``math.hypot`` itself on
CPython 3.11 (``tests/test_kernel.py`` checks it equals the port on 10^7 inputs
and the edge cases), the port elsewhere, so a seed means the same run on any
Python.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable

#: Veltkamp's splitting constant 2**27 + 1.
_T27 = 134217729.0
_DBL_MIN = 2.2250738585072014e-308


def hypot_port(x: float, y: float) -> float:
    """``math.hypot(x, y)`` exactly as CPython 3.11 computes it (plain float arithmetic)."""
    ax, ay = abs(x), abs(y)
    big = 0.0  # math_hypot: the running maximum starts at 0.0 and takes x > max
    if ax > big:
        big = ax
    if ay > big:
        big = ay
    if math.isinf(big):
        return big
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    if big == 0.0:
        return big
    max_e = math.frexp(big)[1]
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    if max_e >= -1023:
        scale = math.ldexp(1.0, -max_e)
        for v in (ax, ay):
            t0 = v * scale
            t = t0 * _T27
            hi = t - (t - t0)
            lo = t0 - hi
            t0 = hi * hi
            old = csum
            csum += t0
            frac1 += (old - csum) + t0
            t0 = 2.0 * hi * lo
            old = csum
            csum += t0
            frac2 += (old - csum) + t0
            frac3 += lo * lo
        h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
        t = h * _T27
        hi = t - (t - h)
        lo = h - hi
        t0 = -hi * hi
        old = csum
        csum += t0
        frac1 += (old - csum) + t0
        t0 = -2.0 * hi * lo
        old = csum
        csum += t0
        frac2 += (old - csum) + t0
        t0 = -lo * lo
        old = csum
        csum += t0
        frac3 += (old - csum) + t0
        t0 = csum - 1.0 + (frac1 + frac2 + frac3)
        return (h + t0 / (2.0 * h)) / scale
    # A subnormal maximum: 3.11 divides by it instead of scaling by a power of two.
    for v in (ax, ay):
        t0 = v / big
        t0 = t0 * t0
        old = csum
        csum += t0
        frac1 += (old - csum) + t0
    return big * math.sqrt(csum - 1.0 + frac1)


hypot: Callable[[float, float], float] = (
    math.hypot if sys.version_info[:2] == (3, 11) else hypot_port
)
