"""Kinematics properties over random geometries and poses (hypothesis), and error reporting."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from benchrig.errors import UnreachablePose
from benchrig.model import (
    WORKING_MODES,
    LinkLengths,
    assembly_branch,
    foot_force,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    joint_torques,
    max_force_per_nm,
    preset,
    working_mode,
    wrap_angle,
)

lengths_st = st.builds(
    LinkLengths,
    A=st.floats(0.04, 0.3),
    B=st.floats(0.08, 0.35),
    C=st.floats(0.08, 0.35),
    D=st.floats(0.04, 0.3),
    E=st.floats(0.0, 0.12),
    N=st.floats(0.0, 0.25),
)
angle_st = st.floats(-math.pi, math.pi)


def _fk(lengths, q_a, q_d, branch):
    try:
        return forward_kinematics(lengths, q_a, q_d, branch)
    except UnreachablePose:
        assume(False)


def _well_conditioned(lengths, state):
    """Away from the loop's singular configurations, where round-trips lose digits."""
    if state is None or not bool(state.reachable):
        return False
    sin_bc = abs(math.sin(float(state.q_b - state.q_c)))
    sin_ab = abs(math.sin(float(state.q_a - state.q_b)))
    # Angle at C_o between D and the foot arm, and at B_o: away from 0 and pi.
    foot = np.asarray(state.foot)
    r_d = math.hypot(foot[0] - lengths.N, foot[1])
    e_o = np.asarray(state.knee_e)
    r_a = math.hypot(*e_o)
    return (
        sin_bc > 0.05
        and sin_ab > 0.05
        and r_d > 0.02
        and r_a > 0.02
        and all(
            abs(math.sin(float(g))) > 0.05
            for g in (
                wrap_angle(state.q_d - math.atan2(foot[1], foot[0] - lengths.N)),
                wrap_angle(state.q_a - math.atan2(e_o[1], e_o[0])),
            )
        )
    )


@settings(max_examples=150, deadline=None)
@given(lengths=lengths_st, q_a=angle_st, q_d=angle_st, branch=st.sampled_from(["down", "up"]))
def test_ik_of_fk_returns_the_joint_angles(lengths, q_a, q_d, branch):
    state = _fk(lengths, q_a, q_d, branch)
    assume(_well_conditioned(lengths, state))
    mode = str(working_mode(lengths, state))
    foot_x, foot_y = np.asarray(state.foot)
    back = inverse_kinematics(lengths, foot_x, foot_y, mode)
    assert float(wrap_angle(back.q_a - q_a)) == pytest.approx(0.0, abs=1e-7)
    assert float(wrap_angle(back.q_d - q_d)) == pytest.approx(0.0, abs=1e-7)
    assert float(wrap_angle(back.q_b - state.q_b)) == pytest.approx(0.0, abs=1e-7)
    assert float(wrap_angle(back.q_c - state.q_c)) == pytest.approx(0.0, abs=1e-7)


# Most random feet are out of reach of a random leg: the filtering is the point of the test.
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    lengths=lengths_st,
    x=st.floats(-0.4, 0.5),
    y=st.floats(-0.6, 0.3),
    mode=st.sampled_from(WORKING_MODES),
)
def test_fk_of_ik_returns_the_foot(lengths, x, y, mode):
    try:
        state = inverse_kinematics(lengths, x, y, mode)
    except UnreachablePose:
        assume(False)
    assume(_well_conditioned(lengths, state))
    branch = str(assembly_branch(state))
    again = forward_kinematics(lengths, state.q_a, state.q_d, branch)
    assert np.asarray(again.foot) == pytest.approx([x, y], abs=1e-9)
    # The loop closes: E_o reached from both sides.
    assert np.asarray(again.knee_e) == pytest.approx(np.asarray(state.knee_e), abs=1e-9)
    assert str(working_mode(lengths, again)) == mode


@settings(max_examples=150, deadline=None)
@given(lengths=lengths_st, q_a=angle_st, q_d=angle_st, branch=st.sampled_from(["down", "up"]))
def test_jacobian_equals_central_differences(lengths, q_a, q_d, branch):
    state = _fk(lengths, q_a, q_d, branch)
    assume(_well_conditioned(lengths, state))
    h = 1e-6
    numeric = np.empty((2, 2))
    for col, (da, dd) in enumerate(((h, 0.0), (0.0, h))):
        plus = _fk(lengths, q_a + da, q_d + dd, branch)
        minus = _fk(lengths, q_a - da, q_d - dd, branch)
        numeric[:, col] = (np.asarray(plus.foot) - np.asarray(minus.foot)) / (2 * h)
    closed = jacobian(lengths, state)
    scale = max(1.0, float(np.abs(numeric).max()))
    assert closed == pytest.approx(numeric, abs=1e-5 * scale)


@settings(max_examples=100, deadline=None)
@given(
    lengths=lengths_st, q_a=angle_st, q_d=angle_st, fx=st.floats(-200, 200), fy=st.floats(-200, 200)
)
def test_torques_are_j_transpose_force_and_invert(lengths, q_a, q_d, fx, fy):
    state = _fk(lengths, q_a, q_d, "down")
    assume(_well_conditioned(lengths, state))
    jac = jacobian(lengths, state)
    tau = joint_torques(jac, [fx, fy])
    # Virtual work: F . dx = tau . dq for any small joint motion dq.
    dq = np.array([1e-3, -2e-3])
    assert float(np.dot([fx, fy], jac @ dq)) == pytest.approx(float(np.dot(tau, dq)), abs=1e-9)
    assert foot_force(jac, tau[0], tau[1]) == pytest.approx(
        [fx, fy], abs=1e-6 * (1 + abs(fx) + abs(fy))
    )


@settings(max_examples=100, deadline=None)
@given(q_a=angle_st, q_d=angle_st, ta=st.floats(-1, 1), td=st.floats(-1, 1))
def test_max_force_bounds_every_torque_in_the_box(q_a, q_d, ta, td):
    lengths = preset("baseline")
    state = _fk(lengths, q_a, q_d, "down")
    assume(_well_conditioned(lengths, state))
    jac = jacobian(lengths, state)
    best = max_force_per_nm(jac)
    force = foot_force(jac, ta, td)
    assert abs(force[0]) <= float(best.fx_per_nm) + 1e-9
    assert abs(force[1]) <= float(best.fy_per_nm) + 1e-9
    at_vertex = foot_force(jac, *best.signs_x)
    assert float(at_vertex[0]) == pytest.approx(float(best.fx_per_nm))
    assert float(foot_force(jac, *best.signs_y)[1]) == pytest.approx(float(best.fy_per_nm))


def test_arrays_of_any_shape_keep_their_shape_and_mask():
    lengths = preset("baseline")
    x = np.linspace(-0.5, 0.5, 24).reshape(2, 3, 4)
    y = np.full_like(x, -0.2)
    state = inverse_kinematics(lengths, x, y)
    assert state.shape == (2, 3, 4)
    assert state.foot.shape == (2, 3, 4, 2)
    assert state.reachable.any() and not state.reachable.all()
    assert np.isnan(state.q_a[~state.reachable]).all()
    assert np.isfinite(state.q_a[state.reachable]).all()
    assert jacobian(lengths, state).shape == (2, 3, 4, 2, 2)


def test_scalar_unreachable_pose_says_which_loop_and_by_how_much():
    lengths = preset("baseline")
    with pytest.raises(UnreachablePose, match=r"loop D-C-E cannot close.*by 0\.2521 m"):
        inverse_kinematics(lengths, 0.05, -0.6)
    short = LinkLengths(A=0.1, B=0.1, C=0.1, D=0.1, E=0.0, N=0.1)
    # Elbows at (-0.1, 0) and (0.2, 0): 0.3 m apart, but B + C is only 0.2 m.
    with pytest.raises(UnreachablePose, match=r"cannot assemble.*0\.3000 m apart.*by 0\.1000 m"):
        forward_kinematics(short, math.pi, 0.0)


def test_force_at_joints_is_the_statics_at_the_forward_pose():
    from benchrig.model import foot_force_at_joints

    lengths = preset("elongated-N")
    target = inverse_kinematics(lengths, np.array([0.05, 0.1]), np.array([-0.15, -0.2]))
    got = foot_force_at_joints(lengths, target.q_a, target.q_d, [0.5, -0.3], [0.7, 0.2])
    want = foot_force(jacobian(lengths, target), np.array([0.5, -0.3]), np.array([0.7, 0.2]))
    assert got.fx_n == pytest.approx(want[:, 0])
    assert got.fy_n == pytest.approx(want[:, 1])
    assert (got.condition >= 1.0).all()
    # Angles that cannot assemble (elbows 0.3 m apart, B + C = 0.2 m) give NaN, not an error.
    short = LinkLengths(A=0.1, B=0.1, C=0.1, D=0.1, E=0.0, N=0.1)
    apart = foot_force_at_joints(short, [math.pi, math.pi / 2], [0.0, math.pi / 2], 1.0, 1.0)
    assert np.isnan(apart.fx_n[0])
    assert np.isfinite(apart.fx_n[1])
