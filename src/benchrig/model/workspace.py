"""Usable workspace on a grid, its area, and maps of force and conditioning over it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from benchrig.model.jacobian import condition_number, jacobian
from benchrig.model.kinematics import DEFAULT_MODE, FloatArray, LegState, inverse_kinematics
from benchrig.model.lengths import LINK_NAMES, LengthArrays, LinkLengths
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


def grid_axes(
    lengths: LinkLengths, resolution_m: float = DEFAULT_RESOLUTION_M
) -> tuple[FloatArray, FloatArray]:
    """The x and y axes of the workspace grid: multiples of ``resolution_m`` covering the box."""
    if not resolution_m > 0.0:
        raise ValueError(f"resolution must be > 0 m, got {resolution_m!r}")
    x_min, x_max, y_min, y_max = bounding_box(lengths)
    return _axis(x_min, x_max, resolution_m), _axis(y_min, y_max, resolution_m)


def usable_states(
    lengths: LinkLengths, resolution_m: float = DEFAULT_RESOLUTION_M, mode: str = DEFAULT_MODE
) -> tuple[FloatArray, FloatArray, LegState]:
    """Grid axes and the IK state at every grid point (NaN where unreachable)."""
    xs, ys = grid_axes(lengths, resolution_m)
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


#: Grid points evaluated in one vectorised call by ``workspaces`` (bounds its memory).
BATCH_POINTS = 400_000


def workspaces(
    geometries: Sequence[LinkLengths],
    resolution_m: float = DEFAULT_RESOLUTION_M,
    mode: str = DEFAULT_MODE,
    max_points: int = BATCH_POINTS,
) -> list[WorkspaceGrid]:
    """``workspace`` of many geometries, their grid points evaluated together (lengths as
    per-point arrays) in calls of at most ~``max_points`` points: the same numbers, bit for bit,
    with the Python overhead paid once per group instead of once per geometry."""
    axes = [grid_axes(g, resolution_m) for g in geometries]
    sizes = [xs.size * ys.size for xs, ys in axes]
    grids: list[WorkspaceGrid] = []
    start = 0
    while start < len(geometries):
        stop, total = start + 1, sizes[start]
        while stop < len(geometries) and total + sizes[stop] <= max_points:
            total += sizes[stop]
            stop += 1
        grids.extend(_group(geometries[start:stop], axes[start:stop], resolution_m, mode))
        start = stop
    return grids


def _group(
    geometries: Sequence[LinkLengths],
    axes: Sequence[tuple[FloatArray, FloatArray]],
    resolution_m: float,
    mode: str,
) -> list[WorkspaceGrid]:
    meshes = [np.meshgrid(xs, ys) for xs, ys in axes]
    counts = [gx.size for gx, _ in meshes]
    gx = np.concatenate([m[0].ravel() for m in meshes])
    gy = np.concatenate([m[1].ravel() for m in meshes])
    per_point = {
        link: np.repeat([getattr(g, link) for g in geometries], counts) for link in LINK_NAMES
    }
    state = inverse_kinematics(LengthArrays(**per_point).as_lengths(), gx, gy, mode)
    usable = state.usable
    inside = {link: values[usable] for link, values in per_point.items()}
    jac = jacobian(LengthArrays(**inside).as_lengths(), _subset(state, usable))
    forces = max_force_per_nm(jac)
    maps = {}
    for name, values in (
        ("fx", forces.fx_per_nm),
        ("fy", forces.fy_per_nm),
        ("kappa", condition_number(jac)),
    ):
        full = np.full(usable.shape, np.nan)
        full[usable] = values
        maps[name] = full
    out = []
    bounds = np.cumsum([0, *counts])
    for i, (geometry, (xs, ys)) in enumerate(zip(geometries, axes, strict=True)):
        cut = slice(bounds[i], bounds[i + 1])
        shape = (ys.size, xs.size)
        out.append(
            WorkspaceGrid(
                geometry,
                mode,
                resolution_m,
                xs,
                ys,
                usable[cut].reshape(shape),
                maps["fx"][cut].reshape(shape),
                maps["fy"][cut].reshape(shape),
                maps["kappa"][cut].reshape(shape),
            )
        )
    return out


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
