"""The resolved plan: every step with its configuration, repeat, pose, currents and duration.

Nothing here moves anything; the runner executes a plan step by step, and the plan is attached
to the log as JSON so a run can be re-analysed without the files it came from.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from benchrig.model import LinkLengths

MOTORS: tuple[str, str] = ("A", "D")


@dataclass(frozen=True)
class PlannedPose:
    """A foot target solved by IK, with the motor positions through the rig's calibration."""

    foot_m: tuple[float, float]
    mode: str
    q_rad: dict[str, float]  # link angles A, B, C, D
    motor_position_rad: dict[str, float]  # motor shaft angles A, D
    condition_number: float
    max_fx_per_nm: float
    fx_torque_signs: tuple[int, int]  # [sign tau_A, sign tau_D] giving +F_x
    source: str  # "foot" or "stance_start"
    stance: dict[str, float] | None = None  # the stance it starts, when from stance_start
    branch: str = "down"  # forward-kinematics assembly of the pose


@dataclass(frozen=True)
class PlanStep:
    """One executable step (repeats unrolled), with its resolved parameters."""

    index: int
    kind: str
    label: str
    configuration: str
    repeat: int | None
    position: str  # file:line:column of the step in the protocol
    duration_s: float
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PlannedConfiguration:
    """A geometry to test, how to get there, and how its measurements are judged."""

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


@dataclass(frozen=True)
class Plan:
    """Everything the runner will do, resolved and checked before the first frame."""

    protocol: str
    rig: str
    simulated: bool
    configurations: list[PlannedConfiguration]
    steps: list[PlanStep]
    marginal_band: float
    control_rate_hz: float
    scale_sign: int
    torque_constant_nm_per_a: dict[str, float]
    calibration: dict[str, dict[str, float]]

    @property
    def duration_s(self) -> float:
        """Estimated duration of the whole run (operator time not counted)."""
        return sum(step.duration_s for step in self.steps)

    def configuration(self, name: str) -> PlannedConfiguration:
        """The planned configuration of that name."""
        return next(c for c in self.configurations if c.name == name)

    def to_json_dict(self) -> dict[str, Any]:
        """The plan as plain JSON data (attached to the log as ``plan.json``)."""
        data = asdict(self)
        data["duration_s"] = self.duration_s
        for config, planned in zip(data["configurations"], self.configurations, strict=True):
            config["lengths"] = planned.lengths.as_dict()
        return data
