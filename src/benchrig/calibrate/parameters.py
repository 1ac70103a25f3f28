"""The bench's parameters a calibration can fit, by the names scripts read, and their values.

``torque_constant_nm_per_a`` (one for both motors, or ``.A``/``.D``), ``friction_nm`` (one for
both joints, or ``.A``/``.D``: each joint's static friction at stall) and ``offset_rad.A``,
``offset_rad.D`` (each motor's calibration offset, absolute: ``q_link = offset + direction *
q_motor``). Every parameter not fitted keeps the rig's value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from benchrig.model import Calibration, MotorModel
from benchrig.plan import MOTORS, PlanUncertainty

Quantity = Literal["torque_constant", "friction", "offset"]
QUANTITIES: tuple[Quantity, ...] = ("torque_constant", "friction", "offset")
#: The JSON name and unit of each quantity.
NAMES: dict[Quantity, tuple[str, str]] = {
    "torque_constant": ("torque_constant_nm_per_a", "N·m/A"),
    "friction": ("friction_nm", "N·m"),
    "offset": ("offset_rad", "rad"),
}
#: Where the rig states no uncertainty of its friction: the scale a friction is sought on, N·m.
FRICTION_SCALE_NM = 0.01


@dataclass(frozen=True)
class FitRequest:
    """What to fit: the quantities (default: torque constant and friction) and whether the
    torque constant and friction are one per motor (``per_motor``) or common to both."""

    quantities: tuple[Quantity, ...] = ("torque_constant", "friction")
    per_motor: bool = False


@dataclass(frozen=True)
class Parameter:
    """One free parameter: its name, unit, the quantity and the motors it sets."""

    name: str
    unit: str
    quantity: Quantity
    motors: tuple[str, ...]


def parameters(request: FitRequest) -> tuple[Parameter, ...]:
    """The free parameters of a request, in a fixed order (torque constant, friction, offsets)."""
    out: list[Parameter] = []
    for quantity in QUANTITIES:
        if quantity not in request.quantities:
            continue
        name, unit = NAMES[quantity]
        if quantity == "offset" or request.per_motor:
            out.extend(Parameter(f"{name}.{m}", unit, quantity, (m,)) for m in MOTORS)
        else:
            out.append(Parameter(name, unit, quantity, MOTORS))
    return tuple(out)


FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BenchValues:
    """Every motor's torque constant, friction and calibration: the rig's, or a fit's."""

    torque_constant_nm_per_a: dict[str, float]
    friction_nm: dict[str, float]
    calibration: dict[str, Calibration]

    @classmethod
    def of_rig(cls, motors: Mapping[str, MotorModel], budget: PlanUncertainty) -> BenchValues:
        """The values a rig states: its motors and the friction of its uncertainty block."""
        return cls(
            {m: motors[m].torque_constant_nm_per_a for m in MOTORS},
            {m: float(budget.friction_nm[m]) for m in MOTORS},
            {m: motors[m].calibration for m in MOTORS},
        )

    def get(self, parameter: Parameter) -> float:
        """The value of a parameter (the first of its motors: a common one is the same)."""
        return self._value(parameter.quantity, parameter.motors[0])

    def vector(self, free: tuple[Parameter, ...]) -> FloatArray:
        """The free parameters' values, in order (a common torque constant starts at the
        mean of the motors')."""
        out = []
        for p in free:
            values = [self._value(p.quantity, m) for m in p.motors]
            out.append(math.fsum(values) / len(values))
        return np.asarray(out, dtype=np.float64)

    def _value(self, quantity: Quantity, motor: str) -> float:
        if quantity == "torque_constant":
            return self.torque_constant_nm_per_a[motor]
        if quantity == "friction":
            return self.friction_nm[motor]
        return self.calibration[motor].offset_rad

    def with_vector(self, free: tuple[Parameter, ...], theta: FloatArray) -> BenchValues:
        """These values with the free parameters set to ``theta``."""
        kt, friction = dict(self.torque_constant_nm_per_a), dict(self.friction_nm)
        calibration = dict(self.calibration)
        for p, value in zip(free, theta.tolist(), strict=True):
            for m in p.motors:
                if p.quantity == "torque_constant":
                    kt[m] = value
                elif p.quantity == "friction":
                    friction[m] = value
                else:
                    calibration[m] = Calibration(value, calibration[m].direction)
        return BenchValues(kt, friction, calibration)

    def motor_models(self) -> dict[str, MotorModel]:
        """The motors as the model evaluates them (a torque constant is kept > 0)."""
        return {
            m: MotorModel(self.calibration[m], max(self.torque_constant_nm_per_a[m], 1e-9))
            for m in MOTORS
        }


def scales(free: tuple[Parameter, ...], rig: BenchValues, budget: PlanUncertainty) -> FloatArray:
    """Each parameter's natural scale: the rig's standard uncertainty of it (the torque
    constant's relative one times its value; friction at least ``FRICTION_SCALE_NM``)."""
    out = []
    for p in free:
        m = p.motors[0]
        if p.quantity == "torque_constant":
            value = budget.torque_constant_rel[m] * rig.torque_constant_nm_per_a[m]
            out.append(value if value > 0 else 0.05 * rig.torque_constant_nm_per_a[m])
        elif p.quantity == "friction":
            out.append(max(budget.friction_u_nm[m], FRICTION_SCALE_NM))
        else:
            out.append(budget.offset_rad[m] if budget.offset_rad[m] > 0 else math.radians(0.5))
    return np.asarray(out, dtype=np.float64)
