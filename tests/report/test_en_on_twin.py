"""The normalised error on the twin, with pull_force's conventions on its baseline (the most
sensitive planned pose, the largest relative U_p).

What each twin should give is derived before it runs, from the model and the rig's stated
budget: the force an as-built leg would really give at the planned joint angles and currents
against the nominal model's, over √(U_p² + U_m²) with U_p the planner's propagated uncertainty
and U_m the scale's display step alone. A twin inside the stated uncertainties (every error at
one standard uncertainty) must pass; one ten standard uncertainties off on a link, or with a
30 % weak motor, must fail. The twin inside its uncertainties also has a supply too weak for the
commanded current (three twins instead of four, for the suite's time): the supply bounds the
torque, and the prediction from the reported currents still agrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from benchrig.model import LinkLengths, foot_force_at_joints
from benchrig.model.uncertainty import student_t95
from benchrig.plan import (
    Plan,
    PlannedPose,
    PoseStep,
    RampCurrentStep,
    planned_state,
    predict_planned,
)
from benchrig.protocol import load_protocol, load_rig
from benchrig.protocol.planner import make_plan
from benchrig.report import build_report, to_json_dict

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "protocols"
PROTOCOL = "pull_en.yaml"
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class Planned:
    """The planned baseline pull and what the model says of it before anything runs."""

    plan: Plan
    pose: PlannedPose
    ramp: RampCurrentStep
    value_n: float
    U_p: float

    @property
    def lengths(self) -> LinkLengths:
        return self.plan.configurations[0].lengths

    @property
    def U_m(self) -> float:  # noqa: N802
        """The display step's share of the measured mean's expanded uncertainty (k = 2)."""
        return 2.0 * self.plan.uncertainty.scale_display_step_n / math.sqrt(12.0)

    def scale_n(self, lengths: LinkLengths, offset_a_rad: float = 0.0) -> float:
        """The scale reading of a leg built with ``lengths`` whose link A sits ``offset_a_rad``
        further than its motor says, at the planned joint angles and torques less friction."""
        tau = {}
        for motor, t in self.ramp.params.torque_nm.items():
            f = self.plan.uncertainty.friction_nm[motor]
            tau[motor] = math.copysign(max(abs(t) - f, 0.0), t)
        force = foot_force_at_joints(
            lengths,
            self.pose.q_rad["A"] + offset_a_rad,
            self.pose.q_rad["D"],
            tau["A"],
            tau["D"],
            self.pose.branch,
        )
        return max(self.plan.scale_sign * float(force.fx_n[0]), 0.0)

    def expected_en(self, measured_n: float) -> float:
        return (measured_n - self.value_n) / math.hypot(self.U_p, self.U_m)


@pytest.fixture(scope="module")
def planned() -> Planned:
    plan = make_plan(load_protocol(FIXTURES / PROTOCOL), load_rig(None))
    pose = next(s for s in plan.steps if isinstance(s, PoseStep)).params.pose
    ramp = next(
        s for s in plan.steps if isinstance(s, RampCurrentStep) and s.params.predicted_scale_n > 0
    )
    lengths = plan.configurations[0].lengths
    state = planned_state(
        "baseline",
        lengths,
        pose.foot_m,
        pose.mode,
        ramp.params.current_a,
        plan.motors,
        plan.scale_sign,
    )
    found = predict_planned(state, plan.uncertainty)
    return Planned(plan, pose, ramp, found.value_n, found.U_n)


def _configuration(run) -> dict:
    (result,) = to_json_dict(build_report([run.result.log_path]))["runs"][0]["configurations"]
    return result


# -- the derivations (no twin): they must say inside / outside before the runs are trusted -----

INSIDE = ["length_error=C:+1mm", "offset_error=A:0.5deg"]  # each at its standard uncertainty
OUTSIDE = ["length_error=C:+10mm"]  # ten standard uncertainties on one link


def test_the_derivation_puts_one_twin_inside_and_one_far_outside(planned):
    nominal = planned.scale_n(planned.lengths)
    assert nominal == pytest.approx(planned.value_n, rel=1e-9)
    inside = planned.scale_n(planned.lengths.with_overrides(C=0.201), math.radians(0.5))
    outside = planned.scale_n(planned.lengths.with_overrides(C=0.21))
    assert abs(planned.expected_en(inside)) < 0.6
    assert abs(planned.expected_en(outside)) > 1.5
    weak = 0.7 * planned.value_n  # friction aside: the measured force is 70 % of the model's
    assert planned.expected_en(weak) < -1.5


# -- the twins ---------------------------------------------------------------------------------


#: 24 V x 0.22 A = 5.28 W; two drivers draw 2.4 W each, 0.48 W is left for 2 x 3/2 x 0.3 ohm x I²:
#: I = 0.730 A each at stall, below the commanded 1 A.
SUPPLY_LIMIT_A = 0.22
SUPPLY_BOUND_CURRENT_A = math.sqrt((24.0 * SUPPLY_LIMIT_A - 2 * 2.4) / (2 * 1.5 * 0.3))


@pytest.fixture(scope="module")
def inside_run(twin_runs, tmp_path_factory):
    """Inside its stated uncertainties, on a supply that cannot feed the commanded 1 A."""
    text = load_rig(None).source.raw.decode()
    old = "supply: {voltage: 24 V, current_limit: 1 A}"
    assert old in text
    rig = tmp_path_factory.mktemp("rig") / "weak-supply.yaml"
    rig.write_text(
        text.replace(old, f"supply: {{voltage: 24 V, current_limit: {SUPPLY_LIMIT_A} A}}")
    )
    return twin_runs(PROTOCOL, INSIDE, rig_path=rig)


def test_a_twin_inside_its_stated_uncertainties_passes_on_en(inside_run):
    config = _configuration(inside_run)
    assert inside_run.result.outcome == "completed"
    assert config["criterion"] == "en"
    assert config["verdict"] in ("PASS", "MARGINAL")
    assert abs(config["en"]) <= 1.0


def test_en_is_the_contract_arithmetic(inside_run):
    config = _configuration(inside_run)
    p, m = config["prediction_uncertainty"], config["measurement_uncertainty"]
    assert p["k"] == 2.0
    # The measured mean of n repeats: Student's t at the Welch-Satterthwaite degrees of
    # freedom (the scale's Type B shares exact), never below k = 2.
    n = config["measured"]["n"]
    u_a = m["contributions"]["repeatability"]
    if u_a == 0.0:  # repeats that round alike: no Type A share, infinite degrees of freedom
        assert (m["dof"], m["k"]) == (None, 2.0)  # JSON holds no infinity
    else:
        dof = m["u_n"] ** 4 / (u_a**4 / (n - 1))
        assert m["dof"] == pytest.approx(dof, rel=1e-4)
        assert m["k"] == pytest.approx(max(2.0, student_t95(m["dof"])), rel=1e-6)
    for side in (p, m):
        # Both rounded to 6 decimals in the file: k x (u ± 5e-7) ± 5e-7.
        assert side["U_n"] == pytest.approx(side["k"] * side["u_n"], abs=(side["k"] + 1) * 5e-7)
    by_hand = (config["measured"]["mean_n"] - config["predicted"]["mean_n"]) / math.hypot(
        m["U_n"], p["U_n"]
    )
    assert config["en"] == pytest.approx(by_hand, abs=1e-5)
    # The budget, largest first, adds in quadrature to u_p (independent sources, linear).
    shares = list(p["contributions"].values())
    assert shares == sorted(shares, reverse=True)
    assert math.sqrt(sum(u * u for u in shares)) == pytest.approx(p["u_n"], rel=1e-5)
    assert p["method"] == "linear" and "torque constant" in p["contributions"]
    assert m["contributions"]["display step"] == pytest.approx(0.980665 / math.sqrt(12), 1e-5)


def test_the_report_warns_of_the_sensitive_pose(inside_run):
    (run,) = build_report([inside_run.result.log_path]).runs
    assert any("1 mm of foot error moves the prediction by" in w for w in run.warnings)
    (config,) = run.configurations
    assert config.pose is not None and config.pose.sensitivity_per_mm is not None
    assert config.pose.sensitivity_per_mm > 0.05


def test_a_weak_supply_bounds_the_torque_and_the_prediction_follows_the_currents(
    inside_run, planned
):
    config = _configuration(inside_run)
    for repeat in config["repeats"]:
        bound = repeat["torque_bound"]
        assert bound["bound_by"] == "supply", bound["text"]
        for current in bound["reported_current_a"].values():
            assert current == pytest.approx(SUPPLY_BOUND_CURRENT_A, rel=0.03)
        assert bound["supply_current_a"] == pytest.approx(SUPPLY_LIMIT_A, rel=0.03)
    # The prediction uses the reported currents: less force than planned, and it agrees.
    assert config["predicted"]["mean_n"] < 0.8 * planned.value_n
    assert config["verdict"] in ("PASS", "MARGINAL")


@pytest.fixture(scope="module")
def outside_run(twin_runs):
    return twin_runs(PROTOCOL, OUTSIDE)


def test_a_twin_far_outside_fails_on_en_as_derived(outside_run, planned):
    config = _configuration(outside_run)
    expected = planned.expected_en(planned.scale_n(planned.lengths.with_overrides(C=0.21)))
    assert config["verdict"] == "FAIL"
    assert np.sign(config["en"]) == np.sign(expected)
    assert abs(config["en"]) > 1.0
    assert config["en"] == pytest.approx(expected, abs=0.6)


@pytest.fixture(scope="module")
def weak_run(twin_runs):
    return twin_runs(PROTOCOL, ["weak_motor=0.7"])


def test_a_30_percent_weak_motor_fails_on_en(weak_run):
    config = _configuration(weak_run)
    assert config["verdict"] == "FAIL"
    assert config["en"] < -1.0
    assert config["measured"]["mean_n"] < 0.8 * config["predicted"]["mean_n"]
