"""The steps of a plan as typed, frozen values: one model per kind, told apart by ``kind``.

A step has the same header whatever its kind (index, label, configuration, repeat, the position
of its source in the protocol, an estimated duration) and ``params`` typed by its kind. The
planner builds them, ``plan.json`` holds them, the runner executes them, and the report and the
views read them back, all as this one shape. The JSON is the shape plan.json has always had.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, model_serializer

from benchrig.model import LinkLengths
from benchrig.model.kinematics import AssemblyBranch, WorkingMode

#: The leg's driven motors, in the order arrays and messages list them.
MOTORS: tuple[str, str] = ("A", "D")

Point = tuple[float, float]
Sign = Literal[-1, 1]
#: The end of a stance where it starts: ``+x`` starts at the larger x and sweeps towards -x.
StanceEnd = Literal["-x", "+x"]
STANCE_ENDS: tuple[StanceEnd, StanceEnd] = ("-x", "+x")


def stance_sweep(start: StanceEnd) -> Sign:
    """The way the foot sweeps from the end it starts at (``benchrig.model.best_stance``'s
    ``direction``): from ``+x`` towards -x (-1), from ``-x`` towards +x (+1)."""
    return -1 if start == "+x" else 1


def stance_start_for_sweep(sweep: int) -> StanceEnd:
    """The end a stance starts at when the foot sweeps towards ``sweep`` (-1: -x, +1: +x)."""
    return "+x" if sweep < 0 else "-x"


#: A value per motor (link- or motor-frame as the field's name says), keyed by motor name.
PerMotor = dict[str, float]


class Frozen(BaseModel):
    """Immutable plan data: unknown fields refused, every field required unless defaulted,
    numbers finite."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class WithOptional(Frozen):
    """Plan data with fields added after logs were written: left out of the JSON while None, so
    a plan without them writes back the JSON it was read from."""

    omitted_when_none: ClassVar[tuple[str, ...]] = ()

    @model_serializer(mode="wrap")
    def _leave_out_none(self, handler: SerializerFunctionWrapHandler) -> Any:
        data = handler(self)
        if isinstance(data, dict):
            for key in self.omitted_when_none:
                if data.get(key, ...) is None:
                    del data[key]
        return data


class StanceInfo(Frozen):
    """The flat stance a pose starts (``benchrig.model.best_stance``): both ends, their max-|F_x|
    per N·m and their sensitivity (relative change of the force per mm of foot error), and the
    search settings it was found with (None in logs planned before they were recorded)."""

    y_m: float
    x_start_m: float
    x_end_m: float
    mean_fx_per_nm: float
    direction: StanceEnd | None = None  # the end it starts at
    clearance_m: float | None = None
    kappa_max: float | None = None
    resolution_m: float | None = None
    refined: bool | None = None  # continuous (resolution-converged), not grid points
    start_max_fx_per_nm: float | None = None
    end_max_fx_per_nm: float | None = None
    start_sensitivity_per_mm: float | None = None
    end_sensitivity_per_mm: float | None = None

    @property
    def end_foot_m(self) -> Point:
        """The other end of the stance."""
        return self.x_end_m, self.y_m


class PlannedPose(Frozen):
    """A foot target solved by IK, with the motor positions through the rig's calibration."""

    foot_m: Point
    mode: WorkingMode
    q_rad: dict[str, float]  # link angles A, B, C, D
    motor_position_rad: PerMotor  # motor shaft angles A, D
    condition_number: float
    max_fx_per_nm: float
    fx_torque_signs: tuple[Sign, Sign]  # [sign tau_A, sign tau_D] giving +F_x
    source: Literal["foot", "stance_start"]
    stance: StanceInfo | None = None  # the stance it starts, when from stance_start
    branch: AssemblyBranch = "down"  # forward-kinematics assembly of the pose
    sensitivity_per_mm: float | None = None  # |grad F| / F per mm of foot error (relative)


class StepHeader(Frozen):
    """What every step has: where it sits in the plan and in the protocol file."""

    index: int
    label: str
    configuration: str
    repeat: int | None
    position: str  # file:line:column of the step in the protocol
    duration_s: float  # estimated, operator time not counted

    def pose_after(self) -> PlannedPose | None:
        """The planned pose the foot holds once this step is done (None: it does not pose)."""
        return None


# -- params per kind -------------------------------------------------------------------------


class SetGeometryParams(WithOptional):
    """The configuration's lengths, the stage moves that reach them, the operator's part; a
    morph's the link angles every motor holds meanwhile (None: the joints go limp)."""

    omitted_when_none: ClassVar[tuple[str, ...]] = ("hold_link_rad",)

    lengths_m: LinkLengths
    axis_moves_mm: dict[str, float]  # axis -> target position
    prompt: str | None  # what the operator sets by hand, if anything
    hold_link_rad: PerMotor | None = None  # a morph: link angle held per motor (rig names)


class PoseParams(Frozen):
    """Where the foot goes and how fast."""

    pose: PlannedPose
    speed_m_s: float


class ClampParams(Frozen):
    """How the foot is clamped or released, and what the operator is asked."""

    method: Literal["prompt", "actuator"]
    prompt: str


class EndPrediction(Frozen):
    """The model's scale reading at the other end of the pose's stance with the link currents
    a pull there would have (the ramp's magnitudes in that end's pulling signs), with its
    standard uncertainty."""

    foot_m: Point
    predicted_scale_n: float
    predicted_scale_u_n: float
    current_a: PerMotor | None = None  # link frame


class RampCurrentParams(Frozen):
    """A current ramp in the link frame and (through the calibration) the motor frame, with the
    foot force the model predicts at its end, the standard uncertainty of the scale reading
    (``benchrig.model.uncertainty``, the rig's budget) and, when the pose starts a stance, the
    prediction at the stance's other end."""

    from_current_a: PerMotor
    current_a: PerMotor  # link frame: the sign gives the link torque's sign
    torque_nm: PerMotor  # link frame
    from_motor_current_a: PerMotor
    motor_current_a: PerMotor  # what the motors are commanded
    predicted_fx_n: float
    predicted_fy_n: float
    predicted_scale_n: float
    duration_s: float
    predicted_scale_u_n: float | None = None
    other_end: EndPrediction | None = None


class DurationParams(Frozen):
    """How long a hold or a wait lasts."""

    duration_s: float


class PromptParams(Frozen):
    """What the operator is asked."""

    prompt: str


class SampleScaleParams(Frozen):
    """How many scale readings (or for how long), which count, and when to give up."""

    samples: int | None
    duration_s: float | None
    wait_stable: bool
    timeout_s: float
    #: Peak-hold readings, compared with the largest prediction of the pull; written to
    #: plan.json only when true (plans without it keep their shape).
    peak: bool = Field(False, exclude_if=lambda peak: not peak)


class LoadParams(Frozen):
    """The load the carriage drags through the scale, and how the operator sets the walk up."""

    mass_kg: float
    static_friction: float
    kinetic_friction: float
    setup_prompt: str  # lower the leg onto the carriage, hook the load
    teardown_prompt: str  # lift the leg off, unhook the load


class FollowPathParams(WithOptional):
    """A stance-and-swing walk from the best stance's start (on the carriage with a load)."""

    omitted_when_none: ClassVar[tuple[str, ...]] = ("load", "phases")

    stance_start_m: Point
    stance_end_m: Point
    stance_duration_s: float
    swing_duration_s: float
    swing_height_m: float
    cycles: int
    mode: WorkingMode
    start_pose: PlannedPose
    load: LoadParams | None = None  # None: the foot walks in the air
    phases: dict[str, float] | None = None  # a gait: each leg's share of a cycle (None: one leg)


# -- the steps -------------------------------------------------------------------------------


class SetGeometryStep(StepHeader):
    """Bring the bench to the configuration's link lengths."""

    kind: Literal["set_geometry"] = "set_geometry"
    params: SetGeometryParams


class PoseStep(StepHeader):
    """Move the foot to a planned pose."""

    kind: Literal["pose"] = "pose"
    params: PoseParams

    def pose_after(self) -> PlannedPose:
        """The pose this step reaches."""
        return self.params.pose


class ClampStep(StepHeader):
    """Clamp the foot to the rail."""

    kind: Literal["clamp"] = "clamp"
    params: ClampParams


class ReleaseStep(StepHeader):
    """Release the foot from the rail."""

    kind: Literal["release"] = "release"
    params: ClampParams


class RampCurrentStep(StepHeader):
    """Ramp the motor currents, holding the pose."""

    kind: Literal["ramp_current"] = "ramp_current"
    params: RampCurrentParams


class HoldStep(StepHeader):
    """Keep the present commands for a while."""

    kind: Literal["hold"] = "hold"
    params: DurationParams


class WaitStep(StepHeader):
    """Do nothing for a while (commands keep streaming)."""

    kind: Literal["wait"] = "wait"
    params: DurationParams


class PromptStep(StepHeader):
    """Ask the operator."""

    kind: Literal["prompt"] = "prompt"
    params: PromptParams


class SampleScaleStep(StepHeader):
    """Read the crane scale."""

    kind: Literal["sample_scale"] = "sample_scale"
    params: SampleScaleParams


class FollowPathStep(StepHeader):
    """Walk the foot around stance-and-swing cycles."""

    kind: Literal["follow_path"] = "follow_path"
    params: FollowPathParams

    def pose_after(self) -> PlannedPose:
        """The walk ends where it started: the stance's start."""
        return self.params.start_pose


PlanStep = Annotated[
    SetGeometryStep
    | PoseStep
    | ClampStep
    | ReleaseStep
    | RampCurrentStep
    | HoldStep
    | WaitStep
    | PromptStep
    | SampleScaleStep
    | FollowPathStep,
    Field(discriminator="kind"),
]
