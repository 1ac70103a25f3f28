"""Stance search: the flat foot stroke of a given stride with the greatest mean pushing force."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchrig.errors import UnreachablePose
from benchrig.model.kinematics import DEFAULT_MODE, LegState, inverse_kinematics
from benchrig.model.lengths import LinkLengths
from benchrig.model.workspace import DEFAULT_RESOLUTION_M, WorkspaceGrid, workspace


@dataclass(frozen=True)
class Stance:
    """A horizontal stance segment at height ``y_m`` from ``x_start_m`` to ``x_end_m``.

    The foot travels from start to end (``direction`` -1: towards -x); ``mean_fx_per_nm`` is the
    mean of the max |F_x| per N·m over the grid points of the segment.
    """

    y_m: float
    x_start_m: float
    x_end_m: float
    stride_m: float
    mean_fx_per_nm: float
    min_fx_per_nm: float
    max_condition: float
    start: LegState

    @property
    def start_xy_m(self) -> tuple[float, float]:
        """Foot position at the start of the stance."""
        return self.x_start_m, self.y_m


def best_stance(
    lengths: LinkLengths,
    stride_m: float,
    resolution_m: float = DEFAULT_RESOLUTION_M,
    mode: str = DEFAULT_MODE,
    direction: int = -1,
    kappa_max: float | None = None,
    grid: WorkspaceGrid | None = None,
    clearance_m: float = 0.0,
) -> Stance:
    """The flat stance of length ``stride_m`` inside the usable workspace with the greatest mean
    max-|F_x| (per N·m), and its start pose; ``direction`` -1 sweeps the foot towards -x.

    ``kappa_max`` keeps every point of the stance at a Jacobian condition number at or below it:
    the force peaks at the workspace edge are singularities, unsuitable for a foot path.
    ``clearance_m`` keeps the band above the stance usable too, so a swing of that height fits.

    Raises ``UnreachablePose`` if no segment of that stride fits in the usable workspace.
    """
    if direction not in (-1, 1):
        raise ValueError(f"direction must be -1 or +1, got {direction!r}")
    grid = grid or workspace(lengths, resolution_m, mode)
    res = grid.resolution_m
    span = round(stride_m / res)
    if span < 1:
        raise UnreachablePose(f"stride {stride_m:g} m is shorter than one grid step ({res:g} m)")
    window = span + 1
    n_rows, n_cols = grid.usable.shape
    if window > n_cols:
        raise UnreachablePose(f"stride {stride_m:g} m is wider than the whole workspace")
    allowed = grid.usable
    if kappa_max is not None:
        with np.errstate(invalid="ignore"):
            allowed = allowed & (grid.condition <= kappa_max)
    lift = round(clearance_m / res)
    if lift > 0:
        band = allowed.copy()
        for k in range(1, lift + 1):
            band[:-k] &= allowed[k:]
            band[-k:] = False
        allowed = band
    fx = np.where(allowed, grid.max_fx_per_nm, 0.0)
    inside = allowed.astype(np.int64)
    zero = np.zeros((n_rows, 1))
    csum_in = np.concatenate((zero, np.cumsum(inside, axis=1)), axis=1)
    csum_fx = np.concatenate((zero, np.cumsum(fx, axis=1)), axis=1)
    count = csum_in[:, window:] - csum_in[:, :-window]
    total = csum_fx[:, window:] - csum_fx[:, :-window]
    mean = np.where(count == window, total / window, -np.inf)
    if not np.isfinite(mean).any():
        ceiling = "" if kappa_max is None else f" with condition number <= {kappa_max:g}"
        raise UnreachablePose(
            f"no flat stance of {stride_m * 1000:g} mm fits in the usable workspace{ceiling}"
        )
    row, col = np.unravel_index(int(np.argmax(mean)), mean.shape)
    x_left, x_right = float(grid.xs[col]), float(grid.xs[col + span])
    y = float(grid.ys[row])
    x_start, x_end = (x_right, x_left) if direction < 0 else (x_left, x_right)
    segment = grid.max_fx_per_nm[row, col : col + window]
    kappa = grid.condition[row, col : col + window]
    start = inverse_kinematics(lengths, x_start, y, grid.mode)
    return Stance(
        y,
        x_start,
        x_end,
        span * res,
        float(mean[row, col]),
        float(segment.min()),
        float(kappa.max()),
        start,
    )
