"""The protocol language: configurations, steps and expectations (pydantic, unknown keys refused).

A step is written as a mapping with one key, the step's kind, e.g. ``- hold: {duration: 2 s}``.
Quantities may carry units (``15 cm``, ``1 A``, ``200 ms``); bare numbers are SI.
"""

from __future__ import annotations

import difflib
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, field_validator, model_validator

from benchrig.model import LINK_NAMES, PRESETS, WORKING_MODES
from benchrig.model.kinematics import WorkingMode
from benchrig.plan import STANCE_ENDS, Criterion, StanceEnd
from benchrig.protocol.expectations import WalkingExpectations
from benchrig.protocol.quantities import (
    Current,
    Duration,
    Force,
    Length,
    Mass,
    Ratio,
    StrictModel,
    Velocity,
)
from benchrig.units import parse_quantity

# --- configurations ---------------------------------------------------------------------------


class SetupPrompt(StrictModel):
    """The operator changes the geometry by hand (e.g. moves B and C to other holes)."""

    method: Literal["prompt"] = "prompt"
    text: str | None = Field(None, description="What to ask; by default the lengths to set.")


class SetupActuators(StrictModel):
    """The rig's stage and capstans move the actuated links; the rest must already match."""

    method: Literal["actuators"] = "actuators"


class SetupAuto(StrictModel):
    """Actuate what the rig can move, prompt the operator for the rest (the default)."""

    method: Literal["auto"] = "auto"


Setup = Annotated[SetupAuto | SetupPrompt | SetupActuators, Field(discriminator="method")]


class Tolerance(StrictModel):
    """How a measured F_x is judged against its prediction.

    ``criterion: en``: on the normalised error E_n = (measured - predicted) / √(U_m² + U_p²)
    with both expanded uncertainties (k = 2): |E_n| <= 1 passes. ``criterion: tolerance``: within
    max(abs, rel x |prediction|) of the prediction. Unset in a configuration's ``expect``: the
    protocol default's criterion; unset there: ``tolerance``.
    """

    criterion: Criterion | None = Field(
        None, description="en (normalised error with uncertainties) or tolerance (abs/rel)."
    )
    abs: Force = Field(2.0, ge=0.0, description="Absolute tolerance, N.")
    rel: Ratio = Field(0.10, ge=0.0, le=1.0, description="Relative tolerance, fraction.")


class Configuration(StrictModel):
    """One geometry of the leg to test: a preset of the paper, with optional overrides."""

    name: str = Field(min_length=1, description="Name used in the report and the log.")
    preset: str = Field("baseline", description="One of the paper's nine presets.")
    lengths: dict[str, Length] = Field(
        default_factory=dict, description="Overrides of single lengths, e.g. {N: 13 cm}."
    )
    setup: Setup = Field(default_factory=SetupAuto, description="How the bench gets there.")
    expect: Tolerance | None = Field(None, description="Overrides the default tolerance.")
    expect_walking: WalkingExpectations | None = Field(
        None, description="Walking expectations of this configuration, each over the default's."
    )
    steps: list[Step] | None = Field(
        None,
        description="This configuration's own steps, in place of the protocol's (a biped walks "
        "in search mode, morphs, then drags in rescue mode).",
    )

    @field_validator("steps", mode="before")
    @classmethod
    def _tag(cls, value: Any) -> Any:
        return tag_steps(value)

    @field_validator("preset")
    @classmethod
    def _known_preset(cls, value: str) -> str:
        if value not in PRESETS:
            hint = difflib.get_close_matches(value, PRESETS, n=1)
            tip = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ValueError(f"unknown preset {value!r}{tip}; presets: {', '.join(PRESETS)}")
        return value

    @field_validator("lengths")
    @classmethod
    def _known_links(cls, value: dict[str, float]) -> dict[str, float]:
        for link, length in value.items():
            if link not in LINK_NAMES:
                raise ValueError(f"unknown link {link!r}; links are {', '.join(LINK_NAMES)}")
            if length < 0:
                raise ValueError(f"length of {link} must be >= 0 m, got {length:g} m")
        return value


# --- steps ------------------------------------------------------------------------------------


def check_mode(value: object) -> object:
    """A working mode of ``benchrig.model`` (``-+`` ...), else a ValueError naming them (a value
    that is not text is left to the type check)."""
    if isinstance(value, str) and value not in WORKING_MODES:
        raise ValueError(f"unknown working mode {value!r}; modes: {', '.join(WORKING_MODES)}")
    return value


#: An IK working mode, with the modes named when it is not one.
Mode = Annotated[WorkingMode, BeforeValidator(check_mode)]


def check_stance_end(value: object) -> object:
    """``-x`` or ``+x``; the numbers of older protocols (the sweep's sign) are refused with the
    end they meant, since the same word now names the other end."""
    if isinstance(value, int | float) and not isinstance(value, bool) and value in (-1, 1):
        meant = "+x" if value < 0 else "-x"
        raise ValueError(
            f"direction {value:+g} is the old sweep sign; direction now names the end where "
            f"the stance starts: write {meant!r} for what {value:+g} meant (the foot starting "
            f"at the {meant} end)"
        )
    if value not in STANCE_ENDS:
        raise ValueError(f"direction is -x or +x, the end where the stance starts, got {value!r}")
    return value


class StanceStart(StrictModel):
    """The start of the configuration's best flat stance (``benchrig.model.best_stance``),
    resolution-converged: the grid's best rows are refined in continuous coordinates."""

    stride: Length = Field(0.08, gt=0.0, description="Length of the flat stance.")
    kappa_max: float | None = Field(
        None, gt=1.0, description="Condition ceiling of the stance; default: the rig's."
    )
    direction: Annotated[StanceEnd, BeforeValidator(check_stance_end)] = Field(
        "+x",
        description="The end where the stance starts: +x (the foot sweeps towards -x) or -x.",
    )
    clearance: Length = Field(
        0.0, ge=0.0, description="Swing height that must fit above the stance (usable)."
    )
    resolution: Length = Field(0.001, gt=0.0, description="Grid step of the search.")
    friction: float | None = Field(
        None,
        gt=0.0,
        le=3.0,
        description="A stance for dragging: the greatest mean F_x the foot pushes without "
        "slipping at F_x = friction x F_N (the paper's criterion); default: the greatest "
        "unconstrained max-|F_x|.",
    )


class SetGeometryStep(StrictModel):
    """Bring the bench to the current configuration's link lengths."""

    kind: Literal["set_geometry"] = "set_geometry"


class PoseStep(StrictModel):
    """Move the foot to a target by IK along a smooth joint trajectory (position + velocity)."""

    kind: Literal["pose"] = "pose"
    foot: tuple[Length, Length] | None = Field(None, description="Foot target [x, y].")
    stance_start: StanceStart | None = Field(None, description="Or the best stance's start.")
    mode: Mode = Field("-+", description="IK working mode.")
    speed: Velocity = Field(0.1, gt=0.0, le=2.0, description="Peak foot speed of the approach.")

    @model_validator(mode="after")
    def _one_target(self) -> PoseStep:
        if (self.foot is None) == (self.stance_start is None):
            raise ValueError("give exactly one target: foot: [x, y] or stance_start: {...}")
        return self


class ClampStep(StrictModel):
    """Clamp the foot to the rail (operator prompt, or the rig's clamp actuator)."""

    kind: Literal["clamp"] = "clamp"
    method: Literal["prompt", "actuator"] = "prompt"
    text: str | None = None


class ReleaseStep(StrictModel):
    """Release the foot from the rail."""

    kind: Literal["release"] = "release"
    method: Literal["prompt", "actuator"] = "prompt"
    text: str | None = None


def _current_target(value: Any) -> float | dict[str, float]:
    """A current magnitude, or one per motor as {A: .., D: ..}."""
    if isinstance(value, dict):
        unknown = [k for k in value if k not in ("A", "D")]
        if unknown:
            raise ValueError(f"unknown motor {unknown[0]!r}; motors are A and D")
        if set(value) != {"A", "D"}:
            raise ValueError("give a current for both motors, {A: .., D: ..}, or one for both")
        return {k: _current_magnitude(v) for k, v in value.items()}
    return _current_magnitude(value)


def _current_magnitude(value: Any) -> float:
    if not isinstance(value, str | int | float) or isinstance(value, bool):
        raise ValueError(f"expected a current such as '1 A', got {value!r}")
    current = parse_quantity(value, "current")
    if current < 0:
        raise ValueError("currents are magnitudes (>= 0 A); the direction gives the signs")
    return current


def _ramp_direction(value: Any) -> str | tuple[int, int]:
    if value == "max_fx":
        return "max_fx"
    if isinstance(value, list | tuple) and len(value) == 2 and all(v in (-1, 1) for v in value):
        return (int(value[0]), int(value[1]))
    raise ValueError(f"direction is 'max_fx' or torque signs [sA, sD] of +1/-1, got {value!r}")


CurrentTarget = Annotated[
    float | dict[str, float],
    BeforeValidator(
        _current_target, json_schema_input_type=Current | dict[Literal["A", "D"], Current]
    ),
]
RampDirection = Annotated[
    str | tuple[int, int],
    BeforeValidator(
        _ramp_direction,
        json_schema_input_type=Literal["max_fx"] | tuple[Literal[-1, 1], Literal[-1, 1]],
    ),
]


class RampCurrentStep(StrictModel):
    """Ramp the motor currents linearly to a target over a duration, holding the pose.

    ``direction: max_fx`` picks the torque signs that maximise the cable pull from the Jacobian
    at the pose; ``[sA, sD]`` gives them explicitly. Currents are magnitudes.
    """

    kind: Literal["ramp_current"] = "ramp_current"
    to: CurrentTarget = Field(description="Target current magnitude, both or {A: .., D: ..}.")
    duration: Duration = Field(gt=0.0, description="Ramp time.")
    direction: RampDirection = Field("max_fx", description="max_fx, or torque signs [sA, sD].")

    def current_a(self, motor: str) -> float:
        """Target current magnitude of one motor, A."""
        return self.to[motor] if isinstance(self.to, dict) else self.to


class HoldStep(StrictModel):
    """Keep the present commands for a duration."""

    kind: Literal["hold"] = "hold"
    duration: Duration = Field(gt=0.0)


class SampleScaleStep(StrictModel):
    """Read the crane scale: n stable samples, or every sample over a duration."""

    kind: Literal["sample_scale"] = "sample_scale"
    samples: int | None = Field(None, ge=1, le=10_000)
    duration: Duration | None = Field(None, gt=0.0)
    wait_stable: bool = Field(True, description="Only stable readings count.")
    timeout: Duration = Field(5.0, gt=0.0, description="Give up (fault) after this long.")
    peak: bool = Field(
        False,
        description="The readings are the display's peak-hold value: compared with the "
        "largest prediction over the hold, not its mean (a manual scale, samples: N).",
    )

    @model_validator(mode="after")
    def _one_amount(self) -> SampleScaleStep:
        if (self.samples is None) == (self.duration is None):
            raise ValueError("give exactly one of samples: N or duration: T")
        if self.peak and self.samples is None:
            raise ValueError("peak: true reads the peak-hold value: give samples: N, not duration")
        return self


class PromptStep(StrictModel):
    """Ask the operator something and wait for the answer."""

    kind: Literal["prompt"] = "prompt"
    text: str = Field(min_length=1)


class WaitStep(StrictModel):
    """Do nothing (commands keep streaming) for a duration."""

    kind: Literal["wait"] = "wait"
    duration: Duration = Field(gt=0.0)


class LoadSpec(StrictModel):
    """What the carriage drags through the crane scale: a mass on its surface."""

    mass: Mass = Field(ge=0.0, description="The load, e.g. 5 lb (0: the carriage alone).")
    static_friction: float = Field(0.0, ge=0.0, le=3.0, description="Of the load on its surface.")
    kinetic_friction: float = Field(0.0, ge=0.0, le=3.0, description="While it slides.")

    @model_validator(mode="after")
    def _kinetic_below_static(self) -> LoadSpec:
        if self.kinetic_friction > self.static_friction:
            raise ValueError(
                f"kinetic_friction {self.kinetic_friction:g} is above static_friction "
                f"{self.static_friction:g}"
            )
        return self


class FollowPathStep(StrictModel):
    """Walk the foot around a stance-and-swing path: flat constant-velocity stance, then a swing.

    Positions come from IK, velocities from J^-1 times the foot velocity. With a ``load`` the
    foot walks on the rail's carriage and drags the load through the crane scale (the operator
    lowers the leg onto the carriage and hooks the load first); without, it walks in the air.
    """

    kind: Literal["follow_path"] = "follow_path"
    stance: StanceStart = Field(default_factory=StanceStart, description="Where the stance is.")
    stance_duration: Duration = Field(1.0, gt=0.0)
    swing_duration: Duration = Field(0.6, gt=0.0)
    swing_height: Length = Field(0.03, gt=0.0)
    cycles: int = Field(3, ge=1, le=1000)
    mode: Mode = "-+"
    load: LoadSpec | None = Field(None, description="Walk on the carriage, dragging this load.")


class GaitStep(FollowPathStep):
    """Walk every leg of the rig along the stance-and-swing path, each a share of a cycle
    later than the one before (``phase_offset`` 0.5: an alternating gait). With a ``load`` the
    body is lowered so every foot walks on its own carriage, the carriages pulling the load."""

    kind: Literal["gait"] = "gait"  # type: ignore[assignment]
    phase_offset: float = Field(
        0.5, ge=0.0, lt=1.0, description="Each leg this share of a cycle after the previous."
    )


class MorphStep(StrictModel):
    """Change every leg to the configuration's link lengths (N by the stage, B and C by the
    capstans) while every motor holds its leg at a pose that stays assembled, usable and
    within the motors' windows all through the change."""

    kind: Literal["morph"] = "morph"


class RepeatStep(StrictModel):
    """Run the nested steps n times (the repeat index is recorded with every event)."""

    kind: Literal["repeat"] = "repeat"
    times: int = Field(ge=1, le=10_000)
    steps: list[Step] = Field(min_length=1)


Step = Annotated[
    SetGeometryStep
    | PoseStep
    | ClampStep
    | ReleaseStep
    | RampCurrentStep
    | HoldStep
    | SampleScaleStep
    | PromptStep
    | WaitStep
    | FollowPathStep
    | GaitStep
    | MorphStep
    | RepeatStep,
    Field(discriminator="kind"),
]

STEP_KINDS: tuple[str, ...] = (
    "set_geometry",
    "pose",
    "clamp",
    "release",
    "ramp_current",
    "hold",
    "sample_scale",
    "prompt",
    "wait",
    "follow_path",
    "gait",
    "morph",
    "repeat",
)


def tag_steps(value: Any) -> Any:
    """Turn ``[{kind: {params}}]`` into ``[{"kind": kind, **params}]``, recursively.

    Items that are not of that form are left as they are, so pydantic reports each of them at
    its own position (the loader words those errors, with "did you mean" for unknown kinds).
    """
    if not isinstance(value, list):
        return value
    return [_tag_step(item) for item in value]


def _tag_step(item: Any) -> Any:
    if not (isinstance(item, dict) and len(item) == 1):
        return item
    ((kind, params),) = item.items()
    params = {} if params is None else params
    if not isinstance(params, dict) or "kind" in params:
        return item
    params = dict(params)
    if kind == "repeat" and "steps" in params:
        params["steps"] = tag_steps(params["steps"])
    return {"kind": kind, **params}


# --- the protocol -----------------------------------------------------------------------------


class PublishedResult(StrictModel):
    """A force published for a configuration (e.g. the paper's), shown beside ours."""

    force: Force
    uncertainty: Force = 0.0
    source: str = ""


class Expectations(StrictModel):
    """How measured F_x is judged against the model's prediction, and how walks are judged."""

    default: Tolerance = Field(default_factory=Tolerance)
    walking: WalkingExpectations | None = Field(
        None, description="Walking expectations of every configuration that walks."
    )
    marginal_band: Ratio = Field(
        0.2,
        ge=0.0,
        lt=1.0,
        description="MARGINAL when the error uses more than (1 - band) of the tolerance.",
    )


class Protocol(StrictModel):
    """A test protocol: which geometries, what to do in each, and how to judge the result."""

    protocol: str = Field(min_length=1, description="Name of the protocol.")
    version: Literal[1] = 1
    description: str = ""
    configurations: list[Configuration] = Field(min_length=1)
    steps: list[Step] = Field(
        default_factory=list,
        description="Run for every configuration in order (a configuration's own steps "
        "replace them).",
    )
    expectations: Expectations = Field(default_factory=Expectations)
    published: dict[str, PublishedResult] = Field(
        default_factory=dict, description="Published forces by configuration name (informational)."
    )

    @field_validator("steps", mode="before")
    @classmethod
    def _tag(cls, value: Any) -> Any:
        return tag_steps(value)

    @model_validator(mode="after")
    def _unique_names(self) -> Protocol:
        names = [c.name for c in self.configurations]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"configuration names must be unique: {', '.join(duplicates)}")
        bare = [c.name for c in self.configurations if not (c.steps or self.steps)]
        if bare:
            raise ValueError(
                f"configuration {bare[0]!r} has no steps: give the protocol's steps, or its own"
            )
        unknown = [n for n in self.published if n not in names]
        if unknown:
            raise ValueError(f"published results for unknown configurations: {', '.join(unknown)}")
        return self


Configuration.model_rebuild()
