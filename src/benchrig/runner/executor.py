"""Executes plan steps on a bench: each step swaps the streamer's program, waits, records.

The step thread never talks to the motors directly: the streamer does, continuously. Steps read
the scale, drive the stage, ask the operator, and write step, geometry and prediction events.
Torque constants and calibration come from the plan being run (``Plan.motors``); the rig file
gives the limits and gains.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from benchrig.devices import ManualScale, MotorState, ScaleReading
from benchrig.errors import DeviceError, DeviceTimeout, FaultError, LimitError, UnreachablePose
from benchrig.model import (
    LinkLengths,
    MotorModel,
    foot_force_at_joints,
    forward_kinematics,
    inverse_kinematics,
    wrap_angle,
)
from benchrig.model.kinematics import AssemblyBranch
from benchrig.model.legs import joint_map
from benchrig.model.paths import JointPath, min_jerk, walk_cycle
from benchrig.plan import (
    MOTORS,
    ClampStep,
    FollowPathStep,
    HoldStep,
    Plan,
    PlannedPose,
    PlanStep,
    Point,
    PoseStep,
    PromptStep,
    RampCurrentStep,
    ReleaseStep,
    SampleScaleStep,
    SetGeometryStep,
    WaitStep,
)
from benchrig.protocol.estimate import (
    PATH_RATE_HZ,
    POSE_SETTLE_S,
    joint_move_s,
    speed_limited_line,
)
from benchrig.protocol.rig_schema import MotorSpec
from benchrig.runner import prompts
from benchrig.runner.bench import Ask, Bench, Operator, Sink, as_operator
from benchrig.runner.gait import ground_action as _ground_action
from benchrig.runner.gait import hold_through_morph, walk_gait
from benchrig.runner.gait import unwrap_to as _unwrap_to
from benchrig.runner.hold_guard import HoldGuard
from benchrig.runner.operator import Prompt
from benchrig.runner.programs import (
    CurrentRamp,
    HoldPosition,
    LegPrograms,
    Limp,
    TorqueCeiling,
    TrackPath,
)
from benchrig.runner.prompting import Asked, PromptDesk
from benchrig.runner.readings import TypedSampling
from benchrig.runner.streamer import Streamer

log = logging.getLogger(__name__)

#: Window over which CAN error frames are counted for the bus-fault interlock.
ERROR_WINDOW_S = 0.5
#: Foot speed of the approach to a walk's start (m/s).
WALK_APPROACH_SPEED_M_S = 0.1
#: Below this current (A) on both motors a clamped foot pushes on nothing worth checking.
IDLE_CURRENT_A = 0.05
#: How long the current is ramped down when the hold limit of a prompt runs out (s).
HOLD_LIMIT_RAMP_S = 0.3
#: A walk's commands ask for at most this share of the rig's torque (and current) limit at the
#: last reported state, so the motor's own reply stays within it between two commands.
WALK_TORQUE_SHARE = 0.85


@dataclass(frozen=True)
class LivePrediction:
    """F = J^-T(q) tau at one moment, from the reported motor states (``/model/prediction``)."""

    fx_n: float
    fy_n: float
    scale_force_n: float
    q_rad: dict[str, float]
    tau_nm: dict[str, float]
    condition_number: float

    def message(self) -> dict[str, float]:
        """The model fields of a ``/model/prediction`` message."""
        return {
            "fx_n": self.fx_n,
            "fy_n": self.fy_n,
            "scale_force_n": self.scale_force_n,
            "q_a_rad": self.q_rad["A"],
            "q_d_rad": self.q_rad["D"],
            "tau_a_nm": self.tau_nm["A"],
            "tau_d_nm": self.tau_nm["D"],
            "condition_number": self.condition_number,
        }


def predict_from_states(
    lengths: LinkLengths,
    states: Mapping[str, MotorState],
    motors: Mapping[str, MotorModel],
    scale_sign: int,
    branch: AssemblyBranch = "down",
) -> LivePrediction:
    """F = J^-T(q) tau with q and tau from the reported positions and currents through each
    motor's model (calibration and torque constant)."""
    q = {m: motors[m].link_angle(states[m].position_rad) for m in MOTORS}
    tau = {m: motors[m].link_torque_nm(states[m].current_a) for m in MOTORS}
    force = foot_force_at_joints(lengths, q["A"], q["D"], tau["A"], tau["D"], branch)
    fx, fy = float(force.fx_n[0]), float(force.fy_n[0])
    return LivePrediction(fx, fy, max(0.0, scale_sign * fx), q, tau, float(force.condition[0]))


class StepExecutor:
    """Runs the steps of one plan on one bench, in order."""

    def __init__(self, plan: Plan, bench: Bench, streamer: Streamer, sink: Sink, ask: Ask) -> None:
        self.plan = plan
        self.bench = bench
        self.streamer = streamer
        self.sink = sink
        self.ask: Operator = as_operator(ask)
        self.motors: dict[str, MotorModel] = plan.motors
        self.lengths = LinkLengths(**bench.rig.geometry)
        self.pose: PlannedPose | None = None  # the planned pose in effect
        self.legs: tuple[str, ...] = plan.leg_names
        self.motor_current_a = dict.fromkeys(plan.motors, 0.0)
        self.held_motor_position: dict[str, float] = {}
        self.clamped = False
        self._error_history: list[tuple[float, int]] = []
        self.sample_index = 0
        self.desk = PromptDesk(self.ask, sink, streamer.check)
        self.repeats = _repeats_per_configuration(plan)
        #: Time the present current has been held waiting for a person, over its prompts.
        self.held_waiting_s = 0.0

    # -- helpers --------------------------------------------------------------------------------

    def motor_spec(self, motor: str) -> MotorSpec:
        """The rig file entry of one motor (its limits and gains)."""
        return self.bench.rig.motors[motor]

    def gains(
        self, which: Literal["pose", "hold", "walk"], leg: str = ""
    ) -> tuple[dict[str, float], dict[str, float]]:
        """MIT gains (kp, kd per joint of ``leg``) of the rig for ``pose``, ``hold`` or ``walk``."""
        specs = {m: self.motor_spec(name) for m, name in joint_map(leg).items()}
        if which == "pose":
            return {m: s.pose_kp for m, s in specs.items()}, {
                m: s.pose_kd for m, s in specs.items()
            }
        if which == "walk":
            return {m: s.walk_kp for m, s in specs.items()}, {
                m: s.walk_kd for m, s in specs.items()
            }
        return {m: s.hold_kp for m, s in specs.items()}, {m: s.hold_kd for m, s in specs.items()}

    def walk_ceiling(self, leg: str = "") -> TorqueCeiling:
        """The torque a walk's commands stay within (per joint of ``leg``): a share of each
        motor's torque limit and of its current limit through the plan's torque constant."""
        ceiling = {}
        names = joint_map(leg)
        for m, name in names.items():
            limits = self.motor_spec(name).limits
            by_current = limits.current * self.motors[name].torque_constant_nm_per_a
            ceiling[m] = WALK_TORQUE_SHARE * min(limits.torque, by_current)
        horizon = 2.0 / self.bench.rig.control_rate  # a command and one late cycle
        return TorqueCeiling(ceiling, lambda joint: self.bench.motors[names[joint]].state, horizon)

    def measured_link_angles(self, leg: str = "") -> dict[str, float]:
        """Link angles of A and D of ``leg`` from the latest motor replies through the plan's
        calibration, by joint."""
        states = self.latest_states(leg)
        names = joint_map(leg)
        return {m: self.motors[names[m]].link_angle(s.position_rad) for m, s in states.items()}

    def latest_states(self, leg: str = "") -> dict[str, MotorState]:
        """The newest reply of each motor of ``leg``, by joint."""
        states = {}
        for m, name in joint_map(leg).items():
            state = self.bench.motors[name].state
            if state is None:
                raise DeviceError(f"motor {name} has not answered yet")
            states[m] = state
        return states

    def event(self, step: PlanStep, event: str, ok: bool | None = None, detail: str = "") -> None:
        """A ``/protocol/step`` start or end event."""
        self.sink.write(
            "/protocol/step",
            {
                "event": event,
                "index": step.index,
                "kind": step.kind,
                "label": step.label,
                "configuration": step.configuration,
                "repeat": step.repeat,
                "ok": ok,
                "detail": detail,
            },
        )

    def where(self, step: PlanStep) -> prompts.Where:
        """The configuration and repeat (k of n) a step runs in, as prompts say it."""
        return prompts.Where(step.configuration, step.repeat, self.repeats[step.configuration])

    def prompt(self, step: PlanStep, text: str, action: str | None) -> str:
        """Ask the operator to do something and confirm (commands keep streaming meanwhile);
        the question and the answer go to the log."""
        prompt = Prompt(prompts.confirmation(self.where(step), text), action, "confirm")
        asked = self.desk.ask(step, prompt, self.hold_guard(reading_wanted=False))
        self.after_prompt(asked)
        self.desk.record(step, asked, "confirmed")
        self.streamer.check()
        return asked.answer.text

    def holding(self) -> bool:
        """Current flows (a clamped pull is held)."""
        return any(abs(v) >= IDLE_CURRENT_A for v in self.motor_current_a.values())

    def hold_guard(self, *, reading_wanted: bool) -> HoldGuard | None:
        """A guard bounding the time the present current is held waiting for a person (over
        all the prompts of this hold) by the rig's ``limits.hold_while_prompting``; None when
        no current flows."""
        if not self.holding():
            return None
        held = dict(self.motor_current_a)
        limit_s = self.bench.rig.limits.hold_while_prompting
        _, kd = self.gains("hold")
        ramp = CurrentRamp(held, dict.fromkeys(MOTORS, 0.0), HOLD_LIMIT_RAMP_S, self.motors, kd)
        notice = prompts.hold_limit_notice(limit_s, reading_wanted)

        def expired() -> None:
            self.sink.write(
                "/run/event", {"level": "warning", "source": "hold limit", "message": notice}
            )

        left_s = max(0.0, limit_s - self.held_waiting_s)
        return HoldGuard(self.streamer, ramp, left_s, notice, expired)

    def after_prompt(self, asked: Asked) -> None:
        """Once answered: count the time the current was held waiting; if the hold limit
        ramped it down meanwhile, let the ramp end and hold the pose at zero current, as a
        ramp to 0 A does."""
        if self.holding():
            self.held_waiting_s += (asked.answered_ns - asked.asked_ns) / 1e9
        if asked.held_until_ns is None:
            return
        self.streamer.wait_program_done()
        self._hold_at_zero_current()

    def _hold_at_zero_current(self) -> None:
        self.motor_current_a = dict.fromkeys(MOTORS, 0.0)
        self.held_waiting_s = 0.0
        if self.pose is not None:
            kp, kd_pose = self.gains("pose")
            self.streamer.set_program(HoldPosition(dict(self.held_motor_position), kp, kd_pose))

    def predict(self, states: Mapping[str, MotorState]) -> LivePrediction:
        """The model's foot force for these motor states, at the pose in effect."""
        branch: AssemblyBranch = self.pose.branch if self.pose else "down"
        return predict_from_states(
            self.lengths, states, self.motors, self.bench.rig.scale.sign, branch
        )

    def check_interlock(self, states: dict[str, MotorState]) -> None:
        """Live foot-force ceiling from the reported currents at the reported pose (called by
        the streamer every few cycles)."""
        self._check_bus_errors()
        self.sink.check()  # the recorder still writes (a full disk stops the run)
        if not self.clamped or all(abs(s.current_a) < IDLE_CURRENT_A for s in states.values()):
            return  # a free foot pushes on nothing
        try:
            prediction = self.predict(states)
        except (UnreachablePose, FloatingPointError):
            return
        force = math.hypot(prediction.fx_n, prediction.fy_n)
        ceiling = self.bench.rig.limits.foot_force_max
        if force > ceiling:
            raise LimitError(
                f"foot force {force:.1f} N (from the motor currents) above the "
                f"rig's ceiling {ceiling:g} N"
            )

    def _check_bus_errors(self) -> None:
        """A burst of CAN error frames (``error_frames_max`` within 0.5 s) is a bus fault."""
        now, count = time.monotonic(), self.bench.error_frames()
        history = self._error_history
        history.append((now, count))
        while history and now - history[0][0] > ERROR_WINDOW_S:
            history.pop(0)
        burst = count - history[0][1]
        limit = self.bench.rig.can.error_frames_max
        if burst >= limit:
            raise DeviceError(
                f"CAN bus fault: {burst} error frames within {ERROR_WINDOW_S:g} s "
                f"(limit {limit}); check wiring, termination and bitrate"
            )

    # -- entry ----------------------------------------------------------------------------------

    def run(self, step: PlanStep) -> None:
        """Execute one step, with its start and end events."""
        self.event(step, "start")
        started = time.monotonic()
        try:
            detail = self._dispatch(step)
        except BaseException as err:
            self.event(step, "end", ok=False, detail=f"{type(err).__name__}: {err}")
            raise
        self.event(step, "end", ok=True, detail=detail or f"{time.monotonic() - started:.2f} s")

    def _dispatch(self, step: PlanStep) -> str:
        """The handler of the step's kind; returns the detail its end event reports."""
        match step:
            case SetGeometryStep():
                return self._do_set_geometry(step)
            case PoseStep():
                return self._do_pose(step)
            case ClampStep():
                return self._do_clamp(step)
            case ReleaseStep():
                return self._do_release(step)
            case RampCurrentStep():
                return self._do_ramp_current(step)
            case HoldStep() | WaitStep():
                return self._do_hold(step)
            case PromptStep():
                return self._do_prompt(step)
            case SampleScaleStep():
                return self._do_sample_scale(step)
            case FollowPathStep():
                return self._do_follow_path(step)

    # -- geometry -------------------------------------------------------------------------------

    def _do_set_geometry(self, step: SetGeometryStep) -> str:
        target = step.params.lengths_m.as_dict()
        if step.params.hold_link_rad is not None:
            hold_through_morph(self, step.params.hold_link_rad)  # every leg held, alive
        else:
            self.streamer.set_program(Limp())  # let the linkage follow the moving links
        self._move_stage(step.params.axis_moves_mm)
        if step.params.prompt:
            self.prompt(
                step,
                step.params.prompt,
                "set_lengths " + " ".join(f"{k}={v:.6g}" for k, v in target.items()),
            )
        self.lengths = step.params.lengths_m
        self.pose = None
        self.sink.write(
            "/protocol/geometry", {"configuration": step.configuration, "lengths_m": target}
        )
        return "geometry " + " ".join(f"{k}={v * 100:g}cm" for k, v in target.items())

    def _move_stage(self, moves: Mapping[str, float]) -> None:
        """Move the stage axes to their targets (mm) together, and wait for all of them."""
        if not moves:
            return
        stage = self.bench.stage
        if stage is None:
            raise FaultError("the plan moves stage axes but the rig has no stage")
        timeout = self.bench.rig.stage.timeout if self.bench.rig.stage else 30.0
        for axis, target_mm in moves.items():
            stage.axis(axis).check_target(target_mm)
        for axis, target_mm in moves.items():
            stage.axis(axis).move_to(target_mm, wait=False)
        deadline = time.monotonic() + timeout
        for axis in moves:
            stage.axis(axis).wait_idle(max(0.1, deadline - time.monotonic()))
            self.streamer.check()

    # -- poses ----------------------------------------------------------------------------------

    def _approach(self, target_foot: Point, mode: str, speed: float, leg: str = "") -> JointPath:
        """A path of ``leg`` from its measured pose to ``target_foot``: a straight foot line when
        the leg is already in the target's working mode, else a joint-space move; angles
        unwrapped to the motors' present turn, and every sample checked against the windows."""
        q_now = self.measured_link_angles(leg)
        target = inverse_kinematics(self.lengths, target_foot[0], target_foot[1], mode)
        path = self._foot_line(q_now, target_foot, mode, speed)
        if path is not None and not self._inside_windows(path, leg):
            path = None  # the line would wind a motor out of its window: turn the other way
        if path is None:
            path = self.joint_move(
                {m: float(getattr(target, f"q_{m.lower()}")) for m in MOTORS}, leg
            )
        self._check_windows(path, leg)
        return path

    def joint_move(self, goal_link_rad: Mapping[str, float], leg: str = "") -> JointPath:
        """A joint-space move of ``leg`` to these link angles (by joint), on the turns that keep
        its motors in their windows, checked to assemble on the way and against the windows."""
        q_now = self.measured_link_angles(leg)
        goal = {
            m: self._goal_turn(name, goal_link_rad[m], q_now[m])
            for m, name in joint_map(leg).items()
        }
        path = _joint_move(self.lengths, q_now, goal)
        self._check_windows(path, leg)
        return path

    def _goal_turn(self, motor: str, link_rad: float, now_rad: float) -> float:
        """The whole turn of a goal link angle that keeps the motor inside its window, nearest
        the present angle (the planner checked that one exists)."""
        low, high = self.motor_spec(motor).limits.position
        cal = self.motors[motor].calibration
        candidates = [link_rad + 2.0 * np.pi * k for k in range(-2, 3)]
        inside = [q for q in candidates if low <= cal.motor_position(q) <= high]
        return min(inside or candidates, key=lambda q: abs(q - now_rad))

    def _inside_windows(self, path: JointPath, leg: str = "") -> bool:
        try:
            self._check_windows(path, leg)
        except FaultError:
            return False
        return True

    def _foot_line(
        self, q_now: dict[str, float], target_foot: Point, mode: str, speed: float
    ) -> JointPath | None:
        """The straight foot line to the target at a speed no joint finds too fast, unwrapped to
        the present joint angles; None when the leg is not on it (another working mode)."""
        try:
            here = forward_kinematics(self.lengths, q_now["A"], q_now["D"], "down")
        except UnreachablePose:
            return None  # e.g. both elbows at one point (N = 0, links hanging): move the joints
        start = (float(here.foot[0]), float(here.foot[1]))
        line = self._joint_speed_limited(start, target_foot, mode, speed)
        if line is None:
            return None
        q_a, q_d = _unwrap_to(line.q_a, q_now["A"]), _unwrap_to(line.q_d, q_now["D"])
        same_mode = abs(q_a[0] - q_now["A"]) < 0.05 and abs(q_d[0] - q_now["D"]) < 0.05
        smooth = bool(np.all(np.abs(np.diff(q_a)) < 0.1) and np.all(np.abs(np.diff(q_d)) < 0.1))
        if not (same_mode and smooth):
            return None
        return dataclasses.replace(line, q_a=q_a, q_d=q_d)

    def _joint_speed_limited(
        self, start: Point, target_foot: Point, mode: str, speed: float
    ) -> JointPath | None:
        """The foot line, slowed until no joint turns faster than the rig allows (near a
        singularity a modest foot speed is a fast joint); None if infeasible or still too fast
        after three tries."""
        limit = self.bench.rig.limits.joint_speed_max
        return speed_limited_line(self.lengths, start, target_foot, mode, speed, limit)

    def _check_windows(self, path: JointPath, leg: str = "") -> None:
        names = joint_map(leg)
        for joint, q in (("A", path.q_a), ("D", path.q_d)):
            m = names[joint]
            positions = self.motors[m].calibration.motor_position(q)
            low, high = self.motor_spec(m).limits.position
            if positions.min() < low or positions.max() > high:
                raise FaultError(
                    f"the move would take motor {m} to "
                    f"[{positions.min():+.3f}, {positions.max():+.3f}] rad, outside "
                    f"its window [{low:+.3f}, {high:+.3f}] rad: nothing moved"
                )

    def _track(self, path: JointPath) -> None:
        kp, kd = self.gains("pose")
        calibration = {m: model.calibration for m, model in self.motors.items()}
        self.streamer.set_program(TrackPath(path, calibration, kp, kd))
        self.streamer.wait_program_done(POSE_SETTLE_S)
        last = {"A": float(path.q_a[-1]), "D": float(path.q_d[-1])}
        self.held_motor_position = {m: calibration[m].motor_position(last[m]) for m in MOTORS}

    def _check_pose(self, pose: PlannedPose) -> str:
        q = self.measured_link_angles()
        error = max(abs(float(wrap_angle(q[m] - pose.q_rad[m]))) for m in MOTORS)
        tolerance = self.bench.rig.limits.pose_tolerance
        if error > tolerance:
            raise FaultError(
                f"pose not reached: joint error {error:.3f} rad above the rig's "
                f"tolerance {tolerance:g} rad (is the leg blocked?)"
            )
        return f"joint error {error * 1000:.1f} mrad"

    def _do_pose(self, step: PoseStep) -> str:
        pose = step.params.pose
        self._track(self._approach(pose.foot_m, pose.mode, step.params.speed_m_s))
        self.pose = pose
        return self._check_pose(pose)

    # -- clamp, prompts, waits ------------------------------------------------------------------

    def _do_clamp(self, step: ClampStep) -> str:
        text = step.params.prompt
        if self._peak_read_before_release(step):
            text += ", then reset the crane scale's peak hold"
        self.prompt(step, text, "clamp")
        self.clamped = True
        return "clamped"

    def _peak_read_before_release(self, clamp: ClampStep) -> bool:
        """A peak-hold value is read before the foot is released again (the person resets
        the peak hold once the foot is clamped)."""
        for later in self.plan.steps[clamp.index + 1 :]:
            if isinstance(later, ReleaseStep | ClampStep):
                return False
            if isinstance(later, SampleScaleStep) and later.params.peak:
                return True
        return False

    def _do_release(self, step: ReleaseStep) -> str:
        self.prompt(step, step.params.prompt, "release")
        self.clamped = False
        return "released"

    def _do_hold(self, step: HoldStep | WaitStep) -> str:
        self.streamer.wait(step.params.duration_s)
        return ""

    def _do_prompt(self, step: PromptStep) -> str:
        return "answer: " + self.prompt(step, step.params.prompt, None)

    # -- currents -------------------------------------------------------------------------------

    def _do_ramp_current(self, step: RampCurrentStep) -> str:
        target = dict(step.params.motor_current_a)
        _, kd = self.gains("hold")
        ramp = CurrentRamp(
            dict(self.motor_current_a), target, step.params.duration_s, self.motors, kd
        )
        self.streamer.set_program(ramp)
        self.streamer.wait_program_done()
        self.motor_current_a = dict(target)
        self.held_waiting_s = 0.0  # a new hold
        if all(abs(v) < 1e-12 for v in target.values()):
            self._hold_at_zero_current()
        states = self.latest_states()
        return ", ".join(f"{m} {states[m].current_a:+.2f} A" for m in MOTORS)

    # -- the scale ------------------------------------------------------------------------------

    def _do_sample_scale(self, step: SampleScaleStep) -> str:
        scale = self.bench.scale
        if isinstance(scale, ManualScale):
            return TypedSampling(self, step, scale).run()
        params = step.params
        self.bench.scale.flush()
        started = time.monotonic()
        kept: list[ScaleReading] = []
        while True:
            self.streamer.check()
            elapsed = time.monotonic() - started
            if _sampling_done(params.samples, params.duration_s, len(kept), elapsed):
                break
            if elapsed >= params.timeout_s:
                raise DeviceTimeout(_too_few_readings(params.samples, len(kept), step))
            reading = self.bench.scale.read(min(1.0, max(0.05, params.timeout_s - elapsed)))
            if params.wait_stable and not reading.stable:
                continue
            self.check_ceiling(reading)
            kept.append(reading)
            self.record_prediction(step, reading)
        forces = [r.force_n for r in kept]
        mean = sum(forces) / len(forces) if forces else math.nan
        return f"{len(kept)} samples, mean {mean:.2f} N"

    def check_ceiling(self, reading: ScaleReading) -> None:
        """``LimitError`` when a reading is an overload or above the rig's foot-force ceiling."""
        ceiling = self.bench.rig.limits.foot_force_max
        if reading.overload or reading.force_n > ceiling:
            raise LimitError(
                f"scale reads {reading.force_n:.1f} N"
                f"{' (overload)' if reading.overload else ''}, above the rig's foot "
                f"force ceiling {ceiling:g} N"
            )

    def record_prediction(
        self,
        step: PlanStep,
        reading: ScaleReading,
        log_time_ns: int | None = None,
        states: Mapping[str, MotorState] | None = None,
    ) -> None:
        """The model's prediction for this sample, from the reported motor states (those of
        the sample's time ``log_time_ns`` when given, else the latest)."""
        message: dict[str, object] = {
            **self.predict(states or self.latest_states()).message(),
            "configuration": step.configuration,
            "repeat": step.repeat,
            "sample_index": self.sample_index,
            "measured_n": reading.force_n,
        }
        self.sample_index += 1
        self.sink.write("/model/prediction", message, log_time_ns=log_time_ns)

    # -- walking --------------------------------------------------------------------------------

    def _do_follow_path(self, step: FollowPathStep) -> str:
        p = step.params
        if p.phases is not None:
            return walk_gait(self, step)
        self._track(self._approach(p.stance_start_m, p.mode, WALK_APPROACH_SPEED_M_S))
        cycle = walk_cycle(
            self.lengths,
            p.stance_start_m,
            p.stance_end_m,
            p.stance_duration_s,
            p.swing_duration_s,
            p.swing_height_m,
            p.cycles,
            PATH_RATE_HZ,
            p.mode,
        )
        if not cycle.feasible:
            raise FaultError("the walking path is not feasible in the present geometry")
        q_now = self.measured_link_angles()
        cycle = dataclasses.replace(
            cycle, q_a=_unwrap_to(cycle.q_a, q_now["A"]), q_d=_unwrap_to(cycle.q_d, q_now["D"])
        )
        self._check_windows(cycle)
        if p.load is not None:
            kp, kd = self.gains("walk")  # stiff before the leg's weight comes on the foot
            hold = HoldPosition(dict(self.held_motor_position), kp, kd, ceiling=self.walk_ceiling())
            self.streamer.set_program(hold)
            self.prompt(step, p.load.setup_prompt, _ground_action(p))
        self._walk(cycle, read_scale=p.load is not None)
        if p.load is not None:
            self.prompt(step, p.load.teardown_prompt, "clear_ground")
        self.pose = p.start_pose
        return f"{p.cycles} cycles"

    def follow_walk(self, program: TrackPath | LegPrograms, read_scale: bool) -> None:
        """Stream a walk program to its end and settle, reading the crane scale all along when
        the foot drags a load (each reading checked against the force ceiling)."""
        self.streamer.set_program(program)
        serial = read_scale and self.bench.rig.scale.kind == "serial"
        if serial:
            self.bench.scale.flush()
        while self.streamer.program_time_s() < program.duration_s + POSE_SETTLE_S:
            self.streamer.check()
            if serial:
                self.check_ceiling(self.bench.scale.read(1.0))
            else:
                self.streamer.wait(0.02)
        self.streamer.check()

    def _walk(self, cycle: JointPath, read_scale: bool) -> None:
        """Track the walk (commands of kind ``walk``, within the walk ceiling), reading the
        crane scale all along when the foot drags a load (its samples go to the log)."""
        kp, kd = self.gains("walk")
        calibration = {m: model.calibration for m, model in self.motors.items()}
        program = TrackPath(cycle, calibration, kp, kd, kind="walk", ceiling=self.walk_ceiling())
        self.follow_walk(program, read_scale)
        last = {"A": float(cycle.q_a[-1]), "D": float(cycle.q_d[-1])}
        self.held_motor_position = {m: calibration[m].motor_position(last[m]) for m in MOTORS}


def _sampling_done(
    wanted: int | None, duration_s: float | None, kept: int, elapsed_s: float
) -> bool:
    """A sample_scale step is done after its duration, or once it has its samples."""
    if duration_s is not None and elapsed_s >= duration_s:
        return True
    return wanted is not None and kept >= wanted


def _too_few_readings(wanted: int | None, kept: int, step: SampleScaleStep) -> str:
    got = f"{kept} of {wanted}" if wanted else f"{kept}"
    stable = "stable " if step.params.wait_stable else ""
    return f"the scale gave only {got} {stable}readings in {step.params.timeout_s:g} s"


def _joint_move(lengths: LinkLengths, q_now: dict[str, float], goal: dict[str, float]) -> JointPath:
    """A min-jerk joint-space move to ``goal`` (link angles on the turn to reach; peak joint
    speed 1.5 rad/s), checked to assemble on the way."""
    duration = joint_move_s(max(abs(goal[m] - q_now[m]) for m in MOTORS))
    t = np.arange(0.0, duration + 0.5 / PATH_RATE_HZ, 1.0 / PATH_RATE_HZ)
    s, ds = min_jerk(t, duration)
    q_a = q_now["A"] + s * (goal["A"] - q_now["A"])
    q_d = q_now["D"] + s * (goal["D"] - q_now["D"])
    states = forward_kinematics(lengths, q_a, q_d, "down")
    if not states.reachable[1:].all():  # the start may be singular: it is where the leg is
        raise FaultError(
            "no safe joint-space move to the target: the leg would not assemble on "
            "the way; move it by hand near the target and run again"
        )
    return JointPath(
        t,
        states.foot,
        np.zeros_like(states.foot),
        q_a,
        q_d,
        ds * (goal["A"] - q_now["A"]),
        ds * (goal["D"] - q_now["D"]),
        states,
    )


def _repeats_per_configuration(plan: Plan) -> dict[str, int]:
    """How many repeats each configuration runs (1 when it has none), for "repeat k of n"."""
    counts: dict[str, int] = {c.name: 1 for c in plan.configurations}
    for step in plan.steps:
        if step.repeat is not None:
            counts[step.configuration] = max(counts.get(step.configuration, 1), step.repeat + 1)
    return counts
