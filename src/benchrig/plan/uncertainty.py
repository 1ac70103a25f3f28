"""What the rig says it knows about itself, as the plan carries it: the uncertainty budget of the
prediction and of the scale, and the supply the motors share.

The rig file's ``uncertainty:`` and ``supply:`` blocks (``benchrig.protocol.rig_schema``) are
resolved into these, put into the ``Plan`` and ``plan.json``, and read back by the report, so a
log is judged with the budget it was planned with. Logs planned before these blocks existed read
with the defaults a rig file without them gets.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from benchrig.model import LINK_NAMES
from benchrig.model.uncertainty import COVERAGE_K, DEFAULT_OFFSET_U_RAD, PredictionUncertainties
from benchrig.plan.steps import MOTORS, Frozen

#: The display step of a crane scale showing 0.1 kg (the rig file's default), N.
DEFAULT_DISPLAY_STEP_N = 0.980665
#: Default standard uncertainties (issue 12): 1 mm per link, 5 % on the torque constant.
DEFAULT_LINK_U_M = 0.001
DEFAULT_TORQUE_CONSTANT_U_REL = 0.05

NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


def _per(keys: tuple[str, ...], value: float) -> dict[str, float]:
    return dict.fromkeys(keys, value)


class PlanUncertainty(Frozen):
    """Standard uncertainties of the prediction's inputs and of the scale, per item.

    ``torque_constant_common``: one torque-constant error shared by both motors (it cancels in
    ratios) rather than one per motor. ``friction_nm`` is each joint's static friction (the
    prediction subtracts it at stall), ``friction_u_nm`` its uncertainty. The scale: its display
    step (rounding, u = d/√12), the noise of one reading (standard) and its stated accuracy
    (± a, rectangular, u = a/√3).
    """

    method: Literal["linear", "monte-carlo"] = "linear"
    k: Positive = COVERAGE_K
    link_length_m: dict[str, NonNegative] = Field(
        default_factory=lambda: _per(LINK_NAMES, DEFAULT_LINK_U_M)
    )
    offset_rad: dict[str, NonNegative] = Field(
        default_factory=lambda: _per(MOTORS, DEFAULT_OFFSET_U_RAD)
    )
    torque_constant_rel: dict[str, NonNegative] = Field(
        default_factory=lambda: _per(MOTORS, DEFAULT_TORQUE_CONSTANT_U_REL)
    )
    torque_constant_common: bool = True
    friction_nm: dict[str, NonNegative] = Field(default_factory=lambda: _per(MOTORS, 0.0))
    friction_u_nm: dict[str, NonNegative] = Field(default_factory=lambda: _per(MOTORS, 0.0))
    scale_display_step_n: NonNegative = DEFAULT_DISPLAY_STEP_N
    scale_noise_n: NonNegative = 0.0
    scale_accuracy_n: NonNegative = 0.0

    @model_validator(mode="after")
    def _every_item(self) -> PlanUncertainty:
        for name, keys in (
            ("link_length_m", LINK_NAMES),
            ("offset_rad", MOTORS),
            ("torque_constant_rel", MOTORS),
            ("friction_nm", MOTORS),
            ("friction_u_nm", MOTORS),
        ):
            if set(getattr(self, name)) != set(keys):
                raise ValueError(f"{name} needs exactly the items {', '.join(keys)}")
        return self

    def budget(self) -> PredictionUncertainties:
        """The model's propagation inputs (``benchrig.model.uncertainty``)."""
        return PredictionUncertainties(
            link_length_m=dict(self.link_length_m),
            offset_rad=dict(self.offset_rad),
            torque_constant_rel=dict(self.torque_constant_rel),
            torque_constant_common=self.torque_constant_common,
            friction_nm=dict(self.friction_nm),
            friction_u_nm=dict(self.friction_u_nm),
        )

    def describe(self) -> list[str]:
        """The budget in words, one line per input (for people reading a report)."""
        kt = self.torque_constant_rel
        kt_text = (
            f"{max(kt.values()) * 100:g} % common to both motors"
            if self.torque_constant_common
            else ", ".join(f"{m} {v * 100:g} %" for m, v in kt.items()) + " (independent)"
        )
        return [
            "link lengths: "
            + ", ".join(f"{k} {v * 1000:g} mm" for k, v in self.link_length_m.items()),
            "calibration offsets: "
            + ", ".join(f"{m} {math.degrees(v):g}°" for m, v in self.offset_rad.items()),
            f"torque constant: {kt_text}",
            "friction: "
            + ", ".join(
                f"{m} {self.friction_nm[m]:g} ± {self.friction_u_nm[m]:g} N·m" for m in MOTORS
            ),
            f"scale: display step {self.scale_display_step_n:.3g} N (u = d/√12), noise "
            f"{self.scale_noise_n:g} N, stated accuracy ± {self.scale_accuracy_n:g} N",
            f"propagation: {self.method}, expanded with k = {self.k:g}",
        ]


class PlanSupply(Frozen):
    """The supply both motors share and the electrical figures of its power balance at stall.

    At stall the drivers turn no power into work: the supply delivers the copper loss
    3/2 R I² of each motor (I the q-axis current the motor reports, I_d = 0, R per phase) and
    each driver's quiescent draw.
    """

    voltage_v: Positive
    current_limit_a: Positive
    phase_resistance_ohm: NonNegative
    quiescent_w: NonNegative

    def stall_power_w(self, currents_a: dict[str, float]) -> float:
        """Power the supply delivers with these phase currents at stall, W."""
        copper = sum(1.5 * self.phase_resistance_ohm * i * i for i in currents_a.values())
        return copper + self.quiescent_w * len(currents_a)

    def stall_current_a(self, currents_a: dict[str, float]) -> float:
        """Supply current with these phase currents at stall, A."""
        return self.stall_power_w(currents_a) / self.voltage_v

    def largest_stall_current_a(self, motors: int = len(MOTORS)) -> float:
        """The phase current every one of ``motors`` can hold at stall within the limit, A."""
        spare = self.voltage_v * self.current_limit_a - self.quiescent_w * motors
        if spare <= 0.0:
            return 0.0
        if self.phase_resistance_ohm == 0.0:
            return math.inf
        return math.sqrt(spare / (1.5 * self.phase_resistance_ohm * motors))
