"""Uncertainty of the force prediction: GUM linear propagation against Monte Carlo, correlated
sources in ratios, the measurement side and E_n by hand."""

import math

import numpy as np
import pytest

from benchrig.model import (
    best_stance,
    foot_force_at_joints,
    force_map_matrix,
    forward_kinematics,
    jacobian,
    preset,
)
from benchrig.model.sensitivity import max_fx_at
from benchrig.model.uncertainty import (
    PredictionUncertainties,
    measurement_uncertainty,
    normalised_error,
    propagate,
    propagate_all,
    ratio_uncertainties,
    state_at_pose,
    student_t95,
)

CALIBRATION = {"A": (math.radians(-90.0), 1), "D": (math.radians(-90.0), -1)}
KT = {"A": 0.78, "D": 0.78}
CONFIGS = ("baseline", "retracted-BC", "elongated-N")
DRAWS = 6000
ONLY_KT = PredictionUncertainties(link_length_m=0.0, offset_rad=0.0)


def _states(clearance_m=0.03, direction=1, end="start"):
    out = []
    for name in CONFIGS:
        lengths = preset(name)
        stance = best_stance(
            lengths, 0.08, 0.002, kappa_max=6.0, clearance_m=clearance_m, direction=direction
        )
        foot = stance.start_xy_m if end == "start" else stance.end_xy_m
        out.append(state_at_pose(name, lengths, foot, 1.0, CALIBRATION, KT, scale_sign=-1.0))
    return out


@pytest.fixture(scope="module")
def states():
    return _states()


@pytest.fixture(scope="module")
def knife_edge_state():
    """The shipped pull pose of the baseline (no clearance): 50 %/mm sensitive, nonlinear."""
    return _states(clearance_m=0.0, direction=-1)[0]


def test_state_at_pose_predicts_kt_times_current_times_max_fx(states):
    for state in states:
        p = propagate(state, ONLY_KT)
        a, d = state.motors["A"], state.motors["D"]
        assert a.offset_rad == CALIBRATION["A"][0]
        assert abs(a.current_a) == abs(d.current_a) == 1.0
        q_a = a.offset_rad + a.direction * a.position_rad
        q_d = d.offset_rad + d.direction * d.position_rad
        foot = forward_kinematics(state.lengths, q_a, q_d).foot
        expected = 0.78 * 1.0 * float(max_fx_at(state.lengths, *foot))
        assert p.value_n == pytest.approx(expected, rel=1e-9)


def test_a_common_torque_constant_error_is_a_pure_scale_factor(states):
    """F is proportional to k_t: u_F = 5 % of F exactly, and it cancels in every ratio."""
    forces = propagate_all(states, ONLY_KT)
    for state in states:
        assert forces[state.name].u_n == pytest.approx(0.05 * forces[state.name].value_n, rel=1e-6)
    ratios = ratio_uncertainties(states, "baseline", ONLY_KT)
    for name in CONFIGS:
        assert ratios[name].u == pytest.approx(0.0, abs=1e-9)
    mc = ratio_uncertainties(states, "baseline", ONLY_KT, method="monte-carlo", draws=DRAWS)
    assert max(r.u for r in mc.values()) < 1e-9


def test_independent_torque_constants_do_not_cancel_in_ratios(states):
    per_motor = PredictionUncertainties(
        link_length_m=0.0, offset_rad=0.0, torque_constant_common=False
    )
    ratios = ratio_uncertainties(states, "baseline", per_motor)
    assert ratios["elongated-N"].u > 1e-3
    assert set(ratios["elongated-N"].contributions) == {"torque constant A", "torque constant D"}


def test_default_ratio_budget_shows_the_cancellation(states):
    forces = propagate_all(states)
    ratios = ratio_uncertainties(states, "baseline")
    for name in ("retracted-BC", "elongated-N"):
        assert next(iter(forces[name].contributions)) == "torque constant"  # largest in F
        assert ratios[name].contributions["torque constant"] < 1e-9  # gone in the ratio
        assert ratios[name].u > 0.0
        # Without the correlation the ratio would carry 5 % twice over.
        naive = ratios[name].value * math.hypot(
            forces[name].u_n / forces[name].value_n,
            forces["baseline"].u_n / forces["baseline"].value_n,
        )
        assert ratios[name].u < naive
    assert ratios["baseline"].value == 1.0 and ratios["baseline"].u == 0.0


@pytest.mark.parametrize("which", ["stance", "knife_edge"])
def test_linear_and_monte_carlo_agree_within_10_percent(states, knife_edge_state, which):
    chosen = states if which == "stance" else [knife_edge_state]
    lin = propagate_all(chosen, method="linear")
    mc = propagate_all(chosen, method="monte-carlo", draws=DRAWS)
    for state in chosen:
        assert mc[state.name].u_n == pytest.approx(lin[state.name].u_n, rel=0.10)
        interval = mc[state.name].interval
        assert interval is not None
        lo, hi = interval
        assert lo < lin[state.name].value_n < hi
    if which == "stance":
        rl = ratio_uncertainties(chosen, "baseline")
        rm = ratio_uncertainties(chosen, "baseline", method="monte-carlo", draws=DRAWS)
        for name in ("retracted-BC", "elongated-N"):
            assert rm[name].u == pytest.approx(rl[name].u, rel=0.10)


def test_linear_sensitivity_to_an_offset_matches_a_hand_difference(states):
    state = states[0]
    budget = PredictionUncertainties(
        link_length_m=0.0, offset_rad={"A": 0.01, "D": 0.0}, torque_constant_rel=0.0
    )
    p = propagate(state, budget)
    a, d = state.motors["A"], state.motors["D"]

    def force(offset_a):
        q_a = offset_a + a.direction * a.position_rad
        q_d = d.offset_rad + d.direction * d.position_rad
        tau_a = a.direction * a.current_a * a.torque_constant_nm_per_a
        tau_d = d.direction * d.current_a * d.torque_constant_nm_per_a
        fx = foot_force_at_joints(state.lengths, q_a, q_d, tau_a, tau_d).fx_n
        return float(-fx[0])

    h = 1e-5
    slope = (force(a.offset_rad + h) - force(a.offset_rad - h)) / (2 * h)
    assert p.u_n == pytest.approx(abs(slope) * 0.01, rel=1e-4)
    assert list(p.contributions) == ["offset A"]


def test_friction_eats_torque_at_stall(states):
    state = states[1]
    f = 0.05
    with_friction = propagate(state, PredictionUncertainties(0.0, 0.0, 0.0, friction_nm=f))
    a, d = state.motors["A"], state.motors["D"]
    tau_a = a.direction * a.current_a * a.torque_constant_nm_per_a
    tau_d = d.direction * d.current_a * d.torque_constant_nm_per_a
    q_a = a.offset_rad + a.direction * a.position_rad
    q_d = d.offset_rad + d.direction * d.position_rad
    reduced = foot_force_at_joints(
        state.lengths,
        q_a,
        q_d,
        math.copysign(abs(tau_a) - f, tau_a),
        math.copysign(abs(tau_d) - f, tau_d),
    )
    assert with_friction.value_n == pytest.approx(-float(reduced.fx_n[0]), rel=1e-12)
    nominal = propagate(state, ONLY_KT).value_n
    assert with_friction.value_n == pytest.approx(nominal * (1 - f / 0.78), rel=1e-9)
    uncertain = propagate(
        state, PredictionUncertainties(0.0, 0.0, 0.0, friction_nm=f, friction_u_nm=0.01)
    )
    assert set(uncertain.contributions) == {"friction A", "friction D"}
    # Independent joints: dF = -|r_A| df_A - |r_D| df_D with r the first row of J^-T.
    fk = forward_kinematics(state.lengths, q_a, q_d)
    row = force_map_matrix(jacobian(state.lengths, fk))[0]
    assert uncertain.u_n == pytest.approx(0.01 * math.hypot(*row), rel=1e-4)


def test_monte_carlo_is_reproducible_and_seeded(states):
    a = propagate(states[2], method="monte-carlo", draws=2000, seed=1)
    b = propagate(states[2], method="monte-carlo", draws=2000, seed=1)
    c = propagate(states[2], method="monte-carlo", draws=2000, seed=2)
    assert a == b
    assert a.u_n != c.u_n
    assert list(a.contributions.values()) == sorted(a.contributions.values(), reverse=True)


def test_bad_inputs_are_refused(states):
    with pytest.raises(ValueError, match="link_length_m"):
        PredictionUncertainties(link_length_m=-0.001)
    with pytest.raises(ValueError, match="unknown item"):
        PredictionUncertainties(offset_rad={"B": 0.01})
    with pytest.raises(ValueError, match="unknown method"):
        propagate(states[0], method="bootstrap")
    with pytest.raises(ValueError, match="reference"):
        ratio_uncertainties(states, "elongated-AD")


def test_measurement_uncertainty_by_hand():
    readings = [10.0, 10.2, 9.8, 10.1, 9.9]
    m = measurement_uncertainty(readings, display_step_n=0.1)
    s = math.sqrt(sum((r - 10.0) ** 2 for r in readings) / 4)  # 0.1581 N
    u_a, u_d = s / math.sqrt(5), 0.1 / math.sqrt(12)
    assert m.value_n == pytest.approx(10.0)
    assert m.u_n == pytest.approx(math.hypot(u_a, u_d))
    assert m.U_n == pytest.approx(2 * m.u_n)
    assert list(m.contributions) == ["repeatability", "display step"]
    # Welch-Satterthwaite: nu = u^4 / (u_A^4 / 4) = 5.44 -> t(5) = 2.571.
    t = measurement_uncertainty(readings, display_step_n=0.1, k=None)
    assert t.dof == pytest.approx((u_a**2 + u_d**2) ** 2 / (u_a**4 / 4))
    assert t.k == pytest.approx(2.571)
    single = measurement_uncertainty([50.0], display_step_n=0.0, accuracy_n=0.3, noise_n=0.2)
    assert single.u_n == pytest.approx(math.hypot(0.2, 0.3 / math.sqrt(3)))


def test_student_t_table():
    assert student_t95(4) == pytest.approx(2.776)
    assert student_t95(4.9) == pytest.approx(2.776)  # truncated, never rounded up
    assert 2.131 > student_t95(17) > 2.086
    assert student_t95(math.inf) == pytest.approx(1.96, abs=1e-3)
    assert 1.96 < student_t95(500) < 1.98


def test_normalised_error_by_hand():
    # (31 - 29) / sqrt(1.2^2 + 1.6^2) = 2 / 2
    assert normalised_error(31.0, 1.2, 29.0, 1.6) == pytest.approx(1.0)
    assert normalised_error(25.0, 0.6, 29.0, 0.8) == pytest.approx(-4.0)
    assert normalised_error(29.0, 0.0, 29.0, 0.0) == 0.0
    assert normalised_error(30.0, 0.0, 29.0, 0.0) == math.inf
    # With U = k u, k = 2: u_m = 0.5, u_p = 1.0 -> U's 1, 2 -> E_n = 3 / sqrt(5).
    assert normalised_error(33.0, 2 * 0.5, 30.0, 2 * 1.0) == pytest.approx(3 / math.sqrt(5))
    assert np.isfinite(normalised_error(1.0, 1e-300, 0.0, 0.0))
