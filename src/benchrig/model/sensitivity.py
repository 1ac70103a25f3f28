"""How much a foot-position error moves the force prediction: the relative gradient of max-|F_x|.

The sensitivity of a pose p = (x, y) is ``S(p) = |grad F(p)| / F(p)`` with F the max-|F_x| per N·m
(``benchrig.model.max_force_per_nm``): the relative change of the predicted force per metre of foot
error in the worst direction. It is the same for the force at the planned torque vertex, since
the torque signs do not change in a neighbourhood of a pose where both entries of the row are
non-zero. Central differences with a step far below any grid, vectorised over poses.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from benchrig.model.jacobian import jacobian
from benchrig.model.kinematics import DEFAULT_MODE, FloatArray, inverse_kinematics
from benchrig.model.lengths import LinkLengths
from benchrig.model.statics import max_force_per_nm

#: Central-difference step: small against the curvature of the force field, large against
#: the rounding of the closed-form IK (the force has ~12 significant digits).
SENSITIVITY_STEP_M = 2e-5


def max_fx_at(
    lengths: LinkLengths, x: ArrayLike, y: ArrayLike, mode: str = DEFAULT_MODE
) -> FloatArray:
    """max-|F_x| per N·m with the foot at (x, y) (NaN where unreachable, scalars too)."""
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    state = inverse_kinematics(lengths, xa.reshape(-1), ya.reshape(-1), mode)
    return max_force_per_nm(jacobian(lengths, state)).fx_per_nm.reshape(xa.shape)


def force_gradient(
    lengths: LinkLengths,
    x: ArrayLike,
    y: ArrayLike,
    mode: str = DEFAULT_MODE,
    step_m: float = SENSITIVITY_STEP_M,
) -> tuple[FloatArray, FloatArray]:
    """(dF/dx, dF/dy) of max-|F_x| per N·m, in N per N·m per metre, by central differences."""
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    pts_x = np.stack((xa + step_m, xa - step_m, xa, xa), axis=0)
    pts_y = np.stack((ya, ya, ya + step_m, ya - step_m), axis=0)
    f = max_fx_at(lengths, pts_x, pts_y, mode)
    return (f[0] - f[1]) / (2.0 * step_m), (f[2] - f[3]) / (2.0 * step_m)


def relative_sensitivity_per_m(
    lengths: LinkLengths,
    x: ArrayLike,
    y: ArrayLike,
    mode: str = DEFAULT_MODE,
    step_m: float = SENSITIVITY_STEP_M,
) -> FloatArray:
    """|grad F| / F at (x, y), per metre of foot error (multiply by 1e-3 for "per mm")."""
    gx, gy = force_gradient(lengths, x, y, mode, step_m)
    value = max_fx_at(lengths, x, y, mode)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(np.hypot(gx, gy) / value, dtype=np.float64)
