"""Statics of the clamped leg: foot force from motor torques, F = J^-T tau, and its limits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from benchrig.model.jacobian import condition_number, inverse, jacobian
from benchrig.model.kinematics import FloatArray, forward_kinematics
from benchrig.model.lengths import LinkLengths


def force_map_matrix(jac: FloatArray) -> FloatArray:
    """J^-T per pose: foot force [F_x, F_y] (N) = J^-T [tau_A, tau_D] (N·m)."""
    return np.swapaxes(inverse(jac), -1, -2)


def foot_force(jac: FloatArray, tau_a: ArrayLike, tau_d: ArrayLike) -> FloatArray:
    """Force of the foot on the ground, shape (..., 2) in N, for motor torques in N·m."""
    jt_inv = force_map_matrix(jac)
    ta = np.asarray(tau_a, dtype=np.float64)
    td = np.asarray(tau_d, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        fx = jt_inv[..., 0, 0] * ta + jt_inv[..., 0, 1] * td
        fy = jt_inv[..., 1, 0] * ta + jt_inv[..., 1, 1] * td
    return np.stack((fx, fy), axis=-1)


def joint_torques(jac: FloatArray, force: ArrayLike) -> FloatArray:
    """tau = J^T F, shape (..., 2) in N·m, for a foot force (..., 2) in N."""
    f = np.asarray(force, dtype=np.float64)
    torques: FloatArray = np.einsum("...ji,...j->...i", jac, f)
    return torques


def fx_without_slip_per_nm(jac: FloatArray, friction: float, direction: int = -1) -> FloatArray:
    """The largest |F_x| per N·m (each |tau| <= 1 N·m) that a foot pressing on the ground can push
    without slipping: the force on the edge of its friction cone, F = F_N (direction mu, -1)
    (F_y = -F_N, F_x = mu F_N towards ``direction``), the paper's criterion for dragging. The
    normal force that friction needs costs torque too, so this is below the unconstrained
    max |F_x| wherever pressing down is not free."""
    cone = np.array([direction * friction, -1.0])
    per_newton = np.abs(joint_torques(jac, cone))  # |tau| per newton of normal force
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(friction / per_newton.max(axis=-1), dtype=np.float64)


@dataclass(frozen=True)
class MaxForce:
    """Largest |F_x| and |F_y| per N·m with each |tau| <= 1 N·m, and the torque signs reaching them.

    Over the torque box the largest |F_x| is the 1-norm of the first row of J^-T, reached at the
    vertex given by that row's signs (and its negation); likewise F_y with the second row.
    """

    fx_per_nm: FloatArray
    fy_per_nm: FloatArray
    signs_x: FloatArray  # (..., 2): [sign tau_A, sign tau_D] giving +F_x
    signs_y: FloatArray  # (..., 2): giving +F_y


def max_force_per_nm(jac: FloatArray) -> MaxForce:
    """The largest |F_x|, |F_y| (N per N·m of torque limit) per pose, with their torque signs."""
    jt_inv = force_map_matrix(jac)
    row_x, row_y = jt_inv[..., 0, :], jt_inv[..., 1, :]
    with np.errstate(invalid="ignore", over="ignore"):
        fx, fy = np.abs(row_x).sum(axis=-1), np.abs(row_y).sum(axis=-1)
    return MaxForce(
        fx_per_nm=fx,
        fy_per_nm=fy,
        signs_x=np.where(row_x >= 0.0, 1.0, -1.0),
        signs_y=np.where(row_y >= 0.0, 1.0, -1.0),
    )


@dataclass(frozen=True)
class JointForce:
    """The foot force of a leg held at measured joint angles under measured torques."""

    fx_n: FloatArray
    fy_n: FloatArray
    condition: FloatArray


def foot_force_at_joints(
    lengths: LinkLengths,
    q_a: ArrayLike,
    q_d: ArrayLike,
    tau_a: ArrayLike,
    tau_d: ArrayLike,
    branch: str = "down",
) -> JointForce:
    """F = J^-T(q) tau at the pose the driven joint angles give (forward kinematics in
    ``branch``): the prediction for a clamped foot from what the motors report. Vectorised;
    NaN where the angles do not assemble."""
    qa, qd = (
        np.atleast_1d(np.asarray(q_a, dtype=np.float64)),
        np.atleast_1d(np.asarray(q_d, dtype=np.float64)),
    )
    state = forward_kinematics(lengths, qa, qd, branch)
    jac = jacobian(lengths, state)
    force = foot_force(jac, tau_a, tau_d)
    return JointForce(force[..., 0], force[..., 1], condition_number(jac))
