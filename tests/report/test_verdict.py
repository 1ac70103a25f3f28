"""Tolerances, the marginal band and the words of an expectation."""

from __future__ import annotations

import math

import pytest

from benchrig.report import Tolerance, Verdict


@pytest.fixture
def tol() -> Tolerance:
    return Tolerance(abs_n=2.0, rel=0.10, marginal_band=0.2)


def test_limit_is_the_larger_of_absolute_and_relative(tol):
    assert tol.limit_n(31.4) == pytest.approx(3.14)
    assert tol.limit_n(-31.4) == pytest.approx(3.14)
    assert tol.limit_n(12.0) == 2.0


def test_expectation_in_words(tol):
    assert tol.expectation_text(31.4) == (
        "F_x at the scale within max(2 N, 10 % of 31.4 N) = 3.1 N of the prediction 31.4 N"
    )
    assert tol.rule_text() == "F_x at the scale within max(2 N, 10 %) of the prediction"


@pytest.mark.parametrize(
    ("measured", "verdict"),
    [
        (31.4, Verdict.PASS),
        (31.4 - 2.5, Verdict.PASS),  # 2.5 <= 0.8 x 3.14 = 2.512
        (31.4 - 2.52, Verdict.MARGINAL),
        (31.4 - 3.15, Verdict.FAIL),
        (40.0, Verdict.FAIL),
        (math.nan, Verdict.FAIL),
    ],
)
def test_judge(tol, measured, verdict):
    assert tol.judge(measured, 31.4) is verdict


def test_error_exactly_on_the_limit_is_marginal_not_fail(tol):
    assert tol.judge(22.0, 20.0) is Verdict.MARGINAL  # limit max(2, 2.0) = 2.0 exactly


def test_only_fail_fails():
    assert [v for v in Verdict if v.failed] == [Verdict.FAIL]
