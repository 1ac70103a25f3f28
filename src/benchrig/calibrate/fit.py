"""The fit: nonlinear least squares of the samples, its covariance, intervals and correlations.

``scipy.optimize.least_squares`` (trust region, bounded: a torque constant > 0, friction >= 0)
with a selectable loss (``linear`` is least squares; ``soft_l1``, ``huber``, ``cauchy`` and
``arctan`` are robust to outlying samples, with the scale's per-reading uncertainty as their
scale). The covariance is s² (JᵀJ)⁻¹ at the solution with s² the residual variance on n - p
degrees of freedom, so the intervals carry the scatter the data show, not only the one the rig
states; 95 % intervals use Student's t on n - p.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import optimize, stats

from benchrig.calibrate.identifiability import (
    Identifiability,
    assess,
    jacobian,
    require_identifiable,
)
from benchrig.calibrate.parameters import (
    BenchValues,
    FitRequest,
    FloatArray,
    Parameter,
    parameters,
    scales,
)
from benchrig.calibrate.residuals import Residuals
from benchrig.calibrate.samples import SampleSet

Loss = Literal["linear", "soft_l1", "huber", "cauchy", "arctan"]
LOSSES: tuple[str, ...] = ("linear", "soft_l1", "huber", "cauchy", "arctan")
#: Finite-difference step of the Jacobian, as a fraction of each parameter's scale.
_STEP_FRACTION = 1e-3


@dataclass(frozen=True)
class Fit:
    """A finished fit: the parameters with their standard uncertainties, 95 % intervals and
    correlation, the residuals and the bench's values at the solution."""

    free: tuple[Parameter, ...]
    theta: FloatArray
    covariance: FloatArray
    ci95: tuple[tuple[float, float], ...]
    correlation: FloatArray
    residuals_n: FloatArray
    predicted_n: FloatArray
    values: BenchValues
    dof: int
    identifiability: Identifiability
    loss: str

    @property
    def u(self) -> FloatArray:
        """Standard uncertainty of each parameter."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @property
    def residual_rms_n(self) -> float:
        """Root mean square of measured - predicted over the samples, N."""
        return float(math.sqrt(float(np.mean(self.residuals_n**2))))


def _bounds(free: tuple[Parameter, ...]) -> tuple[FloatArray, FloatArray]:
    lower = [1e-6 if p.quantity == "torque_constant" else (0.0 if p.quantity == "friction"
             else -np.inf) for p in free]
    return np.asarray(lower), np.full(len(free), np.inf)


def _inside(theta: FloatArray, lower: FloatArray, scale: FloatArray) -> FloatArray:
    """A start strictly inside the bounds (a rig friction of 0 is on its bound)."""
    return np.maximum(theta, np.where(np.isfinite(lower), lower + 0.01 * scale, -np.inf))


def fit(samples: SampleSet, request: FitRequest, start: BenchValues, loss: Loss = "linear") -> Fit:
    """Fit ``request``'s parameters to ``samples`` from the rig's values ``start``;
    ``UnidentifiableError`` (exit 2) when the samples cannot separate them."""
    free = parameters(request)
    scale = scales(free, start, samples.budget)
    residuals = Residuals(samples, start, free)
    lower, upper = _bounds(free)
    theta0 = _inside(start.vector(free), lower, scale)
    steps = scale * _STEP_FRACTION
    require_identifiable(assess(jacobian(residuals, theta0, steps), free), samples, len(free))
    u_reading = math.sqrt(
        samples.budget.scale_noise_n**2 + samples.budget.scale_display_step_n**2 / 12.0
    )
    result = optimize.least_squares(
        residuals,
        theta0,
        bounds=(lower, upper),
        x_scale=scale,
        loss=loss,
        f_scale=max(u_reading, 1e-3),
        method="trf",
        diff_step=_STEP_FRACTION * scale / np.maximum(np.abs(theta0), scale),
    )
    theta = np.asarray(result.x, dtype=np.float64)
    jac = jacobian(residuals, theta, steps)
    found = assess(jac, free)
    require_identifiable(found, samples, len(free))
    r = np.asarray(residuals(theta), dtype=np.float64)
    dof = len(r) - len(free)
    if loss == "linear":
        s2 = float(np.sum(r**2)) / dof
        weighted = jac
    else:  # the robust loss's modified Jacobian and cost (scipy's Gauss-Newton approximation)
        s2 = 2.0 * float(result.cost) / dof
        weighted = np.asarray(result.jac, dtype=np.float64)
    covariance = s2 * np.linalg.pinv(weighted.T @ weighted)
    u = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    t = float(stats.t.ppf(0.975, dof))
    # An interval stops at the parameter's physical bound (a friction >= 0, a torque constant > 0).
    ci = tuple(
        (max(float(v - t * e), float(lo)), float(v + t * e))
        for v, e, lo in zip(theta, u, lower, strict=True)
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(u, u)
    return Fit(
        free=free,
        theta=theta,
        covariance=covariance,
        ci95=ci,
        correlation=np.clip(correlation, -1.0, 1.0),
        residuals_n=r,
        predicted_n=residuals.measured_n - r,
        values=residuals.values(theta),
        dof=dof,
        identifiability=found,
        loss=loss,
    )
