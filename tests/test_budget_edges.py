"""The budget rule at its edges (training/study/sweep/budget.py): every refusal's exact line, every
bound accepted where it is stated, the plateau criterion at the trial where it first holds,
and PlateauWatch's running count across its growth.  Written for the survivors of
``benchmarks/mutants.sh`` on the module (docs/reliability.md#mutation-testing): each test
names the mutations it kills.
"""

from __future__ import annotations

import pytest

from snake_bullet.errors import ConfigError
from training.learner.task import SUCCESS, TIMEOUT
from training.study.sweep.budget import WINDOW, BudgetRule, settle_columns

S, F = SUCCESS, TIMEOUT
MIN = 5 * WINDOW  # the least min_trials the rule accepts (5,000)


@pytest.mark.parametrize(
    ("fields", "line"),
    [
        ({"kind": "bogus"}, "budget rule: expected one of ('fixed', 'plateau'), got 'bogus'"),
        ({"min_trials": MIN - 1}, "budget min_trials: expected an integer >= 5000, got 4999"),
        ({"min_trials": 5000.0}, "budget min_trials: expected an integer >= 5000, got 5000.0"),
        ({"check_every": 0}, "budget check_every: expected an integer >= 1, got 0"),
        ({"check_every": True}, "budget check_every: expected an integer >= 1, got True"),
        ({"settle": "a"}, "budget settle: expected a number, got 'a'"),
        ({"settle": 100.5}, "budget settle: expected in [1, 100], got 100.5"),
        ({"settle": 0.5}, "budget settle: expected in [1, 100], got 0.5"),
        ({"tolerance": 1.5}, "budget tolerance: expected in [0, 1], got 1.5"),
        ({"floor": 1.5}, "budget floor: expected in [0, 1], got 1.5"),
        ({"floor": -0.1}, "budget floor: expected in [0, 1], got -0.1"),
    ],
)
def test_each_refusal_is_its_exact_line(fields, line):
    """Mutations killed: every message argument replaced by None or re-cased, each field's
    name in the checks, the bounds 5 x WINDOW, 1, 100 and 1 moved up by one, and
    ``isinstance(value, bool) or ...`` as ``and`` (a bool or a float taken as an integer)."""
    with pytest.raises(ConfigError) as info:
        BudgetRule(**fields)
    assert str(info.value) == line


@pytest.mark.parametrize(
    "fields",
    [
        {"min_trials": MIN},
        {"check_every": 1},
        {"settle": 1.0, "tolerance": 0.0, "floor": 0.0},
        {"settle": 100.0, "tolerance": 1.0, "floor": 1.0},
    ],
)
def test_each_bound_is_accepted_where_it_is_stated(fields):
    """Mutations killed: ``value < low`` as ``<=`` and ``lo <= number <= hi`` with either
    ``<=`` strict."""
    rule = BudgetRule("plateau", **{"min_trials": MIN, **fields})
    assert {k: getattr(rule, k) for k in fields} == fields


def test_the_descriptions_are_exact():
    """Mutations killed: ``kind == "fixed"`` negated or re-spelled, the texts re-cased, and
    ``100 * tolerance`` as ``100 / tolerance`` or ``101 * tolerance``."""
    assert BudgetRule().describe() == "fixed (every cell runs its trial count)"
    assert BudgetRule("plateau").describe() == (
        "plateau (at least 20,000 trials; stop 1.5 x the trial at which 90% success over "
        "1,000 trials was reached, or when the last quarter's success is >= 50% and within "
        "2 points of the quarter before; else the cell's trial count caps it)"
    )


def _flat_history() -> list[int]:
    """5,000 trials whose last two quarters both succeed 60% of the time (flat), while the
    last two fifths (1,000 each) succeed 50% and 70%, and the quarters before them 30%
    together: so only quarters, the last against the one before, call it flat.  No
    1,000-trial window reaches 90%."""
    return [F] * 2500 + [S, S, S, F, F] * 250 + [S] * 250 + [S, F] * 500


def test_the_flat_criterion_compares_the_last_two_quarters_at_its_bounds():
    """``floor`` 0.6 equals the last quarter's rate and ``tolerance`` 0 the difference:
    flat at trial 5,000.  Mutations killed: ``t // 4`` as ``t // 5``, ``2 * q`` as ``3 * q``,
    ``last >= floor`` as ``>`` and ``<= tolerance`` as ``<``."""
    history = _flat_history()
    assert len(history) == MIN
    watch = BudgetRule("plateau", MIN, floor=0.6, tolerance=0.0).watch()
    assert watch.reason == ""  # mutation killed: ``reason = None`` / ``"XXXX"``
    assert watch.settled(history)
    assert (watch.reason, watch.t90) == ("flat", None)
    stricter = BudgetRule("plateau", MIN, floor=0.61, tolerance=0.0).watch()
    assert not stricter.settled(history) and stricter.reason == ""


def test_settled_at_90_holds_at_exactly_settle_times_t90():
    """All successes: 90% over the window first at trial 1,000; with ``settle`` 5 the cell
    has settled "at 90%" at trial 5,000 exactly (the flat test would say "flat").
    Mutations killed: ``t >= settle * t90`` as ``>``, ``_seen = 1`` (t90 1,001) and
    ``np.arange(max(seen + 1, WINDOW), ...)`` as ``np.arange(end + 1)`` (t90 900)."""
    watch = BudgetRule("plateau", MIN, settle=5.0).watch()
    assert watch.settled([S] * MIN)
    assert (watch.reason, watch.t90) == ("90%", 1000)


def test_t90_is_found_at_its_trial_when_trials_arrive_one_at_a_time():
    """500 failures, then successes: 900 in the last 1,000 trials first at trial 1,400.
    Mutations killed: ``end >= WINDOW`` as ``>``, the checked range starting at
    ``seen + 2`` or ending at ``end - 1``."""
    history = [F] * 500 + [S] * 1000
    watch = BudgetRule("plateau", MIN).watch()
    t90 = []
    for t in range(1, len(history) + 1):
        assert not watch.settled(history[:t])  # below min_trials
        t90.append(watch.t90)
    assert t90.index(1400) == 1399 and t90[1398] is None
    edge = BudgetRule("plateau", MIN).watch()
    for t in range(999, 1002):
        edge.settled([S] * t)
    assert edge.t90 == 1000


@pytest.mark.parametrize("failures", [65535, 65536, 140_000])
def test_the_running_count_grows_past_its_first_size(failures):
    """The count starts at 65,536 entries: histories ending at, on and far past that size in
    one call, then 1,000 successes.  Mutations killed: the growth test ``end + 1 > size`` as
    ``end - 1 > size`` (65,536), the grown size ``end + 1`` as ``end - 1`` (140,000), the
    checked range ending at ``end + 2`` (65,535: an index past the end)."""
    watch = BudgetRule("plateau", MIN).watch()
    history = [F] * failures
    assert not watch.settled(history)
    assert watch.t90 is None and watch.reason == ""
    history += [S] * 1000
    assert not watch.settled(history)  # the last quarter is below the floor
    assert watch.t90 == failures + 900


def test_a_fixed_rule_never_settles_its_own_watch():
    """Mutation killed: ``rule.kind == "fixed"`` re-spelled in ``settled``."""
    watch = BudgetRule("fixed", MIN).watch()
    assert not watch.settled([S] * (2 * MIN))
    assert watch.reason == ""


def test_settle_columns_judge_from_five_windows_with_the_rules_own_criterion():
    """Mutations killed: ``len(outcome) >= 5 * WINDOW`` as ``>`` or ``6 * WINDOW``, the
    plateau rule's own judge replaced by the default one (``kind == "plateau"`` re-spelled
    or ``and False``), and a history too short to judge counted as settled."""
    history = _flat_history()
    assert settle_columns(BudgetRule(), history) == {
        "budget": "fixed",
        "trials_run": MIN,
        "settled": "flat",
        "capped": 0,
    }
    strict = BudgetRule("plateau", MIN, floor=0.7)
    assert settle_columns(strict, history) == {
        "budget": "plateau",
        "trials_run": MIN,
        "settled": "",
        "capped": 1,
    }
    assert settle_columns(BudgetRule(), [S] * (MIN - 1)) == {
        "budget": "fixed",
        "trials_run": MIN - 1,
        "settled": "",
        "capped": 1,
    }


def test_the_first_trial_counts():
    """900 successes, then failures: exactly 90% of the first 1,000 trials, so t90 is
    1,000.  Mutation killed: ``_seen = 0`` as ``1`` (the first trial dropped, 899)."""
    watch = BudgetRule("plateau", MIN).watch()
    assert not watch.settled([S] * 900 + [F] * 100)
    assert watch.t90 == 1000
    solo = BudgetRule("plateau", MIN).watch()
    assert not solo.settled([S] * 900 + [F] * 99)
    assert solo.t90 is None
