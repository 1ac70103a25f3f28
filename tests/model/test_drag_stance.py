"""The paper's criterion for dragging: the largest F_x a foot pushes without slipping, its force on
the friction cone's edge (F_y = -F_N, F_x = mu F_N), and the stance that maximises it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchrig.model import (
    LinkLengths,
    best_stance,
    foot_force,
    fx_without_slip_per_nm,
    inverse_kinematics,
    jacobian,
    joint_torques,
    max_force_per_nm,
    workspace,
)

RESCUE = LinkLengths(A=0.1, B=0.18, C=0.18, D=0.1, E=0.05, N=0.13)


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-0.02, 0.15),
    y=st.floats(-0.25, -0.10),
    mu=st.floats(0.1, 2.0),
    direction=st.sampled_from([-1, 1]),
)
def test_the_cone_force_is_the_largest_push_with_both_torques_within_1_nm(x, y, mu, direction):
    state = inverse_kinematics(RESCUE, np.array([x]), np.array([y]), "-+")
    if not state.reachable.all():
        return
    jac = jacobian(RESCUE, state)[0]
    fx = float(fx_without_slip_per_nm(jac, mu, direction))
    normal = fx / mu
    force = np.array([direction * fx, -normal])  # F_x = mu F_N towards direction, F_y = -F_N
    tau = joint_torques(jac, force)
    assert np.max(np.abs(tau)) == pytest.approx(1.0)  # one motor at its limit
    back = foot_force(jac, tau[0], tau[1])
    np.testing.assert_allclose(back, force, rtol=1e-9, atol=1e-9)
    # More normal force on the same cone edge needs more than 1 N·m somewhere.
    assert np.max(np.abs(joint_torques(jac, 1.01 * force))) > 1.0
    # Pushing down costs torque: never more than the unconstrained max |F_x|.
    assert fx <= float(max_force_per_nm(jac).fx_per_nm) + 1e-9


def test_the_drag_stance_maximises_the_cone_force_not_the_free_one():
    grid = workspace(RESCUE, 0.002)
    free = best_stance(RESCUE, 0.08, kappa_max=6, grid=grid, clearance_m=0.02, refine_result=False)
    drag = best_stance(
        RESCUE, 0.08, kappa_max=6, grid=grid, clearance_m=0.02, refine_result=False, friction=0.8
    )

    def cone_mean(stance):
        xs = np.linspace(stance.x_start_m, stance.x_end_m, 41)  # the grid's own points
        state = inverse_kinematics(RESCUE, xs, np.full_like(xs, stance.y_m), "-+")
        cone = fx_without_slip_per_nm(jacobian(RESCUE, state), 0.8, -1)
        return float(np.trapezoid(cone) / (len(cone) - 1))

    assert drag.mean_fx_per_nm == pytest.approx(cone_mean(drag), rel=1e-6)
    assert cone_mean(drag) > 1.3 * cone_mean(free)  # the max-F_x stance is poor at dragging
    assert drag.max_condition <= 6.0 + 1e-9
    assert drag.stride_m == pytest.approx(0.08)
    # At the drag stance 24.5 N of drag on 31.8 N of normal force needs well under 4 A x
    # 0.78 N·m/A of torque; at the max-F_x stance it needs more than that.
    load = np.array([-24.5, -31.8])

    def peak_torque(stance):
        xs = np.linspace(stance.x_start_m, stance.x_end_m, 81)
        state = inverse_kinematics(RESCUE, xs, np.full_like(xs, stance.y_m), "-+")
        return float(np.max(np.abs(joint_torques(jacobian(RESCUE, state), load))))

    assert peak_torque(drag) < 0.85 * 4 * 0.78 < peak_torque(free)
