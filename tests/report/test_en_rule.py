"""The E_n rule and its marginal band, the force check as a pure function, and which limit
bounded the torque (all by hand)."""

from __future__ import annotations

import math

import pytest

from benchrig.model import normalised_error
from benchrig.plan import PlanSupply
from benchrig.report import Tolerance, Verdict
from benchrig.report.judge import judge_force
from benchrig.report.supply import torque_bound
from benchrig.report.verdict import NormalisedErrorRule

RULE = NormalisedErrorRule(marginal_band=0.2)


@pytest.mark.parametrize(
    ("en", "verdict"),
    [
        (0.0, Verdict.PASS),
        (0.79, Verdict.PASS),
        (-0.81, Verdict.MARGINAL),  # inside the band below 1: |E_n| > 1 - 0.2
        (1.0, Verdict.MARGINAL),
        (1.01, Verdict.FAIL),
        (-3.0, Verdict.FAIL),
        (math.inf, Verdict.FAIL),
        (math.nan, Verdict.FAIL),
    ],
)
def test_the_en_rule_and_its_marginal_band(en, verdict):
    assert RULE.judge(en) is verdict


def test_judge_force_applies_the_configurations_rule():
    # measured 31 N against 30 ± U_p 1.6 N, U_m 1.2 N: E_n = 1 / 2 = 0.5.
    en = normalised_error(31.0, 1.2, 30.0, 1.6)
    assert en == pytest.approx(0.5)
    assert judge_force(RULE, 31.0, 30.0, en) is Verdict.PASS
    assert judge_force(RULE, 31.0, 30.0, None) is Verdict.FAIL  # no uncertainty, no verdict
    tight = Tolerance(abs_n=0.5, rel=0.0, marginal_band=0.2)
    assert judge_force(tight, 31.0, 30.0, en) is Verdict.FAIL  # the tolerance ignores E_n


def test_the_rule_in_words():
    assert "|E_n| <= 1" in RULE.rule_text()
    text = RULE.expectation_text(30.0, 1.6, 1.2)
    assert "U_p = 1.60 N" in text and "U_m = 1.20 N" in text and "within 2.0 N" in text
    assert "(k = 2)" in text
    assert "(k = 2 and 2.78 (Student t))" in RULE.expectation_text(30.0, 1.6, 1.2, 2.776)


SUPPLY = PlanSupply(voltage_v=24.0, current_limit_a=0.22, phase_resistance_ohm=0.3, quiescent_w=2.4)


def test_the_command_bounds_the_torque_when_the_currents_hold_it():
    bound = torque_bound({"A": -1.0, "D": 1.0}, {"A": -0.985, "D": 1.01}, SUPPLY)
    assert bound.bound_by == "command"
    # The supply's share at stall: (2 x 2.4 W + 3/2 x 0.3 x (0.985² + 1.01²)) / 24 V.
    expected = (4.8 + 0.45 * (0.985**2 + 1.01**2)) / 24.0
    assert bound.supply_current_a == pytest.approx(expected)
    assert "the commanded current (1 A) bound the torque" in bound.text()


def test_the_supply_bounds_the_torque_at_its_limit():
    held = math.sqrt((24.0 * 0.22 - 4.8) / 0.9)  # 0.730 A: the supply exactly at its limit
    bound = torque_bound({"A": 1.0, "D": 1.0}, {"A": held, "D": held}, SUPPLY)
    assert bound.bound_by == "supply"
    assert bound.supply_current_a == pytest.approx(0.22)
    assert "supply 0.22 A of its 0.22 A" in bound.text()


def test_a_shortfall_the_supply_does_not_explain_is_said_so():
    roomy = PlanSupply(
        voltage_v=24.0, current_limit_a=1.0, phase_resistance_ohm=0.3, quiescent_w=2.4
    )
    assert torque_bound({"A": 1.0}, {"A": 0.7}, roomy).bound_by == "unexplained"
    assert torque_bound({"A": 1.0}, {"A": 0.7}, None).bound_by == "unexplained"
    assert torque_bound({"A": 1.0}, {"A": 0.7}, None).supply_current_a is None


def test_the_measured_mean_by_hand_with_student_t():
    """Three repeat means on a 0.1 kg display, two alike and one half a step up (two readings
    each): s² = d²/12, u_A² = s²/3 = d²/36, u_B² = d²/12 (the display step), u² = d²/9, and
    Welch-Satterthwaite gives exactly 2 (u / u_A)^4 = 32 degrees of freedom: k = t_95(32)."""
    from benchrig.plan import PlanUncertainty
    from benchrig.report.uncertainty import measured_uncertainty

    d = 0.1 * 9.80665
    found = measured_uncertainty([27.0, 27.0, 27.0 + d / 2], PlanUncertainty())
    assert found is not None
    assert found.u_n == pytest.approx(d / 3)
    assert found.contributions == pytest.approx(
        {"display step": d / math.sqrt(12), "repeatability": d / 6}
    )
    assert found.dof == 32.0  # an integer exactly, though float arithmetic lands beside it
    t_32 = 2.042 + (1 / 30 - 1 / 32) / (1 / 30 - 1 / 40) * (2.021 - 2.042)  # GUM table G.2
    assert found.k == pytest.approx(t_32)
    # Never below the prediction's k = 2: the display step alone (no scatter) gives k = 2.
    alike = measured_uncertainty([27.0, 27.0, 27.0], PlanUncertainty())
    assert alike is not None and alike.k == 2.0
