"""The rig file's ``uncertainty:`` block (what the bench knows of its own errors) and ``supply:``.

Every value is a standard uncertainty (one standard deviation) unless its name says otherwise,
and every entry may be left out (its default applies)::

    uncertainty:
      method: linear               # or monte-carlo (GUM Supplement 1); linear is GUM's
      link_length: 1 mm            # every link, or per link: {B: 2 mm, C: 2 mm} (others 1 mm)
      calibration_offset: 0.5 deg  # every motor, or per motor: {A: 0.3 deg, D: 0.5 deg}
      torque_constant: 5 %         # one error common to both motors; per motor {A: 3 %, D: 4 %}
                                   #   makes them independent (they no longer cancel in ratios)
      friction: {value: 0.02 N·m, u: 0.01 N·m}   # each joint's static friction ± u, or per motor
      scale: {noise: 0.3 N, accuracy: 0.2 kg}    # one reading's noise (standard); the stated
                                   #   accuracy ± a (rectangular, u = a/√3); the display step is
                                   #   the scale's ``resolution`` (u = d/√12)

A per-item mapping names only the items it changes; the others keep the default. ``benchrig
calibrate`` writes fitted values into the motors and their uncertainties here, per motor.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field

from benchrig.model import LINK_NAMES
from benchrig.model.uncertainty import DEFAULT_OFFSET_U_RAD
from benchrig.plan import MOTORS, PlanSupply, PlanUncertainty
from benchrig.plan.uncertainty import DEFAULT_LINK_U_M, DEFAULT_TORQUE_CONSTANT_U_REL
from benchrig.protocol.quantities import (
    Angle,
    Current,
    Length,
    Power,
    Ratio,
    Resistance,
    StrictModel,
    Torque,
    Voltage,
    Weight,
)
from benchrig.units import parse_quantity

#: AK60-6 figures of the supply's power balance (assumed; not in the CubeMars manual's tables):
#: phase resistance of a 60 mm, KV80 gimbal-type motor; the manual's standby draw (<= 50 mA at
#: its rated 48 V, so <= 2.4 W per driver).
DEFAULT_PHASE_RESISTANCE_OHM = 0.3
DEFAULT_QUIESCENT_W = 2.4

PerItem = float | dict[str, float]


def _per_item(dimension: str, keys: tuple[str, ...], what: str) -> Callable[[Any], Any]:
    """A before-validator: one quantity for every item, or a mapping item -> quantity."""

    def parse(value: Any) -> Any:
        if isinstance(value, dict):
            unknown = [k for k in value if k not in keys]
            if unknown:
                raise ValueError(f"unknown {what} {unknown[0]!r}; {what}s are {', '.join(keys)}")
            return {k: _non_negative(v, dimension, k) for k, v in value.items()}
        if isinstance(value, str | int | float) and not isinstance(value, bool):
            return _non_negative(value, dimension, None)
        return value

    return parse


def _non_negative(text: Any, dimension: str, item: str | None) -> float:
    value = parse_quantity(text, dimension)
    if value < 0.0:
        where = f" for {item}" if item else ""
        raise ValueError(f"an uncertainty is >= 0, got {text!r}{where}")
    return value


# The validator parses and checks the items; the types inside say, for the file schema, that a
# value is a quantity or a mapping of them.
LinkUncertainty = Annotated[
    Length | dict[str, Length], BeforeValidator(_per_item("length", LINK_NAMES, "link"))
]
OffsetUncertainty = Annotated[
    Angle | dict[str, Angle], BeforeValidator(_per_item("angle", MOTORS, "motor"))
]
TorqueConstantUncertainty = Annotated[
    Ratio | dict[str, Ratio], BeforeValidator(_per_item("ratio", MOTORS, "motor"))
]


class FrictionSpec(StrictModel):
    """A joint's static friction and its standard uncertainty."""

    value: Torque = Field(0.0, ge=0.0, description="Static friction of the joint, N·m.")
    u: Torque = Field(0.0, ge=0.0, description="Its standard uncertainty, N·m.")


def _friction_per_motor(value: Any) -> Any:
    """``{value, u}`` for both joints, or ``{A: {value, u}, D: ...}``."""
    if isinstance(value, dict) and value and set(value) <= set(MOTORS):
        return value
    if isinstance(value, dict) and set(value) & set(MOTORS):
        raise ValueError("friction is {value, u} for both joints, or per motor {A: .., D: ..}")
    return dict.fromkeys(MOTORS, value)


class ScaleUncertaintySpec(StrictModel):
    """The scale beside its display step: one reading's noise and the stated accuracy."""

    noise: Weight = Field(0.0, ge=0.0, description="Standard deviation of one reading.")
    accuracy: Weight = Field(
        0.0, ge=0.0, description="Stated accuracy ± a (a half-width, rectangular: u = a/√3)."
    )


class UncertaintySpec(StrictModel):
    """Standard uncertainties of the model's inputs and of the scale (see the module docstring)."""

    method: Literal["linear", "monte-carlo"] = Field(
        "linear", description="linear (GUM, the model's derivatives) or monte-carlo (JCGM 101)."
    )
    link_length: LinkUncertainty = Field(DEFAULT_LINK_U_M, description="Per link, or all.")
    calibration_offset: OffsetUncertainty = Field(
        DEFAULT_OFFSET_U_RAD, description="Per motor, or both."
    )
    torque_constant: TorqueConstantUncertainty = Field(
        DEFAULT_TORQUE_CONSTANT_U_REL,
        description="Relative; one number: common to both motors; per motor: independent.",
    )
    friction: Annotated[
        FrictionSpec | dict[str, FrictionSpec], BeforeValidator(_friction_per_motor)
    ] = Field(
        default_factory=lambda: {m: FrictionSpec() for m in MOTORS},
        description="Static friction ± u, both joints or per motor.",
    )
    scale: ScaleUncertaintySpec = Field(default_factory=ScaleUncertaintySpec)

    def plan_model(self, display_step_n: float) -> PlanUncertainty:
        """The budget as the plan carries it, every item filled in."""
        given = self.friction if isinstance(self.friction, dict) else {}
        friction = {m: given.get(m, FrictionSpec()) for m in MOTORS}
        return PlanUncertainty(
            method=self.method,
            link_length_m=_filled(self.link_length, LINK_NAMES, DEFAULT_LINK_U_M),
            offset_rad=_filled(self.calibration_offset, MOTORS, DEFAULT_OFFSET_U_RAD),
            torque_constant_rel=_filled(
                self.torque_constant, MOTORS, DEFAULT_TORQUE_CONSTANT_U_REL
            ),
            torque_constant_common=not isinstance(self.torque_constant, dict),
            friction_nm={m: f.value for m, f in friction.items()},
            friction_u_nm={m: f.u for m, f in friction.items()},
            scale_display_step_n=display_step_n,
            scale_noise_n=self.scale.noise,
            scale_accuracy_n=self.scale.accuracy,
        )


def _filled(value: PerItem, keys: tuple[str, ...], default: float) -> dict[str, float]:
    if isinstance(value, dict):
        return {k: float(value.get(k, default)) for k in keys}
    return dict.fromkeys(keys, float(value))


class SupplySpec(StrictModel):
    """The supply both motors share, e.g. ``{voltage: 24 V, current_limit: 1 A}``.

    The twin limits the motors' currents to what it can deliver; the report says in each repeat
    whether the commanded current or the supply bounded the torque. At stall the supply delivers
    each motor's copper loss 3/2 R I² and each driver's quiescent draw.
    """

    voltage: Voltage = Field(gt=0.0, description="Supply voltage.")
    current_limit: Current = Field(gt=0.0, description="Its current limit (both motors).")
    phase_resistance: Resistance = Field(
        DEFAULT_PHASE_RESISTANCE_OHM, ge=0.0, description="Each motor's per-phase resistance."
    )
    quiescent_power: Power = Field(
        DEFAULT_QUIESCENT_W, ge=0.0, description="Each driver's own draw."
    )

    def plan_model(self) -> PlanSupply:
        """The supply as the plan carries it."""
        return PlanSupply(
            voltage_v=self.voltage,
            current_limit_a=self.current_limit,
            phase_resistance_ohm=self.phase_resistance,
            quiescent_w=self.quiescent_power,
        )
