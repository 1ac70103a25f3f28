"""The resolved plan: configurations, steps, and the model of the rig the steps were planned on.

Nothing here moves anything. The planner builds a ``Plan``, the runner executes it (its torque
constants and calibration included), and it is attached to the log as ``plan.json`` so that a
run can be re-analysed from the log alone; ``benchrig.plan.reader`` reads it back.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field, model_validator

from benchrig.model import Calibration, LinkLengths, MotorModel
from benchrig.plan.expectations import WalkingLimits
from benchrig.plan.steps import PlanStep, WithOptional
from benchrig.plan.uncertainty import PlanSupply, PlanUncertainty

#: How a configuration's measurement is judged against its prediction: on the normalised error
#: E_n with both uncertainties, or within the protocol's tolerance.
Criterion = Literal["en", "tolerance"]
#: Default of the rig's ``limits.prediction_sensitivity_max``: 5 % per mm of foot error.
DEFAULT_SENSITIVITY_MAX_PER_MM = 0.05
#: The plan's derived fields, written for people reading plan.json, never read back.
DERIVED = ("estimated_duration_s", "duration_s")


class PlannedConfiguration(WithOptional):
    """A geometry to test, how to get there, and how its measurements are judged."""

    omitted_when_none: ClassVar[tuple[str, ...]] = ("walking",)

    name: str
    preset: str
    lengths: LinkLengths
    axis_moves_mm: dict[str, float]  # axis -> target axis position
    prompt_changes: dict[str, float]  # link -> length the operator sets by hand
    setup_text: str | None
    tolerance_abs_n: float
    tolerance_rel: float
    published_force_n: float | None = None
    published_uncertainty_n: float | None = None
    walking: WalkingLimits | None = None  # the walking checks asked for (None: none)
    criterion: Criterion = "tolerance"


PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]


class Plan(WithOptional):
    """Everything the runner will do, resolved and checked before the first frame."""

    omitted_when_none: ClassVar[tuple[str, ...]] = ("legs",)

    protocol: str
    rig: str
    simulated: bool
    configurations: list[PlannedConfiguration]
    steps: list[PlanStep]
    marginal_band: Annotated[float, Field(ge=0.0, lt=1.0)]
    control_rate_hz: PositiveFloat
    scale_sign: Literal[-1, 1]
    torque_constant_nm_per_a: dict[str, PositiveFloat]
    calibration: dict[str, Calibration]
    uncertainty: PlanUncertainty = Field(default_factory=PlanUncertainty)
    prediction_sensitivity_max_per_mm: PositiveFloat = DEFAULT_SENSITIVITY_MAX_PER_MM
    supply: PlanSupply | None = None
    legs: tuple[str, ...] | None = None  # a rig with legs: their names (None: one leg, A and D)

    @model_validator(mode="before")
    @classmethod
    def _drop_derived(cls, data: Any) -> Any:
        """The estimated duration is written for people reading plan.json (``duration_s`` in
        older logs); it is derived, not read."""
        if isinstance(data, dict) and any(k in data for k in DERIVED):
            return {k: v for k, v in data.items() if k not in DERIVED}
        return data

    @model_validator(mode="after")
    def _one_model_per_motor(self) -> Plan:
        if set(self.torque_constant_nm_per_a) != set(self.calibration):
            raise ValueError(
                "every motor needs a torque constant and a calibration: torque constants "
                f"for {sorted(self.torque_constant_nm_per_a)}, calibration for "
                f"{sorted(self.calibration)}"
            )
        return self

    @property
    def duration_s(self) -> float:
        """Estimated duration of the whole run (operator time not counted)."""
        return sum(step.duration_s for step in self.steps)

    @property
    def motors(self) -> dict[str, MotorModel]:
        """The torque model and calibration of every motor, by name."""
        return {
            name: MotorModel(self.calibration[name], kt)
            for name, kt in self.torque_constant_nm_per_a.items()
        }

    @property
    def leg_names(self) -> tuple[str, ...]:
        """The legs of the rig (one unnamed leg ``""`` on a one-leg bench)."""
        return self.legs or ("",)

    def configuration(self, name: str) -> PlannedConfiguration:
        """The planned configuration of that name."""
        return next(c for c in self.configurations if c.name == name)

    def to_json_dict(self) -> dict[str, Any]:
        """The plan as plain JSON data (attached to the log as ``plan.json``)."""
        data = self.model_dump(mode="json")
        data["estimated_duration_s"] = self.duration_s
        return data

    def to_json(self) -> bytes:
        """``plan.json``: the plan as indented JSON."""
        return json.dumps(self.to_json_dict(), indent=1).encode()

    def model_record(self) -> dict[str, str]:
        """The log's ``model`` metadata record: the rig model as strings, for people and tools
        reading the log (benchrig reads the plan)."""
        data = self.model_dump(mode="json", include={"torque_constant_nm_per_a", "calibration"})
        return {
            "torque_constant_nm_per_a": json.dumps(data["torque_constant_nm_per_a"]),
            "calibration": json.dumps(data["calibration"]),
            "scale_sign": str(self.scale_sign),
            "control_rate_hz": repr(self.control_rate_hz),
            "configurations": json.dumps(
                {c.name: c.lengths.as_dict() for c in self.configurations}
            ),
        }
