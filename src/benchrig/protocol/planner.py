"""The planner: resolve every step of a protocol on a rig and check it before anything moves.

IK for every pose in its geometry, the usable workspace and the rig's condition ceiling, motor
position windows, currents, torques and the predicted foot force within the rig's limits, the
devices a step needs, and an estimated duration. Every problem is collected and reported at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from benchrig.errors import ProtocolError, UnreachablePose
from benchrig.model import (
    LinkLengths,
    assembly_branch,
    best_stance,
    condition_number,
    foot_force,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    preset,
)
from benchrig.model.paths import approach_duration_s, approach_path, walk_cycle
from benchrig.protocol.loader import Loaded
from benchrig.protocol.plan import MOTORS, Plan, PlannedConfiguration, PlannedPose, PlanStep
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.schema import (
    ClampStep,
    Configuration,
    FollowPathStep,
    HoldStep,
    PoseStep,
    PromptStep,
    Protocol,
    RampCurrentStep,
    ReleaseStep,
    RepeatStep,
    SampleScaleStep,
    SetGeometryStep,
    SetupActuators,
    SetupPrompt,
    StanceStart,
    WaitStep,
)
from benchrig.protocol.yaml_source import PathKey

#: Nominal rate of the crane scale's indicator (lines per second), for duration estimates.
SCALE_RATE_HZ = 10.0
#: Approach speed and distance assumed for the first pose (start unknown until the motors answer).
FIRST_APPROACH_DISTANCE_M = 0.1
PROMPT_DURATION_S = 0.2


@dataclass
class _State:
    """What the bench will be like at this point of the plan."""

    lengths: LinkLengths
    pose: PlannedPose | None = None
    clamped: bool = False
    current_a: dict[str, float] = field(default_factory=lambda: {"A": 0.0, "D": 0.0})
    motor_current_a: dict[str, float] = field(default_factory=lambda: {"A": 0.0, "D": 0.0})


class Planner:
    """Walks a protocol over its configurations, producing plan steps and problems."""

    def __init__(self, protocol: Loaded[Protocol], rig: Loaded[Rig]) -> None:
        self.loaded = protocol
        self.protocol = protocol.model
        self.rig = rig.model
        self.rig_name = str(rig.path)
        self.problems: list[tuple[str, str]] = []  # (position, message)
        self.steps: list[PlanStep] = []
        self.configurations: list[PlannedConfiguration] = []
        self._stance_cache: dict[tuple[Any, ...], Any] = {}

    # -- helpers -------------------------------------------------------------------------------

    def _pos(self, path: PathKey) -> str:
        return str(self.loaded.source.value_position(path))

    def problem(self, path: PathKey, field_name: str, message: str) -> None:
        """Record one problem at the step's position, naming the field."""
        self.problems.append((self._pos(path), f"{field_name}: {message}"))

    def _add(
        self,
        kind: str,
        label: str,
        config: str,
        repeat: int | None,
        path: PathKey,
        estimate_s: float,
        **params: Any,
    ) -> None:
        self.steps.append(
            PlanStep(
                len(self.steps),
                kind,
                label,
                config,
                repeat,
                self._pos(path),
                round(estimate_s, 3),
                params,
            )
        )

    # -- the walk ------------------------------------------------------------------------------

    def plan(self) -> Plan:
        """The plan, or ``ProtocolError`` listing every problem found."""
        state = _State(lengths=self._rig_lengths())
        for ci, config in enumerate(self.protocol.configurations):
            planned = self._configuration(ci, config, state.lengths)
            if planned is None:
                continue
            self.configurations.append(planned)
            self._walk(self.protocol.steps, ("steps",), planned, state, None)
            if planned.lengths != state.lengths:
                self.problem(
                    ("configurations", ci),
                    f"configurations[{ci}]",
                    f"{config.name!r} needs other link lengths than the bench has, but "
                    "no set_geometry step brings it there",
                )
        if self.problems:
            ordered = sorted(set(self.problems), key=_position_key)
            lines = [f"{pos}: {msg}" for pos, msg in ordered]
            raise ProtocolError(
                f"{self.loaded.path}: the protocol does not plan on rig {self.rig.rig!r} "
                f"({len(lines)} problem{'s' if len(lines) > 1 else ''}):\n  " + "\n  ".join(lines),
                lines,
            )
        motors = self.rig.motors
        return Plan(
            protocol=self.protocol.protocol,
            rig=self.rig.rig,
            simulated=self.rig.simulated,
            configurations=self.configurations,
            steps=self.steps,
            marginal_band=self.protocol.expectations.marginal_band,
            control_rate_hz=self.rig.control_rate,
            scale_sign=self.rig.scale.sign,
            torque_constant_nm_per_a={m: motors[m].torque_constant for m in MOTORS},
            calibration={
                m: {
                    "offset_rad": motors[m].calibration.offset,
                    "direction": float(motors[m].calibration.direction),
                }
                for m in MOTORS
            },
        )

    def _rig_lengths(self) -> LinkLengths:
        return LinkLengths(**self.rig.geometry)

    def _configuration(
        self, ci: int, config: Configuration, current: LinkLengths
    ) -> PlannedConfiguration | None:
        path: PathKey = ("configurations", ci)
        try:
            lengths = preset(config.preset).with_overrides(**config.lengths)
        except ValueError as err:
            self.problem(path, f"configurations[{ci}].lengths", str(err))
            return None
        axes = self.rig.stage.axes if self.rig.stage else {}
        moves: dict[str, float] = {}
        by_hand: dict[str, float] = {}
        for link, length in lengths.as_dict().items():
            if math.isclose(length, getattr(current, link), abs_tol=1e-9) and link not in axes:
                continue
            axis = axes.get(link)
            if axis is not None and not isinstance(config.setup, SetupPrompt):
                low, high = axis.travel
                if not low - 1e-9 <= length <= high + 1e-9:
                    self.problem(
                        path,
                        f"configurations[{ci}]",
                        f"{config.name!r} needs {link} = {length * 100:g} cm, outside the "
                        f"{link} axis range [{low * 100:g}, {high * 100:g}] cm",
                    )
                moves[link] = length * 1000.0
            elif not math.isclose(length, getattr(current, link), abs_tol=1e-9):
                by_hand[link] = length
        if by_hand and isinstance(config.setup, SetupActuators):
            self.problem(
                path,
                f"configurations[{ci}].setup",
                f"setup 'actuators' cannot change {', '.join(sorted(by_hand))}: the rig "
                "has no axis for them (use setup: {method: prompt})",
            )
        text = config.setup.text if isinstance(config.setup, SetupPrompt) else None
        tol = config.expect or self.protocol.expectations.default
        published = self.protocol.published.get(config.name)
        return PlannedConfiguration(
            name=config.name,
            preset=config.preset,
            lengths=lengths,
            axis_moves_mm=moves,
            prompt_changes=by_hand,
            setup_text=text,
            tolerance_abs_n=tol.abs,
            tolerance_rel=tol.rel,
            published_force_n=published.force if published else None,
            published_uncertainty_n=published.uncertainty if published else None,
        )

    def _walk(
        self,
        steps: list[Any],
        base: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        for i, step in enumerate(steps):
            path: PathKey = (*base, i)
            if isinstance(step, RepeatStep):
                for r in range(step.times):
                    self._walk(step.steps, (*path, "repeat", "steps"), config, state, r)
                continue
            handler = getattr(self, f"_step_{step.kind}")
            handler(step, path, config, state, repeat)

    # -- steps ---------------------------------------------------------------------------------

    def _step_set_geometry(
        self,
        step: SetGeometryStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        if state.clamped:
            self.problem(path, "set_geometry", "the foot is clamped: release it first")
        axes = self.rig.stage.axes if self.rig.stage else {}
        duration = 0.0
        for link, target_mm in config.axis_moves_mm.items():
            axis = axes[link]
            now_mm = getattr(state.lengths, link) * 1000.0
            duration += abs(target_mm - now_mm) / (axis.speed * 1000.0)
        prompt = None
        if config.prompt_changes:
            changes = ", ".join(f"{k} to {v * 100:g} cm" for k, v in config.prompt_changes.items())
            prompt = config.setup_text or f"Set link {changes} for {config.name!r}"
            duration += PROMPT_DURATION_S
        self._add(
            "set_geometry",
            lengths_text(config.lengths),
            config.name,
            repeat,
            path,
            duration,
            lengths_m=config.lengths.as_dict(),
            axis_moves_mm=dict(config.axis_moves_mm),
            prompt=prompt,
        )
        state.lengths = config.lengths
        state.pose = None  # the foot moved with the geometry: the next pose starts from afresh

    def _stance(
        self, spec: StanceStart, lengths: LinkLengths, mode: str, clearance_m: float = 0.0
    ) -> Any:
        ceiling = spec.kappa_max or self.rig.limits.condition_number_max
        key = (lengths, spec, mode, ceiling, clearance_m)
        if key not in self._stance_cache:
            self._stance_cache[key] = best_stance(
                lengths,
                spec.stride,
                spec.resolution,
                mode,
                spec.direction,
                kappa_max=ceiling,
                clearance_m=clearance_m,
            )
        return self._stance_cache[key]

    def _stance_or_problem(
        self,
        spec: StanceStart,
        state: _State,
        mode: str,
        path: PathKey,
        field_name: str,
        clearance_m: float = 0.0,
    ) -> Any:
        """The best stance in the present geometry, or None with the reason as a problem."""
        try:
            return self._stance(spec, state.lengths, mode, clearance_m)
        except UnreachablePose as err:
            self.problem(path, field_name, f"{err} in {lengths_text(state.lengths)}")
            return None

    def _solve_pose(
        self,
        foot: tuple[float, float],
        mode: str,
        lengths: LinkLengths,
        path: PathKey,
        source: str,
        stance: dict[str, float] | None,
        name: str,
    ) -> PlannedPose | None:
        try:
            state = inverse_kinematics(lengths, foot[0], foot[1], mode)
        except UnreachablePose as err:
            self.problem(path, name, f"{err} in {lengths_text(lengths)}")
            return None
        jac = jacobian(lengths, state)
        kappa = float(condition_number(jac))
        ceiling = self.rig.limits.condition_number_max
        ok = True
        if not bool(state.usable):
            self.problem(
                path,
                name,
                f"foot ({foot[0]:.4f}, {foot[1]:.4f}) m is outside the usable "
                "workspace: an elbow is below the foot",
            )
            ok = False
        if not kappa <= ceiling:
            self.problem(
                path,
                name,
                f"foot ({foot[0]:.4f}, {foot[1]:.4f}) m is near-singular: "
                f"condition number {kappa:.1f} above the rig's ceiling {ceiling:g}",
            )
            ok = False
        q = {k: float(getattr(state, f"q_{k.lower()}")) for k in "ABCD"}
        motor_pos = {}
        for motor in MOTORS:
            spec = self.rig.motors[motor]
            low, high = spec.limits.position
            position = _motor_turn(
                q[motor], spec.calibration.offset, spec.calibration.direction, (low, high)
            )
            motor_pos[motor] = position
            if not low <= position <= high:
                self.problem(
                    path,
                    name,
                    f"motor {motor} would be at {position:+.3f} rad, outside "
                    f"its position window [{low:+.3f}, {high:+.3f}] rad",
                )
                ok = False
        if not ok:
            return None
        forces = max_force_per_nm(jac)
        signs = (int(forces.signs_x[0]), int(forces.signs_x[1]))
        branch = str(assembly_branch(state))
        return PlannedPose(
            (float(foot[0]), float(foot[1])),
            mode,
            q,
            motor_pos,
            kappa,
            float(forces.fx_per_nm),
            signs,
            source,
            stance,
            branch,
        )

    def _step_pose(
        self,
        step: PoseStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        name = "pose"
        if state.clamped:
            self.problem(path, name, "the foot is clamped: release it before moving")
        stance_info = None
        if step.stance_start is not None:
            stance = self._stance_or_problem(
                step.stance_start, state, step.mode, path, "pose.stance_start"
            )
            if stance is None:
                return
            foot = stance.start_xy_m
            stance_info = {
                "y_m": stance.y_m,
                "x_start_m": stance.x_start_m,
                "x_end_m": stance.x_end_m,
                "mean_fx_per_nm": stance.mean_fx_per_nm,
            }
            source = "stance_start"
        else:
            foot = step.foot
            source = "foot"
        pose = self._solve_pose(foot, step.mode, state.lengths, path, source, stance_info, name)
        if pose is None:
            return
        if state.pose is not None:
            distance = math.dist(state.pose.foot_m, pose.foot_m)
            if distance > 1e-6:
                line = approach_path(
                    state.lengths, state.pose.foot_m, pose.foot_m, step.speed, 50.0, step.mode
                )
                if not line.feasible or not line.state.usable.all():
                    self.problem(
                        path,
                        name,
                        "the straight approach from "
                        f"({state.pose.foot_m[0]:.3f}, {state.pose.foot_m[1]:.3f}) m "
                        "leaves the usable workspace",
                    )
        else:
            distance = FIRST_APPROACH_DISTANCE_M
        duration = approach_duration_s(distance, step.speed)
        self._add(
            "pose",
            f"foot ({pose.foot_m[0]:.3f}, {pose.foot_m[1]:.3f}) m",
            config.name,
            repeat,
            path,
            duration,
            pose=_pose_dict(pose),
            speed_m_s=step.speed,
        )
        state.pose = pose

    def _step_clamp(
        self,
        step: ClampStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        self._clamp_like(step, path, config, state, repeat, clamp=True)

    def _step_release(
        self,
        step: ReleaseStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        self._clamp_like(step, path, config, state, repeat, clamp=False)

    def _clamp_like(
        self,
        step: ClampStep | ReleaseStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
        clamp: bool,
    ) -> None:
        kind = "clamp" if clamp else "release"
        if step.method == "actuator" and self.rig.clamp != "actuator":
            self.problem(
                path,
                f"{kind}.method",
                "the rig has no clamp actuator (rig file: clamp: prompt); use method: prompt",
            )
        if clamp and state.pose is None:
            self.problem(path, kind, "clamp needs a pose step before it (where is the foot?)")
        if not clamp and any(abs(v) > 1e-9 for v in state.current_a.values()):
            self.problem(path, kind, "currents are not zero: ramp them to 0 A before releasing")
        text = step.text or ("Clamp the foot to the rail" if clamp else "Release the foot")
        self._add(
            kind,
            text,
            config.name,
            repeat,
            path,
            PROMPT_DURATION_S,
            method=step.method,
            prompt=text,
        )
        state.clamped = clamp

    def _step_ramp_current(
        self,
        step: RampCurrentStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        name = "ramp_current"
        magnitudes = {m: step.current_a(m) for m in MOTORS}
        if state.pose is None:
            self.problem(path, name, "a ramp needs a pose step before it")
            return
        if any(v > 0 for v in magnitudes.values()) and not state.clamped:
            self.problem(path, name, "the foot is not clamped: a current ramp would swing the leg")
        if step.direction == "max_fx":
            signs = tuple(self.rig.scale.sign * s for s in state.pose.fx_torque_signs)
        else:
            signs = tuple(step.direction)  # type: ignore[arg-type]
        currents, torques, motor_currents = {}, {}, {}
        for motor, sign in zip(MOTORS, signs, strict=True):
            spec = self.rig.motors[motor]
            current = magnitudes[motor]
            if current > spec.limits.current:
                self.problem(
                    path,
                    f"{name}.to",
                    f"{current:g} A for motor {motor} is above the "
                    f"rig's current limit {spec.limits.current:g} A",
                )
            torque = current * spec.torque_constant
            if torque > spec.limits.torque:
                self.problem(
                    path,
                    f"{name}.to",
                    f"{current:g} A gives {torque:.2f} N·m on motor "
                    f"{motor}, above its torque limit {spec.limits.torque:g} N·m",
                )
            currents[motor] = sign * current + 0.0  # + 0.0 turns -0.0 into 0.0
            torques[motor] = sign * torque + 0.0
            # Link frame to motor frame: q_link = offset + dir * q_motor, so tau_motor = dir * tau.
            motor_currents[motor] = spec.calibration.direction * currents[motor] + 0.0
        predicted = _foot_force_at(state.lengths, state.pose, torques["A"], torques["D"])
        if float(np.hypot(*predicted)) > self.rig.limits.foot_force_max:
            self.problem(
                path,
                f"{name}.to",
                f"the predicted foot force {np.hypot(*predicted):.1f} "
                f"N is above the rig's ceiling {self.rig.limits.foot_force_max:g} N",
            )
        label = f"τ signs A {signs[0]:+d}, D {signs[1]:+d}: {max(magnitudes.values()):g} A"
        label += f" in {step.duration:g} s"
        self._add(
            name,
            label,
            config.name,
            repeat,
            path,
            step.duration,
            from_current_a=dict(state.current_a),
            current_a=currents,
            torque_nm=torques,
            from_motor_current_a=dict(state.motor_current_a),
            motor_current_a=motor_currents,
            predicted_fx_n=float(predicted[0]),
            predicted_fy_n=float(predicted[1]),
            predicted_scale_n=max(0.0, self.rig.scale.sign * float(predicted[0])),
            duration_s=step.duration,
        )
        state.current_a = currents
        state.motor_current_a = motor_currents

    def _step_hold(
        self,
        step: HoldStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        self._add(
            "hold",
            f"hold {step.duration:g} s",
            config.name,
            repeat,
            path,
            step.duration,
            duration_s=step.duration,
        )

    def _step_wait(
        self,
        step: WaitStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        self._add(
            "wait",
            f"wait {step.duration:g} s",
            config.name,
            repeat,
            path,
            step.duration,
            duration_s=step.duration,
        )

    def _step_prompt(
        self,
        step: PromptStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        self._add(
            "prompt", step.text, config.name, repeat, path, PROMPT_DURATION_S, prompt=step.text
        )

    def _step_sample_scale(
        self,
        step: SampleScaleStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        duration = (
            step.duration if step.duration is not None else (step.samples or 1) / SCALE_RATE_HZ
        )
        what = f"{step.samples} samples" if step.samples else f"for {step.duration:g} s"
        self._add(
            "sample_scale",
            what + (" (stable)" if step.wait_stable else ""),
            config.name,
            repeat,
            path,
            duration,
            samples=step.samples,
            duration_s=step.duration,
            wait_stable=step.wait_stable,
            timeout_s=step.timeout,
        )

    def _step_follow_path(
        self,
        step: FollowPathStep,
        path: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        name = "follow_path"
        if state.clamped:
            self.problem(path, name, "the foot is clamped: release it before walking")
            return
        stance = self._stance_or_problem(
            step.stance, state, step.mode, path, f"{name}.stance", step.swing_height
        )
        if stance is None:
            return
        start = (stance.x_start_m, stance.y_m)
        end = (stance.x_end_m, stance.y_m)
        cycle = walk_cycle(
            state.lengths,
            start,
            end,
            step.stance_duration,
            step.swing_duration,
            step.swing_height,
            1,
            200.0,
            step.mode,
        )
        if not cycle.feasible or not cycle.state.usable.all():
            self.problem(
                path,
                f"{name}.swing_height",
                f"the swing of {step.swing_height * 1000:g} mm leaves the usable workspace",
            )
            return
        for motor in MOTORS:
            spec = self.rig.motors[motor]
            q = cycle.q_a if motor == "A" else cycle.q_d
            low, high = spec.limits.position
            first = _motor_turn(
                float(q[0]), spec.calibration.offset, spec.calibration.direction, (low, high)
            )
            positions = np.unwrap(q - spec.calibration.offset) / spec.calibration.direction
            positions += first - positions[0]
            if positions.min() < low or positions.max() > high:
                self.problem(
                    path,
                    name,
                    f"motor {motor} leaves its position window "
                    f"[{low:+.3f}, {high:+.3f}] rad along the path",
                )
        pose = self._solve_pose(start, step.mode, state.lengths, path, "stance_start", None, name)
        if pose is None:
            return
        approach = (
            approach_duration_s(math.dist(state.pose.foot_m, start), 0.1)
            if state.pose
            else approach_duration_s(FIRST_APPROACH_DISTANCE_M, 0.1)
        )
        period = step.stance_duration + step.swing_duration
        self._add(
            name,
            f"walk {step.cycles} cycles, stride {stance.stride_m * 1000:g} mm",
            config.name,
            repeat,
            path,
            approach + step.cycles * period,
            stance_start_m=list(start),
            stance_end_m=list(end),
            stance_duration_s=step.stance_duration,
            swing_duration_s=step.swing_duration,
            swing_height_m=step.swing_height,
            cycles=step.cycles,
            mode=step.mode,
            start_pose=_pose_dict(pose),
        )
        state.pose = pose


def _motor_turn(
    link_rad: float, offset_rad: float, direction: int, window: tuple[float, float]
) -> float:
    """The motor angle of a link angle, on the turn nearest the middle of the motor window."""
    base = (link_rad - offset_rad) / direction
    middle = 0.5 * (window[0] + window[1])
    return base + 2.0 * math.pi * round((middle - base) / (2.0 * math.pi))


def _foot_force_at(
    lengths: LinkLengths, pose: PlannedPose, tau_a: float, tau_d: float
) -> np.ndarray:
    state = inverse_kinematics(lengths, pose.foot_m[0], pose.foot_m[1], pose.mode)
    return np.asarray(foot_force(jacobian(lengths, state), tau_a, tau_d))


def _pose_dict(pose: PlannedPose) -> dict[str, Any]:
    return {
        "foot_m": list(pose.foot_m),
        "mode": pose.mode,
        "q_rad": pose.q_rad,
        "motor_position_rad": pose.motor_position_rad,
        "condition_number": pose.condition_number,
        "max_fx_per_nm": pose.max_fx_per_nm,
        "fx_torque_signs": list(pose.fx_torque_signs),
        "source": pose.source,
        "stance": pose.stance,
        "branch": pose.branch,
    }


def lengths_text(lengths: LinkLengths) -> str:
    """``A 10 B 20 C 20 D 10 E 5 N 10 cm`` for messages."""
    return " ".join(f"{k} {v * 100:g}" for k, v in lengths.as_dict().items()) + " cm"


def _position_key(item: tuple[str, str]) -> tuple[int, int, str]:
    parts = item[0].rsplit(":", 2)
    try:
        return int(parts[1]), int(parts[2]), item[1]
    except (IndexError, ValueError):
        return 0, 0, item[1]


def make_plan(protocol: Loaded[Protocol], rig: Loaded[Rig]) -> Plan:
    """Resolve and check ``protocol`` on ``rig``; ``ProtocolError`` lists every problem."""
    return Planner(protocol, rig).plan()
