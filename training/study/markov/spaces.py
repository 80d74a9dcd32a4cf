"""State and action space sizes, eqs. (8)–(11) of the paper.

The original whole-body learner observes every joint's angle region and picks
an action for every joint; the proposed learner observes the head angle and
the ``N-1`` actions still travelling down the body, and only picks the head
action.  The counts are exact Python ints: the original spaces overflow int64
well before N = 20, and a dense table of them overflows it sooner.
"""

from __future__ import annotations

from collections.abc import Sequence
from decimal import Decimal

from snake_bullet.errors import ConfigError, expected
from snake_bullet.robot.generator import MAX_UNITS

#: Paper defaults: 6 distance × 10 direction head-position regions, 6 angle regions, ±5°.
PAPER_POSITION_REGIONS = 6 * 10
PAPER_ANGLE_REGIONS = 6
PAPER_ACTIONS = 2
#: Bytes per Q-value of a dense float64 table.
Q_VALUE_BYTES = 8

_UNITS = ("KiB", "MiB", "GiB", "TiB", "PiB", "EiB", "ZiB", "YiB")


def _count(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(expected(name, "an integer >= 1", value))
    return value


def space_sizes(
    units: int, n_position_regions: int, n_angle_regions: int, n_actions: int
) -> dict[str, int]:
    """One row: S_os = Nrp·Nrs^N, S_oa = Nra^N, S_ps = Nrp·Nrs·Nra^(N−1), S_pa = Nra.

    ``*_q_bytes`` is the size of a dense float64 Q-table, states × actions × 8.
    """
    n = _count("units", units)
    if n > MAX_UNITS:
        raise ConfigError(
            expected(
                "units",
                f"at most {MAX_UNITS} (a {MAX_UNITS}-unit S_os has about 780 digits)",
                units,
            )
        )
    nrp = _count("position regions", n_position_regions)
    nrs = _count("angle regions", n_angle_regions)
    nra = _count("actions per joint", n_actions)
    s_os, s_oa = nrp * nrs**n, nra**n
    s_ps, s_pa = nrp * nrs * nra ** (n - 1), nra
    return {
        "units": n,
        "S_os": s_os,
        "S_oa": s_oa,
        "S_ps": s_ps,
        "S_pa": s_pa,
        "original_q_bytes": s_os * s_oa * Q_VALUE_BYTES,
        "proposed_q_bytes": s_ps * s_pa * Q_VALUE_BYTES,
    }


def space_table(
    units: Sequence[int],
    n_position_regions: int = PAPER_POSITION_REGIONS,
    n_angle_regions: int = PAPER_ANGLE_REGIONS,
    n_actions: int = PAPER_ACTIONS,
) -> list[dict[str, int]]:
    """:func:`space_sizes` for each body length in ``units``, in the given order."""
    if not units:
        raise ConfigError(expected("units", "at least one body length", list(units)))
    too_big = [n for n in units if isinstance(n, int) and n > MAX_UNITS]
    if too_big:  # before computing any row
        raise ConfigError(expected("units", f"at most {MAX_UNITS}", max(too_big)))
    return [space_sizes(n, n_position_regions, n_angle_regions, n_actions) for n in units]


def format_bytes(size: int) -> str:
    """Binary-prefixed size (``1.5 MiB``); beyond YiB, scientific bytes (``1.2e+30 B``)."""
    if isinstance(size, bool) or not isinstance(size, int) or size < 0:
        raise ConfigError(expected("byte count", "an integer >= 0", size))
    if size < 1024:
        return f"{size} B"
    value = Decimal(size)
    for unit in _UNITS:
        value /= 1024
        if value < Decimal("1023.95"):  # would not print as 1024.0
            return f"{value:.1f} {unit}"
    return f"{Decimal(size):.2e} B"
