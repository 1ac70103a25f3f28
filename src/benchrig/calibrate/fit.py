"""The fit: nonlinear least squares of the samples, its covariance, intervals and correlations.

``scipy.optimize.least_squares`` (trust region, bounded: a torque constant > 0, friction >= 0)
with a selectable loss (``linear`` is least squares; ``soft_l1``, ``huber``, ``cauchy`` and
``arctan`` are robust to outlying samples, with the scale's per-reading uncertainty as their
scale).

The covariance accounts for readings that share an error: the readings of one pose at one
current level (``SampleSet.clusters``) are one force rounded by the same display step (and, on
a bench, seen through the same clamp), so their errors are alike. A variance component within
such clusters and one between them are estimated from the residuals (one-way analysis of
variance) and propagated through the Jacobian; taken as independent, the simulated bench's
0.1 kg display left the offsets' intervals covering the truth 86 % of the time instead of 95 %
(``tests/calibrate/test_fit_synthetic.py``). The intervals carry the scatter the data show, not
the one the rig states; 95 % intervals use Student's t on G - p degrees of freedom (G clusters;
n - p when the clusters do not differ).
A robust loss enters as its iteratively reweighted form (each reading weighted by the loss's
derivative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import optimize, stats

from benchrig.calibrate.identifiability import (
    LEVEL_STEP_A,
    POSE_STEP_RAD,
    Identifiability,
    UnidentifiableError,
    advice_needs,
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


def loss_weights(r: FloatArray, loss: str, scale: float) -> FloatArray:
    """Each reading's weight in the reweighted least squares of ``loss``: the derivative of
    the loss at z = (r/scale)² (scipy's definitions; 1 for plain least squares)."""
    z = (r / scale) ** 2
    if loss == "soft_l1":
        return np.asarray(1.0 / np.sqrt(1.0 + z))
    if loss == "huber":
        return np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    if loss == "cauchy":
        return np.asarray(1.0 / (1.0 + z))
    if loss == "arctan":
        return np.asarray(1.0 / (1.0 + z**2))
    return np.ones_like(r)


def cluster_covariance(
    jac: FloatArray, r: FloatArray, clusters: np.ndarray, n_parameters: int
) -> tuple[FloatArray, int]:
    """The parameters' covariance when the readings of a cluster share an error: a variance
    component within clusters (s_w², the readings' noise) and one between them (s_b², what the
    readings of one force share), estimated from the residuals as in a one-way analysis of
    variance, then propagated: (JᵀJ)⁻¹ Jᵀ (s_w² I + s_b² Z Zᵀ) J (JᵀJ)⁻¹. Also the degrees of
    freedom of the variance it rests on: G - p clusters when the clusters differ, n - p
    readings when they do not (s_b² = 0)."""
    n, p = jac.shape
    groups = int(clusters.max()) + 1
    sizes = np.bincount(clusters, minlength=groups).astype(np.float64)
    means = np.bincount(clusters, weights=r, minlength=groups) / np.maximum(sizes, 1.0)
    within = float(np.sum((r - means[clusters]) ** 2)) / max(n - groups, 1)
    between_ms = float(np.sum(sizes * means**2)) / max(groups - n_parameters, 1)
    between = max((between_ms - within) / float(np.mean(sizes)), 0.0) if n > groups else 0.0
    if n <= groups:  # one reading per cluster: every residual is its own
        within = float(np.sum(r**2)) / max(n - n_parameters, 1)
    sums = np.zeros((groups, p))
    np.add.at(sums, clusters, jac)
    bread = np.linalg.pinv(jac.T @ jac)
    meat = within * (jac.T @ jac) + between * (sums.T @ sums)
    dof = groups - n_parameters if between > 0.0 else n - n_parameters
    return np.asarray(bread @ meat @ bread), max(dof, 1)


def _bounds(free: tuple[Parameter, ...]) -> tuple[FloatArray, FloatArray]:
    lower = [
        1e-6 if p.quantity == "torque_constant" else (0.0 if p.quantity == "friction" else -np.inf)
        for p in free
    ]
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
    clusters = samples.clusters(LEVEL_STEP_A, POSE_STEP_RAD)
    if int(clusters.max()) + 1 <= len(free):
        raise UnidentifiableError(
            f"the logs hold {int(clusters.max()) + 1} distinct pose and current level(s), too few "
            f"for {len(free)} parameter(s): {advice_needs()}"
        )
    weights = np.sqrt(loss_weights(r, loss, max(u_reading, 1e-3)))
    covariance, dof = cluster_covariance(jac * weights[:, None], r * weights, clusters, len(free))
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
