"""Statistics against values computed by hand and printed t tables."""

from __future__ import annotations

import math

import pytest

from benchrig.report.stats import ratio, student_t_cdf, student_t_quantile, summarise

# Two-sided 95 % critical values of Student's t (any printed table).
T_975 = {1: 12.7062047362, 2: 4.3026527297, 4: 2.7764451052, 10: 2.2281388520, 30: 2.0422724563}


@pytest.mark.parametrize(("df", "expected"), sorted(T_975.items()))
def test_t_quantile_matches_the_table(df, expected):
    assert student_t_quantile(0.975, df) == pytest.approx(expected, abs=1e-9)


def test_t_quantile_tends_to_the_normal_and_is_symmetric():
    assert student_t_quantile(0.975, 100_000) == pytest.approx(1.959963985, abs=1e-4)
    assert student_t_quantile(0.025, 4) == pytest.approx(-T_975[4], abs=1e-9)
    assert student_t_quantile(0.5, 3) == 0.0
    assert student_t_cdf(T_975[2], 2) == pytest.approx(0.975, abs=1e-12)


def test_summary_of_three_values_by_hand():
    s = summarise([10.0, 12.0, 14.0])
    assert s.n == 3
    assert s.mean == pytest.approx(12.0)
    assert s.sd == pytest.approx(2.0)  # sqrt((4 + 0 + 4) / 2)
    assert s.sem == pytest.approx(2.0 / math.sqrt(3.0))
    half = 4.3026527297 * 2.0 / math.sqrt(3.0)  # 4.968275...
    assert s.half_width == pytest.approx(4.968275, abs=1e-6)
    assert s.ci_low == pytest.approx(12.0 - half, abs=1e-8)
    assert s.ci_high == pytest.approx(12.0 + half, abs=1e-8)


def test_one_value_has_no_spread_and_no_values_no_mean():
    one = summarise([5.0])
    assert (one.n, one.mean, one.sd, one.ci_low, one.half_width) == (1, 5.0, None, None, None)
    none = summarise([])
    assert (none.n, none.mean) == (0, None)
    assert summarise([1.0, math.nan, 3.0]).n == 2


def test_ratio_propagates_relative_uncertainties():
    r = ratio(10.0, 5.0, 1.0, 0.5)
    assert r.value == pytest.approx(2.0)
    assert r.uncertainty == pytest.approx(2.0 * math.sqrt(0.1**2 + 0.1**2))
    assert ratio(10.0, 5.0).uncertainty is None
    assert ratio(10.0, 0.0).value is None
    assert ratio(None, 5.0).value is None
