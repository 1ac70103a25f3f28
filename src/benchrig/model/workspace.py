"""Usable workspace on a grid, its area, and maps of force and conditioning over it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from benchrig.model.jacobian import condition_number, jacobian
from benchrig.model.kinematics import DEFAULT_MODE, FloatArray, LegState, inverse_kinematics
from benchrig.model.lengths import LinkLengths
from benchrig.model.statics import max_force_per_nm

DEFAULT_RESOLUTION_M = 0.001


@dataclass(frozen=True)
class WorkspaceGrid:
    """The usable workspace of one geometry sampled on a square grid aligned to multiples of
    ``resolution_m``; maps hold NaN outside it. Arrays are indexed ``[row (y), column (x)]``."""

    lengths: LinkLengths
    mode: str
    resolution_m: float
    xs: FloatArray
    ys: FloatArray
    usable: NDArray[np.bool_]
    max_fx_per_nm: FloatArray
    max_fy_per_nm: FloatArray
    condition: FloatArray

    @property
    def area_m2(self) -> float:
        """Usable area: grid points inside times the cell area."""
        return float(np.count_nonzero(self.usable)) * self.resolution_m**2

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the grid, for plotting."""
        return float(self.xs[0]), float(self.xs[-1]), float(self.ys[0]), float(self.ys[-1])


def bounding_box(lengths: LinkLengths) -> tuple[float, float, float, float]:
    """A box (x_min, x_max, y_min, y_max) that holds every reachable foot position."""
    reach_d = lengths.D + lengths.foot_arm_m
    reach_a = lengths.A + lengths.B + lengths.E
    x_min = max(lengths.N - reach_d, -reach_a)
    x_max = min(lengths.N + reach_d, reach_a)
    # The usable filter puts the foot below both elbows, and an elbow is at most A (or D) high.
    y_max = min(lengths.A, lengths.D)
    y_min = -min(reach_d, reach_a)
    return x_min, x_max, y_min, y_max


def _axis(lo: float, hi: float, step: float) -> FloatArray:
    start, stop = int(np.floor(lo / step)), int(np.ceil(hi / step))
    return np.arange(start, stop + 1, dtype=np.float64) * step


def usable_states(
    lengths: LinkLengths, resolution_m: float = DEFAULT_RESOLUTION_M, mode: str = DEFAULT_MODE
) -> tuple[FloatArray, FloatArray, LegState]:
    """Grid axes and the IK state at every grid point (NaN where unreachable)."""
    if not resolution_m > 0.0:
        raise ValueError(f"resolution must be > 0 m, got {resolution_m!r}")
    x_min, x_max, y_min, y_max = bounding_box(lengths)
    xs, ys = _axis(x_min, x_max, resolution_m), _axis(y_min, y_max, resolution_m)
    gx, gy = np.meshgrid(xs, ys)
    return xs, ys, inverse_kinematics(lengths, gx, gy, mode)


def workspace(
    lengths: LinkLengths,
    resolution_m: float = DEFAULT_RESOLUTION_M,
    mode: str = DEFAULT_MODE,
    with_maps: bool = True,
) -> WorkspaceGrid:
    """The usable workspace (reachable in ``mode``, both elbows above the foot) and, with
    ``with_maps``, the max-|F_x|, max-|F_y| (N per N·m) and condition-number maps over it."""
    xs, ys, state = usable_states(lengths, resolution_m, mode)
    usable = state.usable
    shape = usable.shape
    fx = np.full(shape, np.nan)
    fy = np.full(shape, np.nan)
    kappa = np.full(shape, np.nan)
    if with_maps and usable.any():
        inside = _subset(state, usable)
        jac = jacobian(lengths, inside)
        forces = max_force_per_nm(jac)
        fx[usable], fy[usable] = forces.fx_per_nm, forces.fy_per_nm
        kappa[usable] = condition_number(jac)
    return WorkspaceGrid(lengths, mode, resolution_m, xs, ys, usable, fx, fy, kappa)


def _subset(state: LegState, mask: NDArray[np.bool_]) -> LegState:
    return LegState(
        q_a=state.q_a[mask],
        q_b=state.q_b[mask],
        q_c=state.q_c[mask],
        q_d=state.q_d[mask],
        elbow_b=state.elbow_b[mask],
        elbow_c=state.elbow_c[mask],
        knee_e=state.knee_e[mask],
        foot=state.foot[mask],
        reachable=state.reachable[mask],
    )


def workspace_area(
    lengths: LinkLengths, resolution_m: float = DEFAULT_RESOLUTION_M, mode: str = DEFAULT_MODE
) -> float:
    """Usable workspace area in m^2 on a grid of ``resolution_m``."""
    return workspace(lengths, resolution_m, mode, with_maps=False).area_m2
