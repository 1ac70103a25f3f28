"""Pydantic field types for quantities with units: ``Length`` accepts ``15 cm`` or ``0.15``."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict

from benchrig.units import parse_quantity, parse_weight


class QuantityParser:
    """Parses a quantity of one ``dimension`` (a unit of ``benchrig.units``, or a bare SI
    number); other types are left for pydantic to report. The file schema reads ``dimension``."""

    def __init__(self, dimension: str) -> None:
        self.dimension = dimension

    def __call__(self, value: Any) -> Any:
        if isinstance(value, str | int | float):
            if self.dimension == "weight":
                return parse_weight(value)
            return parse_quantity(value, self.dimension)
        return value  # let pydantic report the wrong type


def _quantity(dimension: str) -> BeforeValidator:
    return BeforeValidator(QuantityParser(dimension))


Length = Annotated[float, _quantity("length")]
Duration = Annotated[float, _quantity("time")]
Current = Annotated[float, _quantity("current")]
Torque = Annotated[float, _quantity("torque")]
Force = Annotated[float, _quantity("force")]
Angle = Annotated[float, _quantity("angle")]
Velocity = Annotated[float, _quantity("velocity")]
AngularVelocity = Annotated[float, _quantity("angular_velocity")]
Frequency = Annotated[float, _quantity("frequency")]
Temperature = Annotated[float, _quantity("temperature")]
Ratio = Annotated[float, _quantity("ratio")]
TorqueConstant = Annotated[float, _quantity("torque_constant")]
Stiffness = Annotated[float, _quantity("stiffness")]
Mass = Annotated[float, _quantity("mass")]
Voltage = Annotated[float, _quantity("voltage")]
Resistance = Annotated[float, _quantity("resistance")]
Power = Annotated[float, _quantity("power")]


#: A force that may be written as a scale reading in mass units (``0.1 kg`` -> 0.98 N).
Weight = Annotated[float, _quantity("weight")]


class StrictModel(BaseModel):
    """Base of every file schema: unknown keys refused, values immutable once loaded."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)
