"""The model's prediction recomputed from what the motors reported: F = J^-T(q) tau.

q and tau come from the reported motor positions and currents through each motor's
``benchrig.model.MotorModel`` in the run's plan (q_link = offset + direction * q_motor,
tau_link = direction * k_t * I); the crane scale reads the cable tension
max(scale_sign * F_x, 0) (docs/architecture.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from benchrig.model import LinkLengths, MotorModel, foot_force_at_joints
from benchrig.model.kinematics import AssemblyBranch
from benchrig.plan import MOTORS
from benchrig.record.columns import Columns

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MotorSamples:
    """Paired motor states: for each state of A, the latest state of D at or before it."""

    time_ns: np.ndarray
    position_rad: dict[str, FloatArray]
    current_a: dict[str, FloatArray]

    def __len__(self) -> int:
        return len(self.time_ns)


@dataclass(frozen=True)
class Prediction:
    """Per paired state: link angles, link torques and the predicted forces."""

    q_rad: dict[str, FloatArray]
    tau_nm: dict[str, FloatArray]
    fx_n: FloatArray
    fy_n: FloatArray
    scale_n: FloatArray
    condition: FloatArray


def _columns(frame: Columns) -> tuple[np.ndarray, FloatArray, FloatArray]:
    return frame.log_time_ns, frame.floats("position_rad"), frame.floats("current_a")


def pair_states(
    frames: dict[str, Columns], start_ns: int | None = None, end_ns: int | None = None
) -> MotorSamples:
    """States of motor A inside [start_ns, end_ns], each with the latest state of D at or before
    it (or D's first state, if none is before); empty when either motor has no state."""
    t_a, p_a, i_a = _columns(frames["A"])
    t_d, p_d, i_d = _columns(frames["D"])
    lo = 0 if start_ns is None else int(np.searchsorted(t_a, start_ns, side="left"))
    hi = len(t_a) if end_ns is None else int(np.searchsorted(t_a, end_ns, side="right"))
    if hi <= lo or len(t_d) == 0:
        empty = np.empty(0)
        return MotorSamples(
            np.empty(0, dtype=np.int64), {"A": empty, "D": empty}, {"A": empty, "D": empty}
        )
    times = t_a[lo:hi]
    j = np.clip(np.searchsorted(t_d, times, side="right") - 1, 0, len(t_d) - 1)
    return MotorSamples(times, {"A": p_a[lo:hi], "D": p_d[j]}, {"A": i_a[lo:hi], "D": i_d[j]})


def states_at(frames: dict[str, Columns], times_ns: np.ndarray) -> MotorSamples:
    """The latest state of each motor at or before each of ``times_ns`` (the first if none)."""
    position: dict[str, FloatArray] = {}
    current: dict[str, FloatArray] = {}
    for motor in MOTORS:
        t, p, i = _columns(frames[motor])
        if len(t) == 0:
            nan = np.full(len(times_ns), np.nan)
            position[motor], current[motor] = nan, nan
            continue
        j = np.clip(np.searchsorted(t, times_ns, side="right") - 1, 0, len(t) - 1)
        position[motor], current[motor] = p[j], i[j]
    return MotorSamples(np.asarray(times_ns, dtype=np.int64), position, current)


def predict(
    lengths: LinkLengths,
    motors: Mapping[str, MotorModel],
    scale_sign: int,
    states: MotorSamples,
    branch: AssemblyBranch = "down",
    friction_nm: Mapping[str, float] | None = None,
) -> Prediction:
    """F = J^-T(q) tau for every paired state, and the scale reading it implies.

    ``friction_nm``: each joint's static friction (the rig's budget); a clamped foot at stall
    receives sign(tau) * max(|tau| - f, 0) of each motor's torque (``benchrig.model.uncertainty``).
    """
    q = {m: motors[m].link_angle(states.position_rad[m]) for m in MOTORS}
    tau = {m: motors[m].link_torque_nm(states.current_a[m]) for m in MOTORS}
    if friction_nm:
        tau = {
            m: np.sign(t) * np.maximum(np.abs(t) - friction_nm.get(m, 0.0), 0.0)
            for m, t in tau.items()
        }
    if len(states) == 0:
        empty = np.empty(0)
        return Prediction(q, tau, empty, empty, empty, empty)
    force = foot_force_at_joints(lengths, q["A"], q["D"], tau["A"], tau["D"], branch)
    fx, fy = force.fx_n, force.fy_n
    with np.errstate(invalid="ignore"):
        scale = np.where(np.isfinite(fx), np.maximum(scale_sign * fx, 0.0), np.nan)
    return Prediction(q, tau, fx, fy, scale, force.condition)


def largest_at(prediction: Prediction) -> slice | None:
    """Where its largest finite scale reading is (what a peak-hold display holds), as a slice
    of one state; None when it has no finite value."""
    finite = np.isfinite(prediction.scale_n)
    if not finite.any():
        return None
    i = int(np.argmax(np.where(finite, prediction.scale_n, -np.inf)))
    return slice(i, i + 1)


def largest(prediction: Prediction) -> Prediction:
    """The prediction at the state of its largest scale reading (what a peak-hold display
    holds); unchanged when it has no finite value."""
    pick = largest_at(prediction)
    if pick is None:
        return prediction
    return Prediction(
        {m: v[pick] for m, v in prediction.q_rad.items()},
        {m: v[pick] for m, v in prediction.tau_nm.items()},
        prediction.fx_n[pick],
        prediction.fy_n[pick],
        prediction.scale_n[pick],
        prediction.condition[pick],
    )
