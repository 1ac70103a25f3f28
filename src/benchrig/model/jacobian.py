"""The foot Jacobian d(x, y)/d(q_A, q_D) of the paper in closed form, and its conditioning."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from benchrig.model.kinematics import FloatArray, LegState
from benchrig.model.lengths import LinkLengths


def jacobian(lengths: LinkLengths, state: LegState) -> FloatArray:
    """J with [x_dot, y_dot] = J [q_A_dot, q_D_dot], shape (..., 2, 2), metres per radian.

    Derived from the loop closure by eliminating q_B_dot (dotting with u(q_B)); equal to the
    paper's J11..J22. NaN where the pose is unreachable or the passive links are aligned.
    """
    q_a, q_b, q_c, q_d = state.q_a, state.q_b, state.q_c, state.q_d
    arm = lengths.foot_arm_m
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        denom = lengths.C * np.sin(q_b - q_c)
        k_a = lengths.A * arm * np.sin(q_a - q_b) / denom
        k_d = lengths.D * arm * np.sin(q_b - q_d) / denom
        sin_c, cos_c = np.sin(q_c), np.cos(q_c)
        jac = np.empty((*q_a.shape, 2, 2))
        jac[..., 0, 0] = k_a * sin_c
        jac[..., 0, 1] = k_d * sin_c - lengths.D * np.sin(q_d)
        jac[..., 1, 0] = -k_a * cos_c
        jac[..., 1, 1] = -k_d * cos_c + lengths.D * np.cos(q_d)
    return jac


def determinant(jac: FloatArray) -> FloatArray:
    """det J per pose (m^2/rad^2): zero at a serial singularity."""
    with np.errstate(invalid="ignore", over="ignore"):
        return jac[..., 0, 0] * jac[..., 1, 1] - jac[..., 0, 1] * jac[..., 1, 0]


def singular_values(jac: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Largest and smallest singular values of each 2x2 J, in closed form (no per-pose SVD)."""
    a, b, c, d = jac[..., 0, 0], jac[..., 0, 1], jac[..., 1, 0], jac[..., 1, 1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        frob2 = a * a + b * b + c * c + d * d
        det = a * d - b * c
        disc = np.sqrt(np.maximum(frob2 * frob2 - 4.0 * det * det, 0.0))
        s_max = np.sqrt(0.5 * (frob2 + disc))
        s_min = np.abs(det) / s_max
    return s_max, s_min


def condition_number(jac: FloatArray) -> FloatArray:
    """kappa(J) = ||J|| ||J^-1|| in the 2-norm: 1 is isotropic, inf at a singularity."""
    s_max, s_min = singular_values(jac)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        kappa = np.where(s_min > 0.0, s_max / s_min, np.inf)
    return np.where(np.isnan(s_max), np.nan, kappa)


def is_singular(jac: FloatArray, kappa_max: float = 1e6) -> NDArray[np.bool_]:
    """True where the pose is (numerically) singular: condition number above ``kappa_max``."""
    kappa = condition_number(jac)
    return ~(kappa <= kappa_max)


def inverse(jac: FloatArray) -> FloatArray:
    """J^-1 per pose (closed-form 2x2 inverse), NaN/inf where singular."""
    det = determinant(jac)
    inv = np.empty_like(jac)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv[..., 0, 0] = jac[..., 1, 1] / det
        inv[..., 0, 1] = -jac[..., 0, 1] / det
        inv[..., 1, 0] = -jac[..., 1, 0] / det
        inv[..., 1, 1] = jac[..., 0, 0] / det
    return inv
