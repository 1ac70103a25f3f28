"""The residual model: each kept scale sample against the model at the reported motor states.

The prediction is the report's (``benchrig.report.predict.predict``): F = J^-T(q) tau with
q and tau from the reported shaft angles and currents through each motor's calibration and
torque constant, each joint's static friction taken off its torque at stall, and the scale
reading max(scale_sign * F_x, 0). Only the bench's values change between evaluations.
"""

from __future__ import annotations

import numpy as np

from benchrig.calibrate.parameters import BenchValues, FloatArray, Parameter
from benchrig.calibrate.samples import SampleGroup, SampleSet
from benchrig.report.predict import MotorSamples, predict


def _states(group: SampleGroup) -> MotorSamples:
    return MotorSamples(np.zeros(len(group), dtype=np.int64), group.position_rad, group.current_a)


def predicted_n(samples: SampleSet, values: BenchValues) -> FloatArray:
    """The predicted scale force of every sample (group after group, as ``measured_n``)."""
    motors = values.motor_models()
    parts = [
        predict(
            g.lengths, motors, samples.scale_sign, _states(g), g.branch, values.friction_nm
        ).scale_n
        for g in samples.groups
    ]
    return np.concatenate(parts) if parts else np.empty(0)


class Residuals:
    """measured - predicted of every sample as a function of the free parameters."""

    def __init__(self, samples: SampleSet, start: BenchValues, free: tuple[Parameter, ...]) -> None:
        self.samples = samples
        self.start = start
        self.free = free
        self.measured_n = samples.measured_n()

    def values(self, theta: FloatArray) -> BenchValues:
        """The bench's values at ``theta``."""
        return self.start.with_vector(self.free, np.asarray(theta, dtype=np.float64))

    def predicted_n(self, theta: FloatArray) -> FloatArray:
        """The predicted scale forces at ``theta``."""
        return predicted_n(self.samples, self.values(theta))

    def __call__(self, theta: FloatArray) -> FloatArray:
        predicted = self.predicted_n(theta)
        # A pose that cannot assemble at these offsets is as far off as its measurement.
        return np.where(np.isfinite(predicted), self.measured_n - predicted, self.measured_n)
