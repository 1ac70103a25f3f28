"""One motor as the model sees it: shaft angle to link angle, and phase current to link torque.

    q_link   = offset_rad + direction * q_motor      (direction +1 or -1)
    tau_link = direction * k_t * I                    (k_t in N·m/A, I the motor's phase current)

The planner, the runner, the simulated bench, the report and the views all turn motor readings
into link quantities (and back) through these two classes; nothing else writes the formulas.
Scalars and NumPy arrays alike. For direction = +-1 its own inverse, so one sign flip serves
both ways for angles, speeds, torques and currents.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from benchrig.errors import CalibrationError

#: A scalar or an array of them: every method gives back what it was given.
Value = TypeVar("Value", float, NDArray[np.float64])

Direction = Literal[-1, 1]


@dataclass(frozen=True)
class Calibration:
    """Motor shaft angle <-> link angle of one motor: ``q_link = offset_rad + direction * q``."""

    offset_rad: float
    direction: Direction = 1

    def __post_init__(self) -> None:
        if self.direction not in (-1, 1):
            raise CalibrationError(
                f"calibration direction must be +1 or -1, got {self.direction!r}"
            )
        if not math.isfinite(self.offset_rad):
            raise CalibrationError(
                f"calibration offset must be a finite angle in rad, got {self.offset_rad!r}"
            )
        object.__setattr__(self, "direction", int(self.direction))
        object.__setattr__(self, "offset_rad", float(self.offset_rad))

    def link_angle(self, motor_rad: Value) -> Value:
        """Link angle (rad) of a motor shaft angle (rad)."""
        return self.offset_rad + self.direction * motor_rad

    def motor_position(self, link_rad: Value) -> Value:
        """Motor shaft angle (rad) of a link angle (rad)."""
        return self.direction * (link_rad - self.offset_rad)

    def to_link(self, motor_value: Value) -> Value:
        """A motor-frame speed, torque or current in the link frame (the sign flip)."""
        return self.direction * motor_value

    def to_motor(self, link_value: Value) -> Value:
        """A link-frame speed, torque or current in the motor frame (the same sign flip)."""
        return self.direction * link_value

    def at_zero(self, motor_rad: float) -> Calibration:
        """The calibration after the motor's encoder zero is moved to ``motor_rad`` (the link
        does not move, so its angle at the new zero is the old reading's)."""
        return Calibration(self.link_angle(motor_rad), self.direction)


@dataclass(frozen=True)
class MotorModel:
    """One driven joint: its calibration and torque constant; the one torque model of benchrig.

    ``tau_link = direction * k_t * I``: the torque the motor puts on its link for phase current
    ``I`` (the AK60-6 reports current, and its MIT torque field is ``k_t * I``).
    """

    calibration: Calibration
    torque_constant_nm_per_a: float

    def __post_init__(self) -> None:
        kt = self.torque_constant_nm_per_a
        if not (math.isfinite(kt) and kt > 0.0):
            raise CalibrationError(f"torque constant must be > 0 N·m/A, got {kt!r}")

    def motor_torque_nm(self, current_a: Value) -> Value:
        """Shaft torque (motor frame, N·m) of a phase current (A)."""
        return self.torque_constant_nm_per_a * current_a

    def current_a(self, motor_torque_nm: Value) -> Value:
        """Phase current (A) of a shaft torque (motor frame, N·m)."""
        return motor_torque_nm / self.torque_constant_nm_per_a

    def link_torque_nm(self, current_a: Value) -> Value:
        """Torque on the link (link frame, N·m) of a phase current (A): direction * k_t * I."""
        return self.calibration.to_link(self.motor_torque_nm(current_a))

    def link_angle(self, motor_rad: Value) -> Value:
        """Link angle (rad) of a motor shaft angle (rad)."""
        return self.calibration.link_angle(motor_rad)


__all__ = ["Calibration", "Direction", "MotorModel", "Value"]
