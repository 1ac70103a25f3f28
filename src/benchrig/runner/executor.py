"""Executes plan steps on a bench: each step swaps the streamer's program, waits, records.

The step thread never talks to the motors directly: the streamer does, continuously. Steps read
the scale, drive the stage, ask the operator, and write step, geometry and prediction events.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np

from benchrig.devices import MotorState, ScaleReading
from benchrig.errors import DeviceError, DeviceTimeout, FaultError, LimitError, UnreachablePose
from benchrig.model import (
    LinkLengths,
    foot_force_at_joints,
    forward_kinematics,
    inverse_kinematics,
    wrap_angle,
)
from benchrig.model.paths import JointPath, approach_path, min_jerk, walk_cycle
from benchrig.protocol.plan import MOTORS, Plan, PlanStep
from benchrig.runner.bench import Ask, Bench, Sink
from benchrig.runner.programs import CurrentRamp, HoldPosition, TrackPath
from benchrig.runner.streamer import Streamer

log = logging.getLogger(__name__)

#: Extra time after a trajectory for the joints to settle before the pose error is checked.
POSE_SETTLE_S = 0.25
#: Window over which CAN error frames are counted for the bus-fault interlock.
ERROR_WINDOW_S = 0.5
#: Rate at which trajectories are sampled (the streamer interpolates between samples).
PATH_RATE_HZ = 200.0


class StepExecutor:
    """Runs the steps of one plan on one bench, in order."""

    def __init__(self, plan: Plan, bench: Bench, streamer: Streamer, sink: Sink, ask: Ask) -> None:
        self.plan = plan
        self.bench = bench
        self.streamer = streamer
        self.sink = sink
        self.ask = ask
        self.lengths = LinkLengths(**bench.rig.geometry)
        self.pose: dict[str, Any] | None = None  # the planned pose in effect
        self.motor_current_a = {"A": 0.0, "D": 0.0}
        self.held_motor_position: dict[str, float] = {}
        self.clamped = False
        self._error_history: list[tuple[float, int]] = []
        self.sample_index = 0

    # -- helpers --------------------------------------------------------------------------------

    def motor_spec(self, motor: str) -> Any:
        """The rig file entry of one motor."""
        return self.bench.rig.motors[motor]

    def gains(self, which: str) -> tuple[dict[str, float], dict[str, float]]:
        """MIT gains (kp, kd per motor) of the rig for ``pose`` or ``hold``."""
        kp = {m: getattr(self.motor_spec(m), f"{which}_kp") for m in MOTORS}
        kd = {m: getattr(self.motor_spec(m), f"{which}_kd") for m in MOTORS}
        return kp, kd

    def measured_link_angles(self) -> dict[str, float]:
        """Link angles of A and D from the latest motor replies through the rig calibration."""
        states = self.latest_states()
        return {m: self.bench.calibration[m].link_angle(states[m].position_rad) for m in MOTORS}

    def latest_states(self) -> dict[str, MotorState]:
        """The newest reply of each motor."""
        states = {}
        for m in MOTORS:
            state = self.bench.motors[m].state
            if state is None:
                raise DeviceError(f"motor {m} has not answered yet")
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

    def prompt(self, text: str, action: str | None) -> str:
        """Ask the operator (commands keep streaming meanwhile) and record question and answer."""
        answer = self.ask(text, action)
        self.streamer.check()
        self.sink.write(
            "/protocol/prompt",
            {
                "text": text,
                "answer": answer,
                "answered_by": getattr(self.ask, "answered_by", "operator"),
                "action": action,
            },
        )
        return answer

    def check_interlock(self, states: dict[str, MotorState]) -> None:
        """Live foot-force ceiling from the reported currents at the reported pose (called by
        the streamer every few cycles)."""
        self._check_bus_errors()
        check_sink = getattr(self.sink, "check", None)
        if callable(check_sink):
            check_sink()  # the recorder still writes (a full disk stops the run)
        if not self.clamped or all(abs(s.current_a) < 0.05 for s in states.values()):
            return  # a free foot pushes on nothing
        branch = self.pose.get("branch", "down") if self.pose else "down"
        try:
            prediction = predict_from_states(self.lengths, states, self.bench, branch)
        except (UnreachablePose, FloatingPointError):
            return
        force = math.hypot(prediction["fx_n"], prediction["fy_n"])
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
            detail = getattr(self, f"_do_{step.kind}")(step) or ""
        except BaseException as err:
            self.event(step, "end", ok=False, detail=f"{type(err).__name__}: {err}")
            raise
        self.event(step, "end", ok=True, detail=detail or f"{time.monotonic() - started:.2f} s")

    # -- steps ----------------------------------------------------------------------------------

    def _do_set_geometry(self, step: PlanStep) -> str:
        from benchrig.runner.programs import Limp

        target = step.params["lengths_m"]
        self.streamer.set_program(Limp())  # let the linkage follow the moving links
        moves = step.params["axis_moves_mm"]
        if moves and self.bench.stage is None:
            raise FaultError("the plan moves stage axes but the rig has no stage")
        stage = self.bench.stage
        timeout = self.bench.rig.stage.timeout if self.bench.rig.stage else 30.0
        for axis in moves:
            stage.axis(axis).check_target(moves[axis])  # type: ignore[union-attr]
        for axis, target_mm in moves.items():
            stage.axis(axis).move_to(target_mm, wait=False)  # type: ignore[union-attr]
        deadline = time.monotonic() + timeout
        for axis in moves:
            remaining = max(0.1, deadline - time.monotonic())
            stage.axis(axis).wait_idle(remaining)  # type: ignore[union-attr]
            self.streamer.check()
        if step.params.get("prompt"):
            self.prompt(
                step.params["prompt"],
                "set_lengths " + " ".join(f"{k}={v:.6g}" for k, v in target.items()),
            )
        self.lengths = LinkLengths(**target)
        self.pose = None
        self.sink.write(
            "/protocol/geometry", {"configuration": step.configuration, "lengths_m": target}
        )
        return "geometry " + " ".join(f"{k}={v * 100:g}cm" for k, v in target.items())

    def _approach(self, target_foot: tuple[float, float], mode: str, speed: float) -> JointPath:
        """A path from the measured pose to ``target_foot``: a straight foot line when the leg is
        already in the target's working mode, else a joint-space move; angles unwrapped to the
        motors' present turn, and every sample checked against the motor windows."""
        q_now = self.measured_link_angles()
        target = inverse_kinematics(self.lengths, target_foot[0], target_foot[1], mode)
        path = self._foot_line(q_now, target_foot, mode, speed)
        if path is not None and not self._inside_windows(path):
            path = None  # the line would wind a motor out of its window: turn the other way
        if path is None:
            goal = {
                m: self._goal_turn(m, float(getattr(target, f"q_{m.lower()}")), q_now[m])
                for m in MOTORS
            }
            path = _joint_move(self.lengths, q_now, goal, target.foot)
        self._check_windows(path)
        return path

    def _goal_turn(self, motor: str, link_rad: float, now_rad: float) -> float:
        """The whole turn of a goal link angle that keeps the motor inside its window, nearest
        the present angle (the planner checked that one exists)."""
        low, high = self.motor_spec(motor).limits.position
        cal = self.bench.calibration[motor]
        candidates = [link_rad + 2.0 * np.pi * k for k in range(-2, 3)]
        inside = [q for q in candidates if low <= cal.motor_position(q) <= high]
        return min(inside or candidates, key=lambda q: abs(q - now_rad))

    def _inside_windows(self, path: JointPath) -> bool:
        try:
            self._check_windows(path)
        except FaultError:
            return False
        return True

    def _foot_line(
        self, q_now: dict[str, float], target_foot: tuple[float, float], mode: str, speed: float
    ) -> JointPath | None:
        branch = "down"
        try:
            here = forward_kinematics(self.lengths, q_now["A"], q_now["D"], branch)
        except UnreachablePose:
            return None  # e.g. both elbows at one point (N = 0, links hanging): move the joints
        start = (float(here.foot[0]), float(here.foot[1]))
        line = approach_path(self.lengths, start, target_foot, speed, PATH_RATE_HZ, mode)
        if not line.feasible:
            return None
        # Near a singularity a modest foot speed is a fast joint: slow the whole line down.
        limit = self.bench.rig.limits.joint_speed_max
        for _ in range(3):
            fastest = float(max(np.abs(line.q_a_dot).max(), np.abs(line.q_d_dot).max()))
            if fastest <= limit:
                break
            speed *= 0.95 * limit / fastest
            line = approach_path(self.lengths, start, target_foot, speed, PATH_RATE_HZ, mode)
        else:
            return None
        q_a, q_d = _unwrap_to(line.q_a, q_now["A"]), _unwrap_to(line.q_d, q_now["D"])
        same_mode = abs(q_a[0] - q_now["A"]) < 0.05 and abs(q_d[0] - q_now["D"]) < 0.05
        smooth = bool(np.all(np.abs(np.diff(q_a)) < 0.1) and np.all(np.abs(np.diff(q_d)) < 0.1))
        if not (same_mode and smooth):
            return None
        return JointPath(
            line.t_s,
            line.foot_m,
            line.foot_velocity_m_s,
            q_a,
            q_d,
            line.q_a_dot,
            line.q_d_dot,
            line.state,
        )

    def _check_windows(self, path: JointPath) -> None:
        for m, q in (("A", path.q_a), ("D", path.q_d)):
            positions = (q - self.bench.calibration[m].offset_rad) / self.bench.calibration[
                m
            ].direction
            low, high = self.motor_spec(m).limits.position
            if positions.min() < low or positions.max() > high:
                raise FaultError(
                    f"the move would take motor {m} to "
                    f"[{positions.min():+.3f}, {positions.max():+.3f}] rad, outside "
                    f"its window [{low:+.3f}, {high:+.3f}] rad: nothing moved"
                )

    def _track(self, path: JointPath) -> None:
        kp, kd = self.gains("pose")
        self.streamer.set_program(TrackPath(path, self.bench.calibration, kp, kd))
        self.streamer.wait_program_done(POSE_SETTLE_S)
        self.held_motor_position = {
            m: self.bench.calibration[m].motor_position(
                float((path.q_a if m == "A" else path.q_d)[-1])
            )
            for m in MOTORS
        }

    def _check_pose(self, pose: dict[str, Any]) -> str:
        q = self.measured_link_angles()
        error = max(abs(float(wrap_angle(q[m] - pose["q_rad"][m]))) for m in MOTORS)
        tolerance = self.bench.rig.limits.pose_tolerance
        if error > tolerance:
            raise FaultError(
                f"pose not reached: joint error {error:.3f} rad above the rig's "
                f"tolerance {tolerance:g} rad (is the leg blocked?)"
            )
        return f"joint error {error * 1000:.1f} mrad"

    def _do_pose(self, step: PlanStep) -> str:
        pose = step.params["pose"]
        foot = (pose["foot_m"][0], pose["foot_m"][1])
        self._track(self._approach(foot, pose["mode"], step.params["speed_m_s"]))
        self.pose = pose
        return self._check_pose(pose)

    def _do_clamp(self, step: PlanStep) -> str:
        self.prompt(step.params["prompt"], "clamp")
        self.clamped = True
        return "clamped"

    def _do_release(self, step: PlanStep) -> str:
        self.prompt(step.params["prompt"], "release")
        self.clamped = False
        return "released"

    def _do_ramp_current(self, step: PlanStep) -> str:
        target = step.params["motor_current_a"]
        kt = {m: self.motor_spec(m).torque_constant for m in MOTORS}
        _, kd = self.gains("hold")
        ramp = CurrentRamp(
            dict(self.motor_current_a), dict(target), step.params["duration_s"], kt, kd
        )
        self.streamer.set_program(ramp)
        self.streamer.wait_program_done()
        self.motor_current_a = dict(target)
        if all(abs(v) < 1e-12 for v in target.values()) and self.pose is not None:
            kp, kd_pose = self.gains("pose")
            self.streamer.set_program(HoldPosition(dict(self.held_motor_position), kp, kd_pose))
        states = self.latest_states()
        return ", ".join(f"{m} {states[m].current_a:+.2f} A" for m in MOTORS)

    def _do_hold(self, step: PlanStep) -> str:
        self.streamer.wait(step.params["duration_s"])
        return ""

    _do_wait = _do_hold

    def _do_prompt(self, step: PlanStep) -> str:
        return "answer: " + self.prompt(step.params["prompt"], None)

    def _do_sample_scale(self, step: PlanStep) -> str:
        scale = self.bench.scale
        wanted = step.params["samples"]
        duration = step.params["duration_s"]
        timeout = step.params["timeout_s"]
        stable_only = step.params["wait_stable"]
        flush = getattr(scale, "flush", None)
        if callable(flush):
            flush()
        started = time.monotonic()
        kept: list[ScaleReading] = []
        while True:
            self.streamer.check()
            elapsed = time.monotonic() - started
            if duration is not None and elapsed >= duration:
                break
            if wanted is not None and len(kept) >= wanted:
                break
            if elapsed >= timeout:
                got = f"{len(kept)} of {wanted}" if wanted else f"{len(kept)}"
                raise DeviceTimeout(
                    f"the scale gave only {got} {'stable ' if stable_only else ''}"
                    f"readings in {timeout:g} s"
                )
            reading = scale.read(min(1.0, max(0.05, timeout - elapsed)))
            if stable_only and not reading.stable:
                continue
            self._ceiling(reading)
            kept.append(reading)
            self._predict(step, reading)
        forces = [r.force_n for r in kept]
        mean = sum(forces) / len(forces) if forces else math.nan
        return f"{len(kept)} samples, mean {mean:.2f} N"

    def _ceiling(self, reading: ScaleReading) -> None:
        ceiling = self.bench.rig.limits.foot_force_max
        if reading.overload or reading.force_n > ceiling:
            raise LimitError(
                f"scale reads {reading.force_n:.1f} N"
                f"{' (overload)' if reading.overload else ''}, above the rig's foot "
                f"force ceiling {ceiling:g} N"
            )

    def _predict(self, step: PlanStep, reading: ScaleReading) -> None:
        """The model's prediction for this sample, from the reported motor states."""
        branch = self.pose.get("branch", "down") if self.pose else "down"
        prediction = predict_from_states(self.lengths, self.latest_states(), self.bench, branch)
        prediction.update(
            {
                "configuration": step.configuration,
                "repeat": step.repeat,
                "sample_index": self.sample_index,
                "measured_n": reading.force_n,
            }
        )
        self.sample_index += 1
        self.sink.write("/model/prediction", prediction)

    def _do_follow_path(self, step: PlanStep) -> str:
        p = step.params
        start = (p["stance_start_m"][0], p["stance_start_m"][1])
        self._track(self._approach(start, p["mode"], 0.1))
        cycle = walk_cycle(
            self.lengths,
            start,
            p["stance_end_m"],
            p["stance_duration_s"],
            p["swing_duration_s"],
            p["swing_height_m"],
            p["cycles"],
            PATH_RATE_HZ,
            p["mode"],
        )
        if not cycle.feasible:
            raise FaultError("the walking path is not feasible in the present geometry")
        q_now = self.measured_link_angles()
        cycle = JointPath(
            cycle.t_s,
            cycle.foot_m,
            cycle.foot_velocity_m_s,
            _unwrap_to(cycle.q_a, q_now["A"]),
            _unwrap_to(cycle.q_d, q_now["D"]),
            cycle.q_a_dot,
            cycle.q_d_dot,
            cycle.state,
        )
        self._check_windows(cycle)
        self._track(cycle)
        self.pose = p["start_pose"]
        return f"{p['cycles']} cycles"


def _unwrap_to(q: np.ndarray, reference: float) -> np.ndarray:
    """``q`` made continuous and shifted by whole turns so its first sample is nearest
    ``reference``."""
    q = np.unwrap(q)
    shifted: np.ndarray = q + 2.0 * np.pi * np.round((reference - q[0]) / (2.0 * np.pi))
    return shifted


def _joint_move(
    lengths: LinkLengths, q_now: dict[str, float], goal: dict[str, float], goal_foot: Any
) -> JointPath:
    """A min-jerk joint-space move to ``goal`` (link angles on the turn to reach; peak joint
    speed 1.5 rad/s), checked to assemble on the way."""
    span = max(abs(goal[m] - q_now[m]) for m in MOTORS)
    duration = max(0.5, 1.875 * span / 1.5)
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


def predict_from_states(
    lengths: LinkLengths, states: dict[str, MotorState], bench: Bench, branch: str = "down"
) -> dict[str, Any]:
    """F = J^-T(q) tau with q from the motor positions through the calibration and tau from the
    reported currents and the rig's torque constants (link frame: tau = direction * tau_motor)."""
    cal = bench.calibration
    q = {m: cal[m].link_angle(states[m].position_rad) for m in MOTORS}
    tau = {
        m: cal[m].direction * states[m].current_a * bench.rig.motors[m].torque_constant
        for m in MOTORS
    }
    force = foot_force_at_joints(lengths, q["A"], q["D"], tau["A"], tau["D"], branch)
    fx, fy = float(force.fx_n[0]), float(force.fy_n[0])
    return {
        "fx_n": fx,
        "fy_n": fy,
        "scale_force_n": max(0.0, bench.rig.scale.sign * fx),
        "q_a_rad": q["A"],
        "q_d_rad": q["D"],
        "tau_a_nm": tau["A"],
        "tau_d_nm": tau["D"],
        "condition_number": float(force.condition[0]),
    }
