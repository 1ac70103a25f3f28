"""The rig file: what the bench is (bus, motors and their calibration, limits, scale, stage).

A protocol says what to do; a rig file says with what. Neither is global: the simulated rig is a
rig file too (``benchrig/data/sim-rig.yaml``), used when no rig is named.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from benchrig.model import LINK_NAMES, Calibration, MotorModel
from benchrig.model.legs import LEG_JOINTS, LEG_NAME, motor_name, split_name
from benchrig.plan import DEFAULT_SENSITIVITY_MAX_PER_MM
from benchrig.protocol.quantities import (
    Angle,
    AngularVelocity,
    Current,
    Duration,
    Force,
    Frequency,
    Length,
    Ratio,
    StrictModel,
    Temperature,
    Torque,
    TorqueConstant,
    Velocity,
    Weight,
)
from benchrig.protocol.rig_uncertainty import SupplySpec, UncertaintySpec


class CanBusSpec(StrictModel):
    """The CAN bus: any python-can interface by name, with its channel and bitrate."""

    interface: str = Field(description="python-can interface: socketcan, slcan, pcan, virtual ...")
    channel: str | int = Field(
        description="Interface channel: can0, /dev/ttyACM0, PCAN_USBBUS1 ..."
    )
    bitrate: int = Field(1_000_000, gt=0, description="Bit rate; the AK60-6 uses 1 Mbit/s.")
    options: dict[str, Any] = Field(default_factory=dict, description="Extra python-can kwargs.")
    error_frames_max: int = Field(
        5, ge=1, description="This many error frames within 0.5 s abort the run (a bus fault)."
    )


class CalibrationSpec(StrictModel):
    """Motor angle to link angle: q_link = offset + direction * motor_position."""

    offset: Angle = 0.0
    direction: Literal[-1, 1] = 1


class MotorLimitsSpec(StrictModel):
    """Limits the driver enforces on every command and the runner checks on every reply."""

    current: Current = Field(4.0, gt=0.0, description="Largest |current| commanded.")
    torque: Torque = Field(3.0, gt=0.0, description="Largest |torque| commanded.")
    position: tuple[Angle, Angle] = Field(
        (-math.pi, math.pi), description="Window of the motor shaft angle, [min, max]."
    )
    temperature: Temperature = Field(70.0, description="Reported temperature that aborts a run.")

    @model_validator(mode="after")
    def _ordered(self) -> MotorLimitsSpec:
        if self.position[0] >= self.position[1]:
            raise ValueError("position window must be [min, max] with min < max")
        return self


class MitRangesSpec(StrictModel):
    """The MIT packing ranges of this motor's firmware, where they differ from benchrig's table
    for its model and protocol (``benchrig.devices.MOTOR_RANGES``: AK60-6 V3 P ±12.56 rad,
    V ±60 rad/s, T ±12 N·m; legacy P ±12.5 rad, V ±45 rad/s, T ±15 N·m; Kp 0-500, Kd 0-5).
    Host and firmware must agree or every value is scaled wrong. P, V and T are symmetric."""

    p_max: Angle | None = Field(None, gt=0.0, description="Position range ±p_max, rad.")
    v_max: AngularVelocity | None = Field(None, gt=0.0, description="Velocity range ±v_max, rad/s.")
    t_max: Torque | None = Field(None, gt=0.0, description="Torque range ±t_max, N·m.")
    kp_max: float | None = Field(None, gt=0.0, description="Kp range 0 to kp_max, N·m/rad.")
    kd_max: float | None = Field(None, gt=0.0, description="Kd range 0 to kd_max, N·m·s/rad.")

    #: Field here -> field of ``benchrig.devices.MitRanges``.
    RANGE_FIELDS: ClassVar[dict[str, str]] = {
        "p_max": "p_max_rad",
        "v_max": "v_max_rad_s",
        "t_max": "t_max_nm",
        "kp_max": "kp_max",
        "kd_max": "kd_max",
    }

    def overrides(self) -> dict[str, float]:
        """The ranges given, by ``MitRanges`` field name (for ``ranges_for(**overrides)``)."""
        given = self.model_dump(exclude_none=True)
        return {self.RANGE_FIELDS[name]: float(value) for name, value in given.items()}


class MotorSpec(StrictModel):
    """One AK60-6 on the bus."""

    id: int = Field(ge=0, le=0xFF, description="CAN id of the driver (V3 example: 104).")
    protocol: Literal["mit-v3", "mit-legacy"] = "mit-v3"
    model: str = "AK60-6"
    torque_constant: TorqueConstant = Field(
        0.78, gt=0.0, description="Output torque per phase amp (KV80 AK60-6: ~0.78 N·m/A)."
    )
    calibration: CalibrationSpec = Field(default_factory=CalibrationSpec)
    limits: MotorLimitsSpec = Field(default_factory=MotorLimitsSpec)
    ranges: MitRangesSpec = Field(
        default_factory=MitRangesSpec,
        description="MIT packing ranges where this firmware differs from the model's table.",
    )
    reply_timeout: Duration = Field(0.05, gt=0.0, description="Wait this long for each reply.")
    missed_replies_max: int = Field(
        5, ge=1, le=100, description="This many commands in a row unanswered: the motor is lost."
    )
    pose_kp: float = Field(8.0, ge=0.0, le=500.0, description="MIT kp while posing, N·m/rad.")
    pose_kd: float = Field(0.4, ge=0.0, le=5.0, description="MIT kd while posing, N·m·s/rad.")
    hold_kp: float = Field(30.0, ge=0.0, le=500.0, description="MIT kp while clamped, N·m/rad.")
    hold_kd: float = Field(0.8, ge=0.0, le=5.0, description="MIT kd while clamped.")
    walk_kp: float = Field(
        60.0, ge=0.0, le=500.0, description="MIT kp while walking (the stance carries loads)."
    )
    walk_kd: float = Field(1.0, ge=0.0, le=5.0, description="MIT kd while walking.")

    def motor_model(self) -> MotorModel:
        """The motor as the model sees it: its calibration and torque constant."""
        cal = Calibration(self.calibration.offset, self.calibration.direction)
        return MotorModel(cal, self.torque_constant)


class ScaleSpec(StrictModel):
    """The crane scale: a serial indicator or the operator reading the display."""

    kind: Literal["serial", "manual"] = "serial"
    port: str | None = Field(None, description="Serial port or pyserial URL.")
    baudrate: int = Field(9600, gt=0)
    sign: Literal[-1, 1] = Field(
        -1, description="The cable is tensioned by F_x of this sign (foot force on the ground)."
    )
    resolution: Weight = Field(0.980665, gt=0.0, description="Display step (0.1 kg = 0.98 N).")

    @model_validator(mode="after")
    def _port_for_serial(self) -> ScaleSpec:
        if self.kind == "serial" and not self.port:
            raise ValueError("a serial scale needs a port")
        return self


class AxisSpec(StrictModel):
    """A linear axis setting one link's length: the stage (N) or a capstan (B, C).

    Axis positions are link lengths: the ESP32 firmware is calibrated so that position
    ``150 mm`` of axis B means L_B = 150 mm (``docs/esp32-line-protocol.md``).
    """

    steps_per_mm: float = Field(gt=0.0, description="E.g. 200 steps x 16 microsteps / 5 mm lead.")
    travel: tuple[Length, Length] = Field(description="Link lengths [min, max] the axis covers.")
    speed: Velocity = Field(0.02, gt=0.0, description="Axis speed, told to the ESP32.")

    @model_validator(mode="after")
    def _ordered(self) -> AxisSpec:
        if self.travel[0] >= self.travel[1]:
            raise ValueError("travel must be [min, max] with min < max")
        return self


#: The links an axis of the ESP32 can set: the ground link's stage and the two capstans.
STAGE_LINKS: tuple[str, ...] = ("N", "B", "C")


class StageSpec(StrictModel):
    """The ESP32 driving the ground-link stage and the capstans (one serial line protocol)."""

    @field_validator("axes")
    @classmethod
    def _known_axes(cls, value: dict[str, AxisSpec]) -> dict[str, AxisSpec]:
        unknown = [a for a in value if split_name(a)[1] not in STAGE_LINKS]
        if unknown:
            raise ValueError(
                f"unknown axis {unknown[0]!r}: axes are N (stage), B and C (capstans), "
                "or <leg>.N, <leg>.B, <leg>.C on a rig with legs"
            )
        return value

    port: str = Field(description="Serial port or pyserial URL.")
    baudrate: int = Field(115200, gt=0)
    axes: dict[str, AxisSpec] = Field(min_length=1, description="Axes N, B, C by link.")
    timeout: Duration = Field(30.0, gt=0.0, description="A move taking longer is a fault.")
    reply_timeout: Duration = Field(
        0.5, gt=0.0, description="Wait this long for the board's answer to each request."
    )


class RigLimitsSpec(StrictModel):
    """Bench-wide limits checked by the planner before anything moves, and live."""

    condition_number_max: float = Field(10.0, gt=1.0, description="Poses above this are refused.")
    foot_force_max: Force = Field(250.0, gt=0.0, description="Predicted or measured foot force.")
    pose_tolerance: Angle = Field(0.05, gt=0.0, description="Joint error accepted after a pose.")
    joint_speed_max: AngularVelocity = Field(
        3.0, gt=0.0, description="Trajectories are slowed so no joint turns faster than this."
    )
    hold_while_prompting: Duration = Field(
        60.0,
        gt=0.0,
        le=3600.0,
        description="Longest a current is held while waiting for a person (thermal); then it "
        "is ramped down and the prompt says so.",
    )
    prediction_sensitivity_max: Ratio = Field(
        DEFAULT_SENSITIVITY_MAX_PER_MM,
        gt=0.0,
        description="Warn when 1 mm of foot error moves a planned prediction by more (per mm).",
    )


class LegSpec(StrictModel):
    """One leg of a rig with several: its two motors (the axes that set its links are the
    stage's ``<leg>.N``, ``<leg>.B``, ``<leg>.C``; without them its links are set by hand)."""

    motors: dict[str, MotorSpec] = Field(description="The leg's motors A and D by joint.")

    @field_validator("motors")
    @classmethod
    def _both_motors(cls, value: dict[str, MotorSpec]) -> dict[str, MotorSpec]:
        return _a_and_d(value)


def _a_and_d(value: dict[str, MotorSpec]) -> dict[str, MotorSpec]:
    """A leg's motors are exactly A and D, on two CAN ids."""
    unknown = [m for m in value if m not in LEG_JOINTS]
    if unknown:
        raise ValueError(f"unknown motor {unknown[0]!r}: the motors are A and D")
    missing = [m for m in LEG_JOINTS if m not in value]
    if missing:
        raise ValueError(f"motors A and D are both required; missing {', '.join(missing)}")
    if value["A"].id == value["D"].id:
        raise ValueError(f"motors A and D share CAN id {value['A'].id}: ids must be unique")
    return value


class Rig(StrictModel):
    """A test bench."""

    rig: str = Field(min_length=1, description="Name of the rig.")
    description: str = ""
    simulated: bool = Field(False, description="True for the built-in twin rig.")
    can: CanBusSpec
    control_rate: Frequency = Field(500.0, ge=10.0, le=2000.0, description="Command loop rate.")
    motors: dict[str, MotorSpec] = Field(
        default_factory=dict,
        description="Motors A and D by name (a one-leg bench); a rig with legs gives them per "
        "leg, and they are named <leg>.A, <leg>.D.",
    )
    legs: dict[str, LegSpec] | None = Field(
        None,
        description="The legs of a rig with several (a biped: left, right), each with its "
        "motors A and D; all on the rig's CAN bus.",
    )
    scale: ScaleSpec
    stage: StageSpec | None = None
    clamp: Literal["prompt", "actuator"] = "prompt"
    geometry: dict[str, Length] = Field(
        description="Link lengths as built (all six); actuated links start here."
    )
    limits: RigLimitsSpec = Field(default_factory=RigLimitsSpec)
    uncertainty: UncertaintySpec = Field(
        default_factory=UncertaintySpec, description="What the bench knows of its own errors."
    )
    supply: SupplySpec | None = Field(None, description="The supply both motors share.")
    operator: str | None = Field(None, description="Default operator name for the log.")
    sim: dict[str, Any] | None = Field(None, description="Twin parameters (simulated rigs only).")

    @field_validator("motors")
    @classmethod
    def _both_motors(cls, value: dict[str, MotorSpec]) -> dict[str, MotorSpec]:
        return _a_and_d(value) if value else value

    @field_validator("legs")
    @classmethod
    def _leg_names(cls, value: dict[str, LegSpec] | None) -> dict[str, LegSpec] | None:
        if value is None:
            return None
        if not value:
            raise ValueError("legs: name at least one leg, or give motors A and D instead")
        bad = [name for name in value if not LEG_NAME.fullmatch(name)]
        if bad:
            raise ValueError(
                f"leg name {bad[0]!r}: lower-case letters, digits and _, at most 16, no dot"
            )
        return value

    @model_validator(mode="after")
    def _legs_or_motors(self) -> Rig:
        """A one-leg bench gives ``motors``; a rig with legs gives them per leg, and its
        ``motors`` are then every leg's, named ``<leg>.<joint>`` (one CAN id each)."""
        if self.legs is None:
            if not self.motors:
                raise ValueError("motors A and D are required (or legs, each with A and D)")
            return self
        if self.motors:
            raise ValueError("give motors per leg (legs.<leg>.motors), not beside legs")
        named = {
            motor_name(leg, joint): spec
            for leg, leg_spec in self.legs.items()
            for joint, spec in leg_spec.motors.items()
        }
        ids: dict[int, str] = {}
        for name, spec in named.items():
            if spec.id in ids:
                raise ValueError(f"motors {ids[spec.id]} and {name} share CAN id {spec.id}")
            ids[spec.id] = name
        self._check_leg_axes()
        object.__setattr__(self, "motors", named)  # derived: every leg's motors by full name
        return self

    def _check_leg_axes(self) -> None:
        assert self.legs is not None
        for axis in self.stage.axes if self.stage else {}:
            leg, _ = split_name(axis)
            if leg not in self.legs:
                raise ValueError(
                    f"stage axis {axis!r}: on a rig with legs an axis is <leg>.<link> of one "
                    f"of its legs ({', '.join(self.legs)})"
                )

    def leg_names(self) -> tuple[str, ...]:
        """The rig's legs; ``()`` for a one-leg bench (its one leg is unnamed)."""
        return tuple(self.legs) if self.legs else ()

    @field_validator("geometry")
    @classmethod
    def _all_links(cls, value: dict[str, float]) -> dict[str, float]:
        unknown = [k for k in value if k not in LINK_NAMES]
        if unknown:
            raise ValueError(f"unknown link {unknown[0]!r}; links are {', '.join(LINK_NAMES)}")
        missing = [k for k in LINK_NAMES if k not in value]
        if missing:
            raise ValueError(f"geometry needs every link; missing {', '.join(missing)}")
        return value

    @model_validator(mode="after")
    def _sim_only_when_simulated(self) -> Rig:
        if self.sim is not None and not self.simulated:
            raise ValueError("a 'sim' section needs 'simulated: true'")
        return self

    def motor_models(self) -> dict[str, MotorModel]:
        """Calibration and torque constant of every motor, by name."""
        return {name: spec.motor_model() for name, spec in self.motors.items()}

    def actuated_links(self) -> set[str]:
        """Links whose length an axis of the stage sets (on every leg)."""
        return {split_name(a)[1] for a in self.stage.axes} if self.stage else set()

    def link_axes(self, link: str) -> dict[str, AxisSpec]:
        """The stage axes that set ``link`` (one per leg on a rig with legs), by axis name."""
        axes = self.stage.axes if self.stage else {}
        return {name: a for name, a in axes.items() if split_name(name)[1] == link}
