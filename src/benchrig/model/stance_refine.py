"""Continuous refinement of a grid stance, so the planned pose does not depend on the grid.

On a grid the stance's ends snap to grid columns; near the condition-number ceiling the mean
force changes by ~3 % per mm of end position, more than it changes along the ridge of near-equal
stances, so the grid picks a different pose at every resolution. Here the problem is solved in
continuous (x, y): for a height y the band rows [y, y + clearance] give the allowed run of x
(its ends found by bisection on the allowed predicate), the left end x0 is chosen in it by
golden-section search on the mean force (Simpson's rule along the stride), and y by golden-section
search around the best of the grid's candidate rows.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from benchrig.model.jacobian import condition_number, jacobian
from benchrig.model.kinematics import FloatArray, inverse_kinematics
from benchrig.model.lengths import LinkLengths
from benchrig.model.statics import force_map_matrix, fx_without_slip_per_nm, max_force_per_nm

#: Sampling step of the band rows and along them when looking for the allowed run.
ROW_STEP_M = 5e-4
#: Simpson nodes along the stride (odd).
QUAD_NODES = 321
#: Each refinement pass of a bracket samples this many interior points (a 16-fold shrink).
SECTIONS = 15
#: Passes of a boundary bracket: ROW_STEP_M / 16**7 ~ 2e-12 m.
BOUNDARY_PASSES = 7
#: Searches for a maximum stop at this bracket width.
ARG_TOL_M = 1e-7
#: The height search stops at this bracket width (the force changes < 1e-4 % over it).
HEIGHT_TOL_M = 1e-6
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class StanceProblem:
    """The stance search in continuous coordinates: stride, ceiling and swing clearance."""

    lengths: LinkLengths
    stride_m: float
    mode: str
    kappa_max: float
    clearance_m: float = 0.0
    friction: float | None = None
    """With a friction coefficient the force is F_x without slipping (the friction cone's edge,
    ``fx_without_slip_per_nm``) instead of the unconstrained max-|F_x|."""
    direction: int = -1
    _rows: dict[tuple[float, float, float, float], tuple[float, float] | None] = field(
        default_factory=dict, compare=False, repr=False
    )
    """The allowed run of each row found so far: (y, x_ref, x_lo, x_hi) -> its ends."""

    def evaluate(
        self, x: ArrayLike, y: ArrayLike
    ) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
        """(allowed, max-|F_x| per N·m, condition number) with the foot at (x, y)."""
        state = inverse_kinematics(
            self.lengths, np.asarray(x, float), np.asarray(y, float), self.mode
        )
        jac = jacobian(self.lengths, state)
        fx = max_force_per_nm(jac).fx_per_nm
        kappa = condition_number(jac)
        with np.errstate(invalid="ignore"):
            ok = state.usable & (kappa <= self.kappa_max) & np.isfinite(fx)
        return ok, fx, kappa

    def nodes(self, x_left: ArrayLike) -> FloatArray:
        """Quadrature nodes along the stride from each ``x_left``, shape (..., QUAD_NODES)."""
        frac = np.linspace(0.0, 1.0, QUAD_NODES)
        return np.asarray(x_left, float)[..., None] + self.stride_m * frac

    def mean_fx(self, x_left: ArrayLike, y: float) -> FloatArray:
        """Mean max-|F_x| per N·m along the stride from each ``x_left``.

        max-|F_x| = |r_A| + |r_D| (the first row of J^-T) has kinks where an entry changes sign;
        each entry is integrated as |its Simpson quadratic| per panel, exactly, so the kinks
        cost no accuracy (Simpson's rule itself where the entry keeps its sign).
        """
        xs = self.nodes(x_left)
        state = inverse_kinematics(self.lengths, xs, np.full_like(xs, y), self.mode)
        jac = jacobian(self.lengths, state)
        if self.friction is not None:
            return simpson_mean(fx_without_slip_per_nm(jac, self.friction, self.direction))
        row = force_map_matrix(jac)[..., 0, :]
        total = abs_simpson(row[..., 0]) + abs_simpson(row[..., 1])
        return np.asarray(total / (QUAD_NODES - 1), dtype=np.float64)

    def band_rows(self, y: float) -> FloatArray:
        """The rows whose allowed runs bound the stance at height y: y, the fixed rows of the
        swing band (multiples of ROW_STEP_M) and y + clearance."""
        if self.clearance_m <= 0.0:
            return np.array([y])
        top = y + self.clearance_m
        first, last = math.floor(y / ROW_STEP_M) + 1, math.ceil(top / ROW_STEP_M) - 1
        inner = np.arange(first, last + 1, dtype=float) * ROW_STEP_M
        return np.concatenate(([y], inner[(inner > y) & (inner < top)], [top]))

    def boundary(self, good: FloatArray, bad: FloatArray, ys: FloatArray) -> FloatArray:
        """The allowed/forbidden boundary between ``good`` and ``bad`` x on each row ``ys``,
        from the allowed side: multisection, SECTIONS points per pass, one model call a pass."""
        frac = np.arange(1, SECTIONS + 1) / (SECTIONS + 1)
        for _ in range(BOUNDARY_PASSES):
            xs = good[:, None] + (bad - good)[:, None] * frac
            ok, _, _ = self.evaluate(xs, np.broadcast_to(ys[:, None], xs.shape))
            # Points are ordered from good to bad: the last allowed one before the first
            # forbidden one brackets the boundary.
            first_bad = np.where(~ok, np.arange(SECTIONS), SECTIONS).min(axis=1)
            rows = np.arange(xs.shape[0])
            padded = np.concatenate((good[:, None], xs, bad[:, None]), axis=1)
            good, bad = padded[rows, first_bad], padded[rows, first_bad + 1]
        return good

    def run_bounds(
        self, ys: FloatArray, x_ref: float, x_lo: float, x_hi: float
    ) -> tuple[FloatArray, FloatArray] | None:
        """Ends of the allowed run containing ``x_ref`` on each row, clipped to [x_lo, x_hi];
        None if ``x_ref`` is not allowed on some row. Each row's ends are found once: the
        height search moves only a band's two edge rows, its inner rows stay."""
        keys = [(float(y), x_ref, x_lo, x_hi) for y in ys]
        missing = [i for i, key in enumerate(keys) if key not in self._rows]
        if missing:
            found = self._row_runs(ys[missing], x_ref, x_lo, x_hi)
            self._rows.update((keys[i], run) for i, run in zip(missing, found, strict=True))
        runs = [self._rows[key] for key in keys]
        if any(run is None for run in runs):
            return None
        return (
            np.array([run[0] for run in runs if run is not None]),
            np.array([run[1] for run in runs if run is not None]),
        )

    def _row_runs(
        self, ys: FloatArray, x_ref: float, x_lo: float, x_hi: float
    ) -> list[tuple[float, float] | None]:
        """``run_bounds`` of each row on its own (None where ``x_ref`` is not allowed)."""
        n = math.ceil((x_hi - x_lo) / ROW_STEP_M) + 1
        xs = np.linspace(x_lo, x_hi, n)
        ok, _, _ = self.evaluate(xs[None, :], ys[:, None])
        j_ref = int(np.clip(round((x_ref - x_lo) / (xs[1] - xs[0])), 0, n - 1))
        idx = np.arange(n)
        left_bad = np.where(~ok[:, : j_ref + 1], idx[: j_ref + 1], -1).max(axis=1)
        right_bad = np.where(~ok[:, j_ref:], idx[j_ref:], n).min(axis=1)
        li, ri = np.maximum(left_bad, 0), np.minimum(right_bad, n - 1)
        good = np.concatenate((xs[np.minimum(li + 1, n - 1)], xs[np.maximum(ri - 1, 0)]))
        bad = np.concatenate((xs[li], xs[ri]))
        ends = self.boundary(good, bad, np.concatenate((ys, ys)))
        a = np.where(left_bad < 0, x_lo, ends[: ys.size])
        b = np.where(right_bad >= n, x_hi, ends[ys.size :])
        return [
            (float(lo), float(hi)) if allowed else None
            for lo, hi, allowed in zip(a, b, ok[:, j_ref], strict=True)
        ]

    def best_left_end(
        self, y: float, x_ref: float, x0_min: float, x0_max: float
    ) -> tuple[float, float]:
        """The best left end x0 in [x0_min, x0_max] of a stance at height y and its mean force;
        (nan, -inf) if none fits."""
        bounds = self.run_bounds(self.band_rows(y), x_ref, x0_min, x0_max + self.stride_m)
        if bounds is None:
            return math.nan, -math.inf
        lo = max(float(bounds[0].max()), x0_min)
        hi = min(float(bounds[1].min()) - self.stride_m, x0_max)
        if lo > hi:
            return math.nan, -math.inf
        return multisection_max(lambda x: self.mean_fx(x, y), lo, hi)


def simpson_mean(g: FloatArray) -> FloatArray:
    """Mean of ``g`` over its last axis (an odd number of equally spaced nodes), Simpson's rule.

    The friction-limited force has kinks where the motor at its limit changes; they cost the
    rule an order of accuracy there, far below what the height and end searches resolve."""
    weights = np.ones(g.shape[-1])
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    return np.asarray((g @ weights) / (3.0 * (g.shape[-1] - 1)), dtype=np.float64)


def abs_simpson(g: FloatArray) -> FloatArray:
    """Integral of |g| over the last axis in units of the node spacing: per panel of three
    nodes, the exact integral of the absolute value of the interpolating quadratic."""
    g0, g1, g2 = g[..., 0:-2:2], g[..., 1:-1:2], g[..., 2::2]
    a = 0.5 * (g0 - 2.0 * g1 + g2)
    b = 0.5 * (-3.0 * g0 + 4.0 * g1 - g2)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(b * b - 4.0 * a * g0, 0.0))
        quad = np.abs(a) > 1e-12 * (np.abs(b) + np.abs(g0))
        r1 = np.where(quad, (-b - disc) / (2.0 * a), -g0 / b)
        r2 = np.where(quad, (-b + disc) / (2.0 * a), 2.0)
    # The roots inside the panel in order, those outside it (or none) moved to its end: two
    # values sorted by a minimum and a maximum (a NaN root, as sorting puts it last, is outside).
    first, second = _inside(np.fmin(r1, r2)), _inside(np.fmax(r1, r2))
    knots = (np.zeros_like(g0), np.minimum(first, second), np.maximum(first, second), 2.0)

    def integral(t: FloatArray | float) -> FloatArray:
        return np.asarray(g0 * t + b * t**2 / 2.0 + a * t**3 / 3.0, np.float64)

    values = [integral(t) for t in knots]
    pieces = np.stack([np.abs(hi - lo) for lo, hi in itertools.pairwise(values)], -1)
    return np.asarray(pieces.sum(axis=(-1, -2)), np.float64)


def _inside(root: FloatArray) -> FloatArray:
    """A root of a panel's quadratic if it lies inside the panel (0, 2), else its end 2."""
    return np.where((root > 0.0) & (root < 2.0), root, 2.0)


def multisection_max(
    f: Callable[[FloatArray], FloatArray], lo: float, hi: float, tol: float = ARG_TOL_M
) -> tuple[float, float]:
    """(argument, value) of the maximum of a vectorised ``f`` on [lo, hi]: sample SECTIONS + 2
    points, keep the best one's neighbours, repeat until the bracket is narrower than ``tol``."""
    best_x, best_f = lo, -math.inf
    while True:
        xs = np.linspace(lo, hi, SECTIONS + 2)
        values = f(xs)
        k = int(np.argmax(np.where(np.isnan(values), -np.inf, values)))
        if values[k] > best_f:
            best_x, best_f = float(xs[k]), float(values[k])
        if hi - lo <= tol:
            return best_x, best_f
        lo, hi = float(xs[max(k - 1, 0)]), float(xs[min(k + 1, SECTIONS + 1)])


def golden_max(f: Callable[[float], float], lo: float, hi: float, tol: float = ARG_TOL_M) -> float:
    """The argument of a maximum of ``f`` on [lo, hi] by golden-section search (f unimodal)."""
    a, b = lo, hi
    c, d = b - _INV_PHI * (b - a), a + _INV_PHI * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - _INV_PHI * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _INV_PHI * (b - a)
            fd = f(d)
    return c if fc >= fd else d


@dataclass(frozen=True)
class Candidate:
    """A grid row worth refining: its height, the grid's best left end, the grid step."""

    y_m: float
    x_left_m: float
    step_m: float


def refine(
    problem: StanceProblem, candidates: list[Candidate]
) -> tuple[float, float, float] | None:
    """(x_left, y, mean max-|F_x|) of the best continuous stance near the candidate rows, or None
    if none fits once the ends are exact."""
    best: tuple[float, float, float] | None = None
    best_candidate: Candidate | None = None
    for cand in candidates:
        x0, m = _row_best(problem, cand, cand.y_m)
        if math.isfinite(m) and (best is None or m > best[2]):
            best, best_candidate = (x0, cand.y_m, m), cand
    if best is None or best_candidate is None:
        return None
    cand = best_candidate
    rows: dict[float, tuple[float, float]] = {}  # each height searched once: the last is again

    def row(yy: float) -> tuple[float, float]:
        if yy not in rows:
            rows[yy] = _row_best(problem, cand, yy)
        return rows[yy]

    y = golden_max(
        lambda yy: row(yy)[1], cand.y_m - cand.step_m, cand.y_m + cand.step_m, tol=HEIGHT_TOL_M
    )
    x0, m = row(y)
    if math.isfinite(m) and m > best[2]:
        return x0, y, m
    return best


def _row_best(problem: StanceProblem, cand: Candidate, y: float) -> tuple[float, float]:
    reach = 2.0 * cand.step_m + 1e-3
    return problem.best_left_end(
        y, cand.x_left_m + 0.5 * problem.stride_m, cand.x_left_m - reach, cand.x_left_m + reach
    )
