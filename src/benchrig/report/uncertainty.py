"""Both uncertainties of a comparison, from the log alone: the prediction's (propagated through the
model from the reported motor states with the rig's budget in the plan) and the measurement's
(the repeat scatter with Student's t, the scale's display step and stated accuracy).

The prediction of a configuration is the mean over the motor states reported in its sampled
windows (``benchrig.report.predict``); its uncertainty comes from the same states through
``benchrig.model.uncertainty`` (linear or Monte Carlo, as the rig file chose). The states of a
hold differ by the replies' quantisation only, so a few of them, evenly spread, carry the
propagation (the mean moves by far less than its uncertainty): ``LINEAR_STATES_MAX`` for the
linear method, ``MONTE_CARLO_STATES_MAX`` for Monte Carlo, which evaluates each state for every
draw of every source (``benchmarks/bench_uncertainty.py``).
Ratios to the baseline are propagated jointly: a source shared by the configurations (a torque
constant common to both motors, the offsets, a link kept at its length) is one draw in all.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from benchrig.model import (
    ConfigurationState,
    LinkLengths,
    Measured,
    MotorModel,
    MotorReading,
    Propagated,
    measurement_uncertainty,
    propagate,
    ratio_uncertainties,
)
from benchrig.model.kinematics import AssemblyBranch
from benchrig.model.uncertainty import student_t95
from benchrig.plan import MOTORS, PlannedPose, PlanUncertainty, RampCurrentStep, planned_state
from benchrig.report.predict import MotorSamples

#: The most motor states a configuration's propagation evaluates (evenly spread over them).
LINEAR_STATES_MAX = 48
MONTE_CARLO_STATES_MAX = 4


def states_max(budget: PlanUncertainty) -> int:
    """How many motor states the propagation of ``budget``'s method evaluates at most."""
    return LINEAR_STATES_MAX if budget.method == "linear" else MONTE_CARLO_STATES_MAX


def _joined(samples: Sequence[MotorSamples]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    position = {m: np.concatenate([s.position_rad[m] for s in samples]) for m in MOTORS}
    current = {m: np.concatenate([s.current_a[m] for s in samples]) for m in MOTORS}
    return position, current


def configuration_state(
    name: str,
    lengths: LinkLengths,
    motors: Mapping[str, MotorModel],
    scale_sign: int,
    branch: AssemblyBranch,
    samples: Sequence[MotorSamples],
    max_states: int = LINEAR_STATES_MAX,
) -> ConfigurationState | None:
    """The reported states of a configuration's windows as the propagation's input, at most
    ``max_states`` of them evenly spread (None: no finite state)."""
    if not samples:
        return None
    position, current = _joined(samples)
    finite = np.ones(len(position["A"]), dtype=bool)
    for m in MOTORS:
        finite &= np.isfinite(position[m]) & np.isfinite(current[m])
    index = np.flatnonzero(finite)
    if index.size == 0:
        return None
    if index.size > max_states:
        index = index[np.linspace(0, index.size - 1, max_states).round().astype(int)]
    readings = {
        m: MotorReading(
            position_rad=position[m][index],
            current_a=current[m][index],
            offset_rad=motors[m].calibration.offset_rad,
            direction=motors[m].calibration.direction,
            torque_constant_nm_per_a=motors[m].torque_constant_nm_per_a,
        )
        for m in MOTORS
    }
    return ConfigurationState(name, lengths, readings, float(scale_sign), branch)


def prediction_uncertainty(state: ConfigurationState, budget: PlanUncertainty) -> Propagated:
    """The prediction's standard uncertainty and its budget, by the rig's method."""
    return propagate(state, budget.budget(), method=budget.method)


def measured_uncertainty(values_n: Sequence[float], budget: PlanUncertainty) -> Measured | None:
    """The uncertainty of the mean of the repeat means: s/√n (Type A), the display step d/√12
    and the stated accuracy a/√3; expanded with Student's t at the Welch-Satterthwaite degrees
    of freedom, never below the prediction's k (a few repeats need more than k = 2)."""
    finite = [v for v in values_n if np.isfinite(v)]
    if not finite:
        return None
    found = measurement_uncertainty(
        finite,
        display_step_n=budget.scale_display_step_n,
        accuracy_n=budget.scale_accuracy_n,
        noise_n=budget.scale_noise_n,
        k=None,
    )
    # GUM truncates the degrees of freedom to an integer; displayed readings often give an
    # integer exactly (e.g. 32), which floating point lands either side of: round first.
    dof = round(found.dof, 9) if math.isfinite(found.dof) else found.dof
    return dataclasses.replace(found, dof=dof, k=max(student_t95(dof), budget.k))


def ratios_of(
    states: Sequence[ConfigurationState], reference: str, budget: PlanUncertainty
) -> dict[str, Propagated]:
    """Each configuration's prediction over the reference's with the ratio's uncertainty
    (every shared source drawn once); empty when the reference has no state."""
    if reference not in {s.name for s in states} or len(states) < 2:
        return {}
    return ratio_uncertainties(states, reference, budget.budget(), method=budget.method)


def other_end_state(
    name: str,
    lengths: LinkLengths,
    pose: PlannedPose | None,
    ramps: Sequence[RampCurrentStep],
    motors: Mapping[str, MotorModel],
    scale_sign: int,
) -> ConfigurationState | None:
    """The planned state at the other end of the stance the pose starts: the first loaded
    ramp's currents there, as the planner recorded them (None: no stance or no ramp)."""
    if pose is None or pose.stance is None:
        return None
    ramp = next((r for r in ramps if r.params.other_end is not None), None)
    if ramp is None or ramp.params.other_end is None:
        return None
    end = ramp.params.other_end
    if end.current_a is None:
        return None
    return planned_state(name, lengths, end.foot_m, pose.mode, end.current_a, motors, scale_sign)
