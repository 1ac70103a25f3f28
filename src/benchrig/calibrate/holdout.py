"""Does the calibration generalise? Fit without a configuration, predict it, give its E_n.

The held-out configuration's measured value is the mean of its kept samples, its prediction the
mean of the model at the same motor states with the values fitted on the other configurations.
E_n = (measured - predicted) / √(U_m² + U_p²), k = 2 on both sides (ISO/IEC 17043): U_m from
the scale (one reading's noise over √n, the display step d/√12 and the stated accuracy a/√3,
taken as common to every reading), U_p from the fit's covariance propagated to the mean
prediction (the parameters' correlations kept) combined with the rig's sources the fit did not
touch (link lengths, and any quantity left unfitted), propagated by ``benchrig.model``. The same
configuration judged with the rig's own values and whole budget is given beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from benchrig.calibrate.fit import Fit, Loss, fit
from benchrig.calibrate.identifiability import jacobian
from benchrig.calibrate.parameters import BenchValues, FitRequest, Quantity, scales
from benchrig.calibrate.residuals import predicted_n
from benchrig.calibrate.samples import SampleGroup, SampleSet
from benchrig.errors import InputError
from benchrig.model import (
    ConfigurationState,
    MotorReading,
    PredictionUncertainties,
    propagate,
)
from benchrig.model.uncertainty import COVERAGE_K
from benchrig.plan import MOTORS, PlanUncertainty


@dataclass(frozen=True)
class Holdout:
    """One held-out configuration: measured, predicted by the fit without it, and by the rig."""

    configuration: str
    samples: int
    measured_n: float
    predicted_n: float
    en: float
    u_measured_n: float
    u_predicted_n: float
    predicted_rig_n: float
    en_rig: float
    fit: Fit


def measured_u_n(samples: SampleSet) -> float:
    """Standard uncertainty of the mean of ``samples``' readings, from the scale's budget."""
    budget, n = samples.budget, len(samples)
    return math.sqrt(
        budget.scale_noise_n**2 / n
        + budget.scale_display_step_n**2 / 12.0
        + budget.scale_accuracy_n**2 / 3.0
    )


def _state(group: SampleGroup, values: BenchValues, sign: int) -> ConfigurationState:
    readings = {
        m: MotorReading(
            group.position_rad[m],
            group.current_a[m],
            values.calibration[m].offset_rad,
            values.calibration[m].direction,
            values.torque_constant_nm_per_a[m],
        )
        for m in MOTORS
    }
    return ConfigurationState(
        group.configuration, group.lengths, readings, float(sign), group.branch
    )


def _untouched(
    budget: PlanUncertainty, values: BenchValues, fitted: tuple[Quantity, ...]
) -> PredictionUncertainties:
    """The rig's budget with the fitted quantities' uncertainties taken out (the fit's
    covariance carries them) and the friction at ``values``."""
    full = budget.budget()
    return PredictionUncertainties(
        link_length_m=full.link_length_m,
        offset_rad=0.0 if "offset" in fitted else full.offset_rad,
        torque_constant_rel=0.0 if "torque_constant" in fitted else full.torque_constant_rel,
        torque_constant_common=full.torque_constant_common,
        friction_nm=dict(values.friction_nm),
        friction_u_nm=0.0 if "friction" in fitted else full.friction_u_nm,
    )


def propagated_u_n(
    samples: SampleSet, values: BenchValues, budget: PredictionUncertainties
) -> float:
    """The uncertainty of the mean prediction over ``samples`` from ``budget``'s sources: each
    group propagated by ``benchrig.model`` and, the sources being the same bench's, summed with
    the groups' weights (fully correlated)."""
    n = len(samples)
    total = 0.0
    for g in samples.groups:
        found = propagate(_state(g, values, samples.scale_sign), budget, method="linear")
        total += found.u_n * len(g) / n
    return total


def _fit_u_n(held: SampleSet, found: Fit, start: BenchValues) -> float:
    """The fit's parameter covariance propagated to the mean prediction of ``held``."""

    def mean(theta: np.ndarray) -> np.ndarray:
        values = start.with_vector(found.free, theta)
        return np.asarray([float(np.nanmean(predicted_n(held, values)))])

    steps = scales(found.free, start, held.budget) * 1e-3
    gradient = jacobian(mean, found.theta, steps)[0]
    return math.sqrt(max(float(gradient @ found.covariance @ gradient), 0.0))


def _en(measured: float, predicted: float, u_m: float, u_p: float) -> float:
    return (measured - predicted) / (COVERAGE_K * math.hypot(u_m, u_p))


def holdout(
    samples: SampleSet,
    request: FitRequest,
    start: BenchValues,
    configuration: str,
    loss: Loss = "linear",
) -> Holdout:
    """Fit ``request`` without ``configuration``, then judge ``configuration`` with that fit
    (``InputError`` when the logs have no sample of it; ``UnidentifiableError`` when the
    others cannot separate the parameters)."""
    if configuration not in samples.configurations:
        raise InputError(
            f"--holdout {configuration!r}: the logs have no kept sample of that configuration; "
            f"they have {', '.join(samples.configurations)}"
        )
    held = samples.only(configuration)
    found = fit(samples.without(configuration), request, start, loss)
    measured = float(np.mean(held.measured_n()))
    u_m = measured_u_n(held)
    predicted = float(np.nanmean(predicted_n(held, found.values)))
    u_rest = propagated_u_n(
        held, found.values, _untouched(samples.budget, found.values, request.quantities)
    )
    u_p = math.hypot(_fit_u_n(held, found, start), u_rest)
    rig_predicted = float(np.nanmean(predicted_n(held, start)))
    u_rig = propagated_u_n(held, start, samples.budget.budget())
    return Holdout(
        configuration=configuration,
        samples=len(held),
        measured_n=measured,
        predicted_n=predicted,
        en=_en(measured, predicted, u_m, u_p),
        u_measured_n=u_m,
        u_predicted_n=u_p,
        predicted_rig_n=rig_predicted,
        en_rig=_en(measured, rig_predicted, u_m, u_rig),
        fit=found,
    )
