"""Stance search: the flat foot stroke of a given stride with the greatest mean pushing force.

A grid search over the usable workspace finds the candidate rows; with a condition-number
ceiling the result is then refined in continuous coordinates (``stance_refine``) so that the
planned pose and its predicted force do not depend on the grid. The mean is the trapezoidal
(grid) or Simpson (refined) mean along the stride: both approximate the same integral.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from benchrig.errors import UnreachablePose
from benchrig.model.jacobian import jacobian
from benchrig.model.kinematics import DEFAULT_MODE, FloatArray, LegState, inverse_kinematics
from benchrig.model.lengths import LinkLengths
from benchrig.model.sensitivity import max_fx_at, relative_sensitivity_per_m
from benchrig.model.stance_refine import Candidate, StanceProblem, refine
from benchrig.model.statics import fx_without_slip_per_nm
from benchrig.model.workspace import DEFAULT_RESOLUTION_M, WorkspaceGrid, workspace

#: At most this many grid rows are refined (best upper bound first).
MAX_CANDIDATE_ROWS = 48


@dataclass(frozen=True)
class Stance:
    """A horizontal stance segment at height ``y_m`` from ``x_start_m`` to ``x_end_m``.

    The foot travels from start to end (``direction`` -1: towards -x); ``mean_fx_per_nm`` is the
    mean of the max |F_x| per N·m along the segment. ``start_fx_per_nm`` and ``end_fx_per_nm``
    are max |F_x| per N·m at its two ends, the sensitivities their relative change per mm of foot
    error (``benchrig.model.sensitivity``); ``refined`` says the ends are continuous, not grid
    points.
    """

    y_m: float
    x_start_m: float
    x_end_m: float
    stride_m: float
    mean_fx_per_nm: float
    min_fx_per_nm: float
    max_condition: float
    start: LegState
    start_fx_per_nm: float = math.nan
    end_fx_per_nm: float = math.nan
    start_sensitivity_per_mm: float = math.nan
    end_sensitivity_per_mm: float = math.nan
    refined: bool = False
    end: LegState | None = None

    @property
    def start_xy_m(self) -> tuple[float, float]:
        """Foot position at the start of the stance."""
        return self.x_start_m, self.y_m

    @property
    def end_xy_m(self) -> tuple[float, float]:
        """Foot position at the end of the stance (the other end)."""
        return self.x_end_m, self.y_m


@dataclass(frozen=True)
class _GridResult:
    mean: FloatArray  # (rows, windows): trapezoid mean, -inf where the window does not fit
    span: int
    window: int


def _allowed(grid: WorkspaceGrid, kappa_max: float | None, clearance_m: float) -> np.ndarray:
    allowed = grid.usable & np.isfinite(grid.max_fx_per_nm)  # exactly singular: no force
    if kappa_max is not None:
        with np.errstate(invalid="ignore"):
            allowed = allowed & (grid.condition <= kappa_max)
    lift = round(clearance_m / grid.resolution_m)
    if lift > 0:
        band = allowed.copy()
        for k in range(1, lift + 1):
            band[:-k] &= allowed[k:]
            band[-k:] = False
        allowed = band
    return np.asarray(allowed)


def _grid_search(
    grid: WorkspaceGrid,
    stride_m: float,
    kappa_max: float | None,
    clearance_m: float,
    force: FloatArray,
) -> _GridResult:
    res = grid.resolution_m
    span = round(stride_m / res)
    if span < 1:
        raise UnreachablePose(f"stride {stride_m:g} m is shorter than one grid step ({res:g} m)")
    window = span + 1
    n_rows, n_cols = grid.usable.shape
    if window > n_cols:
        raise UnreachablePose(f"stride {stride_m:g} m is wider than the whole workspace")
    allowed = _allowed(grid, kappa_max, clearance_m)
    fx = np.where(allowed, force, 0.0)
    zero = np.zeros((n_rows, 1))
    csum_in = np.concatenate((zero, np.cumsum(allowed.astype(np.int64), axis=1)), axis=1)
    csum_fx = np.concatenate((zero, np.cumsum(fx, axis=1)), axis=1)
    count = csum_in[:, window:] - csum_in[:, :-window]
    total = csum_fx[:, window:] - csum_fx[:, :-window]
    ends = 0.5 * (fx[:, : n_cols - span] + fx[:, span:])
    mean = np.where(count == window, (total - ends) / span, -np.inf)
    if not np.isfinite(mean).any():
        ceiling = "" if kappa_max is None else f" with condition number <= {kappa_max:g}"
        raise UnreachablePose(
            f"no flat stance of {stride_m * 1000:g} mm fits in the usable workspace{ceiling}"
        )
    return _GridResult(mean, span, window)


def _candidates(grid: WorkspaceGrid, found: _GridResult, force: FloatArray) -> list[Candidate]:
    """Grid rows whose mean could still beat the best row once the ends are exact: moving an end
    by one grid step changes the mean by at most step * max(F_end) / stride."""
    res, span = grid.resolution_m, found.span
    cols = np.argmax(found.mean, axis=1)
    rows = np.arange(found.mean.shape[0])
    best = found.mean[rows, cols]
    feasible = np.isfinite(best)
    rows, cols, best = rows[feasible], cols[feasible], best[feasible]
    f_ends = np.maximum(force[rows, cols], force[rows, cols + span])
    upper = best + 2.0 * res * f_ends / (span * res) + 1e-3 * best
    keep = upper >= best.max()
    order = np.argsort(-upper[keep], kind="stable")[:MAX_CANDIDATE_ROWS]
    return [
        Candidate(float(grid.ys[r]), float(grid.xs[c]), res)
        for r, c in zip(rows[keep][order], cols[keep][order], strict=True)
    ]


def best_stance(
    lengths: LinkLengths,
    stride_m: float,
    resolution_m: float = DEFAULT_RESOLUTION_M,
    mode: str = DEFAULT_MODE,
    direction: int = -1,
    kappa_max: float | None = None,
    grid: WorkspaceGrid | None = None,
    clearance_m: float = 0.0,
    refine_result: bool = True,
    friction: float | None = None,
) -> Stance:
    """The flat stance of length ``stride_m`` inside the usable workspace with the greatest mean
    max-|F_x| (per N·m), and its start pose; ``direction`` -1 sweeps the foot towards -x.

    ``kappa_max`` keeps every point of the stance at a Jacobian condition number at or below it:
    the force peaks at the workspace edge are singularities, unsuitable for a foot path.
    ``clearance_m`` keeps the band above the stance usable too, so a swing of that height fits.
    With a ceiling and ``refine_result`` the grid's best rows are refined in continuous
    coordinates (resolution-converged); without a ceiling the mean force diverges at the
    singular edge, the continuous problem has no maximum, and the grid result is returned.
    ``friction`` (mu of the foot on the ground) asks for the stance of a drag instead: the
    greatest mean F_x the foot can push without slipping, its force on the friction cone's edge
    (F_y = -F_N, F_x = mu F_N: ``benchrig.model.fx_without_slip_per_nm``), where the normal force
    the grip needs is paid for in torque too; ``mean_fx_per_nm`` is then that force.

    Raises ``UnreachablePose`` if no segment of that stride fits in the usable workspace.
    """
    if direction not in (-1, 1):
        raise ValueError(f"direction must be -1 or +1, got {direction!r}")
    grid = grid or workspace(lengths, resolution_m, mode)
    force = grid.max_fx_per_nm if friction is None else _cone_map(grid, friction, direction)
    found = _grid_search(grid, stride_m, kappa_max, clearance_m, force)
    row, col = np.unravel_index(int(np.argmax(found.mean)), found.mean.shape)
    x_left, y = float(grid.xs[col]), float(grid.ys[row])
    stride = found.span * grid.resolution_m
    refined = None
    if refine_result and kappa_max is not None:
        problem = StanceProblem(
            lengths, stride, grid.mode, kappa_max, clearance_m, friction, direction
        )
        refined = refine(problem, _candidates(grid, found, force))
    if refined is not None:
        x_left, y, _ = refined
        problem = StanceProblem(
            lengths, stride, grid.mode, kappa_max or math.inf, clearance_m, friction, direction
        )
        xs = problem.nodes(np.array(x_left))
        _, fx, kappa = problem.evaluate(xs, np.full_like(xs, y))
        if friction is not None:
            fx = _cone_force(lengths, grid.mode, xs, np.full_like(xs, y), friction, direction)
        mean = float(problem.mean_fx(np.array([x_left]), y)[0])
    else:
        fx = force[row, col : col + found.window]
        kappa = grid.condition[row, col : col + found.window]
        mean = float(found.mean[row, col])
    return _stance(lengths, grid.mode, direction, y, x_left, stride, mean, fx, kappa, refined)


def _cone_force(
    lengths: LinkLengths, mode: str, x: FloatArray, y: FloatArray, friction: float, direction: int
) -> FloatArray:
    """F_x without slipping per N·m with the foot at (x, y)."""
    state = inverse_kinematics(lengths, x, y, mode)
    return fx_without_slip_per_nm(jacobian(lengths, state), friction, direction)


def _cone_map(grid: WorkspaceGrid, friction: float, direction: int) -> FloatArray:
    """``fx_without_slip_per_nm`` over the grid (NaN outside the usable workspace)."""
    gx, gy = np.meshgrid(grid.xs, grid.ys)
    out = np.full(grid.usable.shape, np.nan)
    inside = grid.usable
    out[inside] = _cone_force(grid.lengths, grid.mode, gx[inside], gy[inside], friction, direction)
    return out


def _stance(
    lengths: LinkLengths,
    mode: str,
    direction: int,
    y: float,
    x_left: float,
    stride: float,
    mean: float,
    fx: FloatArray,
    kappa: FloatArray,
    refined: object,
) -> Stance:
    x_right = x_left + stride
    x_start, x_end = (x_right, x_left) if direction < 0 else (x_left, x_right)
    ends_x = np.array([x_start, x_end])
    ends_y = np.full(2, y)
    end_fx = max_fx_at(lengths, ends_x, ends_y, mode)
    sens = relative_sensitivity_per_m(lengths, ends_x, ends_y, mode) * 1e-3
    return Stance(
        y,
        x_start,
        x_end,
        stride,
        mean,
        float(np.min(fx)),
        float(np.max(kappa)),
        inverse_kinematics(lengths, x_start, y, mode),
        start_fx_per_nm=float(end_fx[0]),
        end_fx_per_nm=float(end_fx[1]),
        start_sensitivity_per_mm=float(sens[0]),
        end_sensitivity_per_mm=float(sens[1]),
        refined=refined is not None,
        end=inverse_kinematics(lengths, x_end, y, mode),
    )
