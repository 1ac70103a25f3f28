"""Predictions the plan makes before anything moves, with their uncertainty and sensitivity.

``planned_state`` turns a planned pose and the link currents of a ramp into the motor readings a
rig would report there (``benchrig.model.uncertainty.ConfigurationState``), so the planner and the
report propagate the same model through the same budget. ``planned_poses`` lists every planned
pose with the largest prediction made at it; ``sensitivity_warnings`` says which poses sit where
1 mm of foot error moves the prediction by more than the rig allows.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from benchrig.model import (
    ConfigurationState,
    LinkLengths,
    MotorModel,
    MotorReading,
    Propagated,
    assembly_branch,
    inverse_kinematics,
    propagate,
)
from benchrig.plan.document import Plan
from benchrig.plan.steps import (
    MOTORS,
    EndPrediction,
    FollowPathStep,
    Frozen,
    PlannedPose,
    PlanStep,
    Point,
    PoseStep,
    RampCurrentStep,
    StanceInfo,
)
from benchrig.plan.uncertainty import PlanUncertainty


def planned_state(
    name: str,
    lengths: LinkLengths,
    foot_m: Point,
    mode: str,
    link_current_a: Mapping[str, float],
    motors: Mapping[str, MotorModel],
    scale_sign: float,
) -> ConfigurationState:
    """What the motors would report holding the foot at ``foot_m`` with these link-frame
    currents: positions and currents in each motor's own frame, through its calibration."""
    state = inverse_kinematics(lengths, foot_m[0], foot_m[1], mode)
    q_link = {"A": float(state.q_a), "D": float(state.q_d)}
    readings = {}
    for motor in MOTORS:
        cal = motors[motor].calibration
        readings[motor] = MotorReading(
            position_rad=cal.motor_position(q_link[motor]),
            current_a=cal.to_motor(link_current_a[motor]),
            offset_rad=cal.offset_rad,
            direction=cal.direction,
            torque_constant_nm_per_a=motors[motor].torque_constant_nm_per_a,
        )
    return ConfigurationState(name, lengths, readings, scale_sign, str(assembly_branch(state)))


def predict_planned(state: ConfigurationState, uncertainty: PlanUncertainty) -> Propagated:
    """The scale reading the model predicts for a planned state, with its uncertainty (always by
    linear propagation: the planner needs one number per ramp, fast)."""
    return propagate(state, uncertainty.budget(), method="linear")


class PlannedPosePrediction(Frozen):
    """One planned pose with the largest prediction made at it (None: no current there)."""

    step_index: int
    configuration: str
    foot_m: Point
    condition_number: float
    max_fx_per_nm: float
    sensitivity_per_mm: float | None
    predicted_scale_n: float | None
    prediction_u_n: float | None
    stance: StanceInfo | None
    other_end: EndPrediction | None


def _posing(step: PlanStep) -> PlannedPose | None:
    return step.pose_after() if isinstance(step, PoseStep | FollowPathStep) else None


def _largest_ramp(steps: Sequence[PlanStep]) -> RampCurrentStep | None:
    ramps = [s for s in steps if isinstance(s, RampCurrentStep)]
    return max(ramps, key=lambda s: s.params.predicted_scale_n, default=None)


def planned_poses(plan: Plan) -> list[PlannedPosePrediction]:
    """Every pose of the plan, each with the largest scale prediction of the ramps at it."""
    out: list[PlannedPosePrediction] = []
    steps = plan.steps
    for i, step in enumerate(steps):
        pose = _posing(step)
        if pose is None:
            continue
        following = []
        for later in steps[i + 1 :]:
            if _posing(later) is not None or later.configuration != step.configuration:
                break
            following.append(later)
        ramp = _largest_ramp(following)
        loaded = ramp is not None and ramp.params.predicted_scale_n > 0.0
        out.append(
            PlannedPosePrediction(
                step_index=step.index,
                configuration=step.configuration,
                foot_m=pose.foot_m,
                condition_number=pose.condition_number,
                max_fx_per_nm=pose.max_fx_per_nm,
                sensitivity_per_mm=pose.sensitivity_per_mm,
                predicted_scale_n=ramp.params.predicted_scale_n if loaded and ramp else None,
                prediction_u_n=ramp.params.predicted_scale_u_n if loaded and ramp else None,
                stance=pose.stance,
                other_end=ramp.params.other_end if loaded and ramp else None,
            )
        )
    return out


def sensitivity_warnings(plan: Plan) -> list[str]:
    """One line per planned pose with a prediction (a pull ramps the current there) that moves
    more than the rig's ``limits.prediction_sensitivity_max`` per mm of foot error."""
    limit = plan.prediction_sensitivity_max_per_mm
    out = []
    for pose in planned_poses(plan):
        s = pose.sensitivity_per_mm
        if pose.predicted_scale_n is not None and s is not None and s > limit:
            out.append(
                f"{pose.configuration}: the planned pose ({pose.foot_m[0]:.4f}, "
                f"{pose.foot_m[1]:.4f}) m is sensitive: 1 mm of foot error moves the "
                f"prediction by {s * 100:.1f} % (the rig's prediction_sensitivity_max is "
                f"{limit * 100:g} %)"
            )
    return out
