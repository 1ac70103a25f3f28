"""The planner: resolve every step of a protocol on a rig and check it before anything moves.

IK for every pose in its geometry, the usable workspace and the rig's condition ceiling, motor
position windows, currents, torques and the predicted foot force within the rig's limits, the
devices a step needs, and an estimated duration. Every problem is collected and reported at once.
The result is a typed ``benchrig.plan.Plan``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal, TypedDict

import numpy as np

from benchrig.errors import ProtocolError, UnreachablePose
from benchrig.model import (
    Calibration,
    LinkLengths,
    MotorModel,
    Stance,
    assembly_branch,
    condition_number,
    foot_force,
    inverse_kinematics,
    jacobian,
    max_force_per_nm,
    preset,
)
from benchrig.model.kinematics import WorkingMode
from benchrig.model.legs import LEG_JOINTS, joint_map, split_name
from benchrig.model.paths import JointPath, approach_path, walk_cycle
from benchrig.plan import (
    MOTORS,
    ClampParams,
    ClampStep,
    DurationParams,
    FollowPathParams,
    FollowPathStep,
    HoldStep,
    LoadParams,
    Plan,
    PlannedConfiguration,
    PlannedPose,
    PlanStep,
    Point,
    PoseParams,
    PoseStep,
    PromptParams,
    PromptStep,
    RampCurrentParams,
    RampCurrentStep,
    ReleaseStep,
    SampleScaleParams,
    SampleScaleStep,
    SetGeometryParams,
    SetGeometryStep,
    StanceInfo,
    WaitStep,
    WalkingLimits,
    stance_start_for_sweep,
    stance_sweep,
)
from benchrig.protocol import estimate, scale_wait
from benchrig.protocol import schema as spec
from benchrig.protocol.bus_budget import bus_problem
from benchrig.protocol.expectations import WalkingExpectations
from benchrig.protocol.loader import Loaded
from benchrig.protocol.morph_pose import morph_geometries, morph_hold_angles
from benchrig.protocol.plan_predictions import (
    PlanPredictor,
    StanceRequest,
    pose_sensitivity_per_mm,
    stance_info,
)
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.yaml_source import PathKey

#: Approach speed and distance assumed for the first pose (start unknown until the motors answer).
FIRST_APPROACH_DISTANCE_M = 0.1
#: Foot speed of the approach to a walk's start (m/s).
WALK_APPROACH_SPEED_M_S = 0.1


def _unrolled(steps: list[spec.Step]) -> Iterator[spec.Step]:
    """The steps with the steps of each repeat once (the stances a walk asks for)."""
    for step in steps:
        if isinstance(step, spec.RepeatStep):
            yield from _unrolled(step.steps)
        else:
            yield step


@dataclass
class _State:
    """What the bench will be like at this point of the plan."""

    lengths: LinkLengths
    q_rad: dict[str, float]  # link angles A, D where the motors hold the leg (the estimate's)
    pose: PlannedPose | None = None
    clamped: bool = False
    current_a: dict[str, float] = field(default_factory=lambda: dict.fromkeys(MOTORS, 0.0))
    motor_current_a: dict[str, float] = field(default_factory=lambda: dict.fromkeys(MOTORS, 0.0))


@dataclass(frozen=True)
class _At:
    """Where a step is planned: its path in the protocol file, its configuration and repeat."""

    path: PathKey
    config: PlannedConfiguration
    repeat: int | None


class _Header(TypedDict):
    """The fields every plan step has (``benchrig.plan.StepHeader``)."""

    index: int
    label: str
    configuration: str
    repeat: int | None
    position: str
    duration_s: float


class Planner:
    """Walks a protocol over its configurations, producing plan steps and problems."""

    def __init__(self, protocol: Loaded[spec.Protocol], rig: Loaded[Rig]) -> None:
        self.loaded = protocol
        self.protocol = protocol.model
        self.rig = rig.model
        self.rig_name = str(rig.path)
        self.rig_loaded = rig
        self.motors: dict[str, MotorModel] = self.rig.motor_models()
        self.legs: tuple[str, ...] = self.rig.leg_names() or ("",)
        #: The leg whose calibration a pose's motor positions are given through (every leg's
        #: windows are checked).
        self.first = joint_map(self.legs[0])
        self.problems: list[tuple[str, str]] = []  # (position, message)
        self.steps: list[PlanStep] = []
        self.configurations: list[PlannedConfiguration] = []
        self.uncertainty = self.rig.uncertainty.plan_model(self.rig.scale.resolution)
        self.predictor = PlanPredictor(self.motors, self.rig.scale.sign, self.uncertainty)
        self.indicator = scale_wait.indicator_of(self.rig)

    # -- helpers -------------------------------------------------------------------------------

    def _pos(self, path: PathKey) -> str:
        return str(self.loaded.source.value_position(path))

    def problem(self, path: PathKey, field_name: str, message: str) -> None:
        """Record one problem at the step's position, naming the field."""
        self.problems.append((self._pos(path), f"{field_name}: {message}"))

    def _cal(self, joint: str) -> Calibration:
        """The calibration of a joint's motor on the first leg (the one poses are given in)."""
        return self.motors[self.first[joint]].calibration

    def _header(self, at: _At, label: str, estimate_s: float) -> _Header:
        return _Header(
            index=len(self.steps),
            label=label,
            configuration=at.config.name,
            repeat=at.repeat,
            position=self._pos(at.path),
            duration_s=round(estimate_s, 3),
        )

    # -- the walk ------------------------------------------------------------------------------

    def plan(self) -> Plan:
        """The plan, or ``ProtocolError`` listing every problem found."""
        self.predictor.search_ahead(self._stance_requests())
        try:
            return self._plan()
        finally:
            self.predictor.close()

    def _stance_requests(self) -> list[StanceRequest]:
        """The stances the configurations' pose steps will ask for, in walk order, on the
        geometry each configuration sets (a guess the walk checks: a stance asked for is the
        one searched, a request the walk does not make is wasted work only)."""
        requests: list[StanceRequest] = []
        for config in self.protocol.configurations:
            try:
                lengths = preset(config.preset).with_overrides(**config.lengths)
            except ValueError:
                continue  # a problem the walk reports
            for step in _unrolled(config.steps or self.protocol.steps):
                if isinstance(step, spec.PoseStep) and step.stance_start is not None:
                    target = step.stance_start
                    requests.append((target, lengths, step.mode, *self._stance_limits(target)))
        return requests

    def _stance_limits(
        self, target: spec.StanceStart, swing_height_m: float = 0.0
    ) -> tuple[float, float]:
        """The condition-number ceiling and the swing clearance a stance is searched with."""
        ceiling = target.kappa_max or self.rig.limits.condition_number_max
        return ceiling, max(target.clearance, swing_height_m)

    def _plan(self) -> Plan:
        # The motors start at their zero (the twin's start; a calibrated motor's power-up).
        start = {m: float(self._cal(m).link_angle(0.0)) for m in MOTORS}
        state = _State(lengths=LinkLengths(**self.rig.geometry), q_rad=start)
        self._check_bus()
        for ci, config in enumerate(self.protocol.configurations):
            planned = self._configuration(ci, config, state.lengths)
            if planned is None:
                continue
            self.configurations.append(planned)
            if config.steps:
                self._walk(config.steps, ("configurations", ci, "steps"), planned, state, None)
            else:
                self._walk(self.protocol.steps, ("steps",), planned, state, None)
            if planned.lengths != state.lengths:
                self.problem(
                    ("configurations", ci),
                    f"configurations[{ci}]",
                    f"{config.name!r} needs other link lengths than the bench has, but "
                    "no set_geometry step brings it there",
                )
        self._raise_problems()
        return Plan(
            protocol=self.protocol.protocol,
            rig=self.rig.rig,
            simulated=self.rig.simulated,
            configurations=self.configurations,
            steps=self.steps,
            marginal_band=self.protocol.expectations.marginal_band,
            control_rate_hz=self.rig.control_rate,
            scale_sign=self.rig.scale.sign,
            torque_constant_nm_per_a={
                m: v.torque_constant_nm_per_a for m, v in self.motors.items()
            },
            calibration={m: v.calibration for m, v in self.motors.items()},
            uncertainty=self.uncertainty,
            prediction_sensitivity_max_per_mm=self.rig.limits.prediction_sensitivity_max,
            supply=self.rig.supply.plan_model() if self.rig.supply else None,
            legs=self.rig.leg_names() or None,
        )

    def _check_bus(self) -> None:
        """The control loop's frames fit on the bus (a problem naming the rate that does)."""
        problem = bus_problem(self.rig)
        if problem is not None:
            where = self.rig_loaded.source.value_position(("control_rate",))
            self.problems.append((str(where), f"control_rate: {problem}"))

    def _raise_problems(self) -> None:
        if not self.problems:
            return
        ordered = sorted(set(self.problems), key=_position_key)
        lines = [f"{pos}: {msg}" for pos, msg in ordered]
        raise ProtocolError(
            f"{self.loaded.path}: the protocol does not plan on rig {self.rig.rig!r} "
            f"({len(lines)} problem{'s' if len(lines) > 1 else ''}):\n  " + "\n  ".join(lines),
            lines,
        )

    def _walk(
        self,
        steps: list[spec.Step],
        base: PathKey,
        config: PlannedConfiguration,
        state: _State,
        repeat: int | None,
    ) -> None:
        for i, step in enumerate(steps):
            at = _At((*base, i), config, repeat)
            if isinstance(step, spec.RepeatStep):
                for r in range(step.times):
                    self._walk(step.steps, (*at.path, "repeat", "steps"), config, state, r)
            else:
                self._step(step, at, state)

    def _step(self, step: spec.Step, at: _At, state: _State) -> None:
        """Plan one step of the protocol (repeats are unrolled by ``_walk``)."""
        if self.rig.legs and not isinstance(step, ONE_OR_MANY_LEGS):
            self.problem(
                at.path,
                step.kind,
                f"a {step.kind} step drives one leg; rig {self.rig.rig!r} has legs "
                f"{', '.join(self.rig.legs)}: use gait, morph, set_geometry, hold, wait, prompt",
            )
            return
        match step:
            case spec.GaitStep():
                self._follow_path(step, at, state)
            case spec.MorphStep():
                self._set_geometry(at, state, morph=True)
            case spec.SetGeometryStep():
                self._set_geometry(at, state)
            case spec.PoseStep():
                self._pose(step, at, state)
            case spec.ClampStep() | spec.ReleaseStep():
                self._clamp_like(step, at, state)
            case spec.RampCurrentStep():
                self._ramp_current(step, at, state)
            case spec.HoldStep() | spec.WaitStep():
                self._timed(step, at)
            case spec.PromptStep():
                self._prompt(step, at)
            case spec.SampleScaleStep():
                self._sample_scale(step, at)
            case spec.FollowPathStep():
                self._follow_path(step, at, state)

    # -- configurations ------------------------------------------------------------------------

    def _configuration(
        self, ci: int, config: spec.Configuration, current: LinkLengths
    ) -> PlannedConfiguration | None:
        path: PathKey = ("configurations", ci)
        try:
            lengths = preset(config.preset).with_overrides(**config.lengths)
        except ValueError as err:
            self.problem(path, f"configurations[{ci}].lengths", str(err))
            return None
        moves, by_hand = self._geometry_changes(ci, config, lengths, current)
        if by_hand and isinstance(config.setup, spec.SetupActuators):
            self.problem(
                path,
                f"configurations[{ci}].setup",
                f"setup 'actuators' cannot change {', '.join(sorted(by_hand))}: the rig "
                "has no axis for them (use setup: {method: prompt})",
            )
        default = self.protocol.expectations.default
        tol = config.expect or default
        criterion = tol.criterion or default.criterion or "tolerance"
        published = self.protocol.published.get(config.name)
        return PlannedConfiguration(
            name=config.name,
            preset=config.preset,
            lengths=lengths,
            axis_moves_mm=moves,
            prompt_changes=by_hand,
            setup_text=config.setup.text if isinstance(config.setup, spec.SetupPrompt) else None,
            tolerance_abs_n=tol.abs,
            tolerance_rel=tol.rel,
            published_force_n=published.force if published else None,
            published_uncertainty_n=published.uncertainty if published else None,
            walking=walking_limits(config.expect_walking, self.protocol.expectations.walking),
            criterion=criterion,
        )

    def _geometry_changes(
        self, ci: int, config: spec.Configuration, lengths: LinkLengths, current: LinkLengths
    ) -> tuple[dict[str, float], dict[str, float]]:
        """Stage moves (axis -> target mm) and lengths the operator sets by hand (link -> m)."""
        by_prompt = isinstance(config.setup, spec.SetupPrompt)
        moves: dict[str, float] = {}
        by_hand: dict[str, float] = {}
        for link, length in lengths.as_dict().items():
            unchanged = math.isclose(length, getattr(current, link), abs_tol=1e-9)
            axes = self.rig.link_axes(link)
            if axes and not by_prompt:
                for name, axis in axes.items():
                    self._check_travel(ci, config.name, name, length, axis.travel)
                    moves[name] = length * 1000.0
            elif not unchanged:
                by_hand[link] = length
        return moves, by_hand

    def _check_travel(
        self, ci: int, name: str, link: str, length: float, travel: tuple[float, float]
    ) -> None:
        low, high = travel
        if not low - 1e-9 <= length <= high + 1e-9:
            self.problem(
                ("configurations", ci),
                f"configurations[{ci}]",
                f"{name!r} needs {link} = {length * 100:g} cm, outside the "
                f"{link} axis range [{low * 100:g}, {high * 100:g}] cm",
            )

    # -- geometry --------------------------------------------------------------------------------

    def _set_geometry(self, at: _At, state: _State, morph: bool = False) -> None:
        config = at.config
        name = "morph" if morph else "set_geometry"
        if state.clamped:
            self.problem(at.path, name, "the foot is clamped: release it first")
        axes = self.rig.stage.axes if self.rig.stage else {}
        duration = estimate.set_geometry_s(
            {
                axis: target_mm - getattr(state.lengths, split_name(axis)[1]) * 1000.0
                for axis, target_mm in config.axis_moves_mm.items()
            },
            {axis: spec_.speed * 1000.0 for axis, spec_ in axes.items()},
        )
        hold = self._morph_hold(at, state) if morph else None
        prompt = None
        if config.prompt_changes:
            changes = ", ".join(f"{k} to {v * 100:g} cm" for k, v in config.prompt_changes.items())
            prompt = config.setup_text or f"Set link {changes} for {config.name!r}"
            duration += estimate.PROMPT_S
        params = SetGeometryParams(
            lengths_m=config.lengths,
            axis_moves_mm=dict(config.axis_moves_mm),
            prompt=prompt,
            hold_link_rad=hold,
        )
        label = ("morph to " if morph else "") + lengths_text(config.lengths)
        header = self._header(at, label, duration + (estimate.POSE_SETTLE_S if morph else 0.0))
        self.steps.append(SetGeometryStep(**header, params=params))
        state.lengths = config.lengths
        state.pose = None  # the foot moved with the geometry: the next pose starts from afresh

    def _morph_hold(self, at: _At, state: _State) -> dict[str, float] | None:
        """The link angles every leg holds through the morph (a problem when none stays
        usable, below the condition ceiling and inside the motor windows all through)."""
        speeds = {}
        for axis, spec_ in (self.rig.stage.axes if self.rig.stage else {}).items():
            speeds[split_name(axis)[1]] = spec_.speed
        geometries = morph_geometries(state.lengths, at.config.lengths, speeds)
        near = (state.pose.q_rad["A"], state.pose.q_rad["D"]) if state.pose else None
        found = morph_hold_angles(geometries, near, self.rig.limits.condition_number_max)
        if found is None:
            self.problem(
                at.path,
                "morph",
                f"no pose keeps the leg usable from {lengths_text(state.lengths)} to "
                f"{lengths_text(at.config.lengths)}",
            )
            return None
        q = dict(zip(LEG_JOINTS, found, strict=True))
        if self._motor_positions(q, at, "morph") is None:
            return None
        state.pose = None  # the foot moves with the geometry
        return {name: q[joint] for leg in self.legs for joint, name in joint_map(leg).items()}

    # -- poses ---------------------------------------------------------------------------------

    def _stance_or_problem(
        self,
        target: spec.StanceStart,
        state: _State,
        mode: str,
        at: _At,
        field_name: str,
        swing_height_m: float = 0.0,
    ) -> tuple[Stance, StanceInfo] | None:
        """The best stance in the present geometry (its swing clearance: the target's, or a
        walk's swing height if higher) and what the plan records of it, or None with the reason
        as a problem."""
        ceiling, clearance = self._stance_limits(target, swing_height_m)
        try:
            stance = self.predictor.stance(target, state.lengths, mode, ceiling, clearance)
        except UnreachablePose as err:
            self.problem(at.path, field_name, f"{err} in {lengths_text(state.lengths)}")
            return None
        return stance, stance_info(stance, target, ceiling, clearance)

    def _solve_pose(
        self,
        foot: Point,
        mode: WorkingMode,
        lengths: LinkLengths,
        at: _At,
        source: Literal["foot", "stance_start"],
        stance: StanceInfo | None,
        name: str,
    ) -> PlannedPose | None:
        """The pose of a foot target, or None with every reason it cannot be one as problems."""
        try:
            solved = inverse_kinematics(lengths, foot[0], foot[1], mode)
        except UnreachablePose as err:
            self.problem(at.path, name, f"{err} in {lengths_text(lengths)}")
            return None
        jac = jacobian(lengths, solved)
        kappa = float(condition_number(jac))
        ok = self._check_usable(foot, bool(solved.usable), kappa, at, name)
        q = {k: float(getattr(solved, f"q_{k.lower()}")) for k in "ABCD"}
        motor_pos = self._motor_positions(q, at, name)
        if not ok or motor_pos is None:
            return None
        forces = max_force_per_nm(jac)
        sensitivity = pose_sensitivity_per_mm(lengths, foot, mode)
        return PlannedPose(
            foot_m=(float(foot[0]), float(foot[1])),
            mode=mode,
            q_rad=q,
            motor_position_rad=motor_pos,
            condition_number=kappa,
            max_fx_per_nm=float(forces.fx_per_nm),
            fx_torque_signs=(_sign(forces.signs_x[0]), _sign(forces.signs_x[1])),
            source=source,
            stance=stance,
            branch="up" if str(assembly_branch(solved)) == "up" else "down",
            sensitivity_per_mm=sensitivity,
        )

    def _check_usable(self, foot: Point, usable: bool, kappa: float, at: _At, name: str) -> bool:
        """Inside the usable workspace and below the rig's condition ceiling (else problems)."""
        ceiling = self.rig.limits.condition_number_max
        where = f"foot ({foot[0]:.4f}, {foot[1]:.4f}) m"
        if not usable:
            self.problem(
                at.path,
                name,
                f"{where} is outside the usable workspace: an elbow is below the foot",
            )
        if not kappa <= ceiling:
            self.problem(
                at.path,
                name,
                f"{where} is near-singular: "
                f"condition number {kappa:.1f} above the rig's ceiling {ceiling:g}",
            )
        return usable and kappa <= ceiling

    def _motor_positions(self, q: dict[str, float], at: _At, name: str) -> dict[str, float] | None:
        """The motor angles of link angles, each inside its window (None: a problem each)."""
        positions: dict[str, float] = {}
        inside = True
        for leg, motor in ((leg, m) for leg in self.legs for m in MOTORS):
            name = joint_map(leg)[motor]
            low, high = self.rig.motors[name].limits.position
            position = _motor_turn(q[motor], self.motors[name].calibration, (low, high))
            if leg == self.legs[0]:
                positions[motor] = position
            if not low <= position <= high:
                inside = False
                self.problem(
                    at.path,
                    name,
                    f"motor {name} would be at {position:+.3f} rad, outside "
                    f"its position window [{low:+.3f}, {high:+.3f}] rad",
                )
        return positions if inside else None

    def _pose_target(
        self, step: spec.PoseStep, state: _State, at: _At
    ) -> tuple[Point, StanceInfo | None] | None:
        """The foot target of a pose step and the stance it starts (None: a problem)."""
        if step.stance_start is None:
            assert step.foot is not None  # the schema asks for exactly one target
            return step.foot, None
        found = self._stance_or_problem(
            step.stance_start, state, step.mode, at, "pose.stance_start"
        )
        if found is None:
            return None
        stance, info = found
        return stance.start_xy_m, info

    def _check_approach(
        self, state: _State, pose: PlannedPose, speed: float, mode: WorkingMode, at: _At
    ) -> None:
        """The straight approach from the last pose must stay in the usable workspace."""
        if state.pose is None:
            return
        start = state.pose.foot_m
        if math.dist(start, pose.foot_m) > 1e-6:
            line = approach_path(state.lengths, start, pose.foot_m, speed, 50.0, mode)
            if not line.feasible or not line.state.usable.all():
                self.problem(
                    at.path,
                    "pose",
                    f"the straight approach from ({start[0]:.3f}, {start[1]:.3f}) m "
                    "leaves the usable workspace",
                )

    def _pose(self, step: spec.PoseStep, at: _At, state: _State) -> None:
        name = "pose"
        if state.clamped:
            self.problem(at.path, name, "the foot is clamped: release it before moving")
        target = self._pose_target(step, state, at)
        if target is None:
            return
        source: Literal["foot", "stance_start"] = "foot" if target[1] is None else "stance_start"
        pose = self._solve_pose(target[0], step.mode, state.lengths, at, source, target[1], name)
        if pose is None:
            return
        self._check_approach(state, pose, step.speed, step.mode, at)
        goal = {m: float(self._cal(m).link_angle(pose.motor_position_rad[m])) for m in MOTORS}
        duration = estimate.approach_s(
            state.lengths,
            state.q_rad,
            pose.foot_m,
            goal,
            step.mode,
            step.speed,
            self.rig.limits.joint_speed_max,
        )
        label = f"foot ({pose.foot_m[0]:.3f}, {pose.foot_m[1]:.3f}) m"
        header = self._header(at, label, duration)
        self.steps.append(PoseStep(**header, params=PoseParams(pose=pose, speed_m_s=step.speed)))
        state.pose = pose
        state.q_rad = goal

    # -- clamp, prompts, waits -----------------------------------------------------------------

    def _clamp_like(self, step: spec.ClampStep | spec.ReleaseStep, at: _At, state: _State) -> None:
        clamp = isinstance(step, spec.ClampStep)
        self._check_clamp(step.method, clamp, at, state)
        text = step.text or ("Clamp the foot to the rail" if clamp else "Release the foot")
        header = self._header(at, text, estimate.PROMPT_S)
        params = ClampParams(method=step.method, prompt=text)
        self.steps.append(
            ClampStep(**header, params=params) if clamp else ReleaseStep(**header, params=params)
        )
        state.clamped = clamp

    def _check_clamp(self, method: str, clamp: bool, at: _At, state: _State) -> None:
        """The rig can clamp that way, a clamp knows where the foot is, a release carries no
        current."""
        kind = "clamp" if clamp else "release"
        if method == "actuator" and self.rig.clamp != "actuator":
            self.problem(
                at.path,
                f"{kind}.method",
                "the rig has no clamp actuator (rig file: clamp: prompt); use method: prompt",
            )
        if clamp and state.pose is None:
            self.problem(at.path, kind, "clamp needs a pose step before it (where is the foot?)")
        if not clamp and _carries_current(state):
            self.problem(at.path, kind, "currents are not zero: ramp them to 0 A before releasing")

    def _timed(self, step: spec.HoldStep | spec.WaitStep, at: _At) -> None:
        params = DurationParams(duration_s=step.duration)
        if isinstance(step, spec.HoldStep):
            header = self._header(at, f"hold {step.duration:g} s", step.duration)
            self.steps.append(HoldStep(**header, params=params))
        else:
            header = self._header(at, f"wait {step.duration:g} s", step.duration)
            self.steps.append(WaitStep(**header, params=params))

    def _prompt(self, step: spec.PromptStep, at: _At) -> None:
        header = self._header(at, step.text, estimate.PROMPT_S)
        self.steps.append(PromptStep(**header, params=PromptParams(prompt=step.text)))

    def _sample_scale(self, step: spec.SampleScaleStep, at: _At) -> None:
        lines = None
        if step.wait_stable and step.duration is None:
            history = scale_wait.tension_history(self.steps)
            lines = scale_wait.expected_lines(
                self.indicator, history, step.samples or 1, step.timeout
            )
        duration = estimate.sample_scale_s(
            step.samples, step.duration, lines, self.indicator.rate_hz
        )
        what = f"{step.samples} samples" if step.samples else f"for {step.duration:g} s"
        header = self._header(at, what + (" (stable)" if step.wait_stable else ""), duration)
        params = SampleScaleParams(
            samples=step.samples,
            duration_s=step.duration,
            wait_stable=step.wait_stable,
            timeout_s=step.timeout,
            peak=step.peak,
        )
        self._check_manual_sampling(step, at)
        self.steps.append(SampleScaleStep(**header, params=params))

    def _check_manual_sampling(self, step: spec.SampleScaleStep, at: _At) -> None:
        """A person types readings one by one (samples: N); a peak-hold value is typed."""
        manual = self.rig.scale.kind == "manual"
        if manual and step.samples is None:
            self.problem(
                at.path,
                "sample_scale.duration",
                "the rig's scale is manual (a person types each reading): give samples: N",
            )
        if step.peak and not manual:
            self.problem(
                at.path,
                "sample_scale.peak",
                "peak: true is a peak-hold value a person types: the rig's scale is serial "
                "(it streams live values); remove peak or use a manual scale",
            )

    # -- currents ------------------------------------------------------------------------------

    def _ramp_signs(self, step: spec.RampCurrentStep, pose: PlannedPose) -> tuple[int, int]:
        """Link-torque signs of the ramp: those that tension the scale's cable, or as given."""
        if step.direction == "max_fx":
            sign = self.rig.scale.sign
            return sign * pose.fx_torque_signs[0], sign * pose.fx_torque_signs[1]
        assert not isinstance(step.direction, str)  # the schema allows max_fx or two signs
        return step.direction

    def _check_current(self, motor: str, current: float, at: _At) -> float:
        """The torque of ``current`` on ``motor``, both checked against the rig's limits."""
        limits = self.rig.motors[motor].limits
        if current > limits.current:
            self.problem(
                at.path,
                "ramp_current.to",
                f"{current:g} A for motor {motor} is above the "
                f"rig's current limit {limits.current:g} A",
            )
        torque = self.motors[motor].motor_torque_nm(current)
        if torque > limits.torque:
            self.problem(
                at.path,
                "ramp_current.to",
                f"{current:g} A gives {torque:.2f} N·m on motor "
                f"{motor}, above its torque limit {limits.torque:g} N·m",
            )
        return torque

    def _ramp_current(self, step: spec.RampCurrentStep, at: _At, state: _State) -> None:
        name = "ramp_current"
        magnitudes = {m: step.current_a(m) for m in MOTORS}
        if state.pose is None:
            self.problem(at.path, name, "a ramp needs a pose step before it")
            return
        if any(v > 0 for v in magnitudes.values()) and not state.clamped:
            self.problem(
                at.path, name, "the foot is not clamped: a current ramp would swing the leg"
            )
        signs = self._ramp_signs(step, state.pose)
        currents, torques, motor_currents = {}, {}, {}
        for motor, sign in zip(MOTORS, signs, strict=True):
            torque = self._check_current(motor, magnitudes[motor], at)
            currents[motor] = sign * magnitudes[motor] + 0.0  # + 0.0 turns -0.0 into 0.0
            torques[motor] = sign * torque + 0.0
            motor_currents[motor] = self.motors[motor].calibration.to_motor(currents[motor]) + 0.0
        predicted = _foot_force_at(state.lengths, state.pose, torques["A"], torques["D"])
        self._check_foot_force(predicted, at)
        expected = self.predictor.ramp(
            at.config.name, state.lengths, state.pose, currents, step.direction == "max_fx"
        )
        label = f"τ signs A {signs[0]:+d}, D {signs[1]:+d}: {max(magnitudes.values()):g} A"
        label += f" in {step.duration:g} s"
        params = RampCurrentParams(
            from_current_a=dict(state.current_a),
            current_a=currents,
            torque_nm=torques,
            from_motor_current_a=dict(state.motor_current_a),
            motor_current_a=motor_currents,
            predicted_fx_n=float(predicted[0]),
            predicted_fy_n=float(predicted[1]),
            predicted_scale_n=expected.scale_n,
            duration_s=step.duration,
            predicted_scale_u_n=expected.u_n,
            other_end=expected.other_end,
        )
        self.steps.append(RampCurrentStep(**self._header(at, label, step.duration), params=params))
        state.current_a = currents
        state.motor_current_a = motor_currents

    def _check_foot_force(self, predicted: np.ndarray, at: _At) -> None:
        ceiling = self.rig.limits.foot_force_max
        if float(np.hypot(*predicted)) > ceiling:
            self.problem(
                at.path,
                "ramp_current.to",
                f"the predicted foot force {np.hypot(*predicted):.1f} "
                f"N is above the rig's ceiling {ceiling:g} N",
            )

    # -- walking -------------------------------------------------------------------------------

    def _walk_cycle(
        self, step: spec.FollowPathStep, stance: Stance, state: _State, at: _At
    ) -> JointPath | None:
        """One cycle of the walk, checked to stay usable (None: a problem)."""
        cycle = walk_cycle(
            state.lengths,
            (stance.x_start_m, stance.y_m),
            (stance.x_end_m, stance.y_m),
            step.stance_duration,
            step.swing_duration,
            step.swing_height,
            1,
            200.0,
            step.mode,
            match_ground=isinstance(step, spec.GaitStep) and bool(self.rig.legs),
        )
        if not cycle.feasible or not cycle.state.usable.all():
            self.problem(
                at.path,
                "follow_path.swing_height",
                f"the swing of {step.swing_height * 1000:g} mm leaves the usable workspace"
                + (
                    " (a gait's swing runs on past both ends of the stance to meet the floor at "
                    "the stance's speed)"
                    if isinstance(step, spec.GaitStep) and self.rig.legs
                    else ""
                ),
            )
            return None
        return cycle

    def _check_path_windows(self, cycle: JointPath, at: _At) -> None:
        """Every motor stays inside its position window along the path."""
        for leg, (joint, q) in (
            (leg, jq) for leg in self.legs for jq in (("A", cycle.q_a), ("D", cycle.q_d))
        ):
            motor = joint_map(leg)[joint]
            cal = self.motors[motor].calibration
            low, high = self.rig.motors[motor].limits.position
            first = _motor_turn(float(q[0]), cal, (low, high))
            positions = cal.to_motor(np.unwrap(q - cal.offset_rad))
            positions += first - positions[0]
            if positions.min() < low or positions.max() > high:
                self.problem(
                    at.path,
                    "follow_path",
                    f"motor {motor} leaves its position window "
                    f"[{low:+.3f}, {high:+.3f}] rad along the path",
                )

    def _follow_path(self, step: spec.FollowPathStep, at: _At, state: _State) -> None:
        name = "follow_path"
        if state.clamped:
            self.problem(at.path, name, "the foot is clamped: release it before walking")
            return
        sweep = self.rig.scale.sign
        if step.load is not None and stance_sweep(step.stance.direction) != sweep:
            self.problem(
                at.path,
                f"{name}.stance.direction",
                f"a walk dragging a load pushes the carriage the way that tensions the scale "
                f"(the rig's scale sign {sweep:+d}): the stance must sweep the foot that way, "
                f"starting at its {stance_start_for_sweep(sweep)} end "
                f"(direction: {stance_start_for_sweep(sweep)})",
            )
            return
        found = self._stance_or_problem(
            step.stance, state, step.mode, at, f"{name}.stance", step.swing_height
        )
        if found is None:
            return
        stance = found[0]
        cycle = self._walk_cycle(step, stance, state, at)
        if cycle is None:
            return
        self._check_path_windows(cycle, at)
        start: Point = (stance.x_start_m, stance.y_m)
        pose = self._solve_pose(start, step.mode, state.lengths, at, "stance_start", None, name)
        if pose is None:
            return
        distance = math.dist(state.pose.foot_m, start) if state.pose else FIRST_APPROACH_DISTANCE_M
        period = step.stance_duration + step.swing_duration
        duration = estimate.follow_path_s(distance, WALK_APPROACH_SPEED_M_S, step.cycles, period)
        label = f"walk {step.cycles} cycles, stride {stance.stride_m * 1000:g} mm"
        phases = None
        if isinstance(step, spec.GaitStep) and self.rig.legs:
            phases = {leg: (i * step.phase_offset) % 1.0 for i, leg in enumerate(self.rig.legs)}
            label = f"gait of {len(phases)} legs (phase offset {step.phase_offset:g}), " + label
        params = FollowPathParams(
            stance_start_m=start,
            stance_end_m=(stance.x_end_m, stance.y_m),
            stance_duration_s=step.stance_duration,
            swing_duration_s=step.swing_duration,
            swing_height_m=step.swing_height,
            cycles=step.cycles,
            mode=step.mode,
            start_pose=pose,
            load=_load(step.load, start),
            phases=phases,
        )
        if step.load is not None:
            label += f", dragging {step.load.mass:.3g} kg"
        header = self._header(at, label, duration)
        self.steps.append(FollowPathStep(**header, params=params))
        state.pose = pose
        state.q_rad = {m: pose.q_rad[m] for m in MOTORS}  # a cycle ends where it starts


#: Steps that plan on a rig with any number of legs (the others drive one leg and its clamp).
ONE_OR_MANY_LEGS = (
    spec.GaitStep,
    spec.MorphStep,
    spec.SetGeometryStep,
    spec.HoldStep,
    spec.WaitStep,
    spec.PromptStep,
    spec.RepeatStep,
)


def _load(load: spec.LoadSpec | None, start: Point) -> LoadParams | None:
    """The load of a walk on the carriage and what the operator is asked around it."""
    if load is None:
        return None
    hooked = (
        f"hook the {load.mass:.3g} kg load to the crane scale's cable"
        if load.mass > 0
        else ("leave the scale's cable unhooked")
    )
    return LoadParams(
        mass_kg=load.mass,
        static_friction=load.static_friction,
        kinetic_friction=load.kinetic_friction,
        setup_prompt=(
            f"Unlock the leg's vertical rail and lower it onto the rail's carriage: foot at "
            f"({start[0] * 1000:.1f}, {start[1] * 1000:.1f}) mm on the carriage, the rail stop "
            f"set just below so the swing clears it; {hooked}"
        ),
        teardown_prompt="Lift the leg off the carriage onto its stop and unhook the load",
    )


def walking_limits(
    own: WalkingExpectations | None, default: WalkingExpectations | None
) -> WalkingLimits | None:
    """A configuration's walking checks (its own over the protocol's default), SI; None if none."""
    chosen = own.over(default) if own is not None else default
    if chosen is None or chosen.empty:
        return None
    return WalkingLimits(
        tracking_rms_m=chosen.tracking.rms if chosen.tracking else None,
        tracking_max_m=chosen.tracking.max if chosen.tracking else None,
        flatness_rms_m_s=chosen.stance_flatness.rms if chosen.stance_flatness else None,
        speed_band=chosen.stance_speed.band if chosen.stance_speed else None,
        alignment_min=chosen.work_alignment.min if chosen.work_alignment else None,
        no_slip_mu=chosen.no_slip.mu if chosen.no_slip else None,
        drag_force_min_n=chosen.drag_force.min if chosen.drag_force else None,
    )


def _carries_current(state: _State) -> bool:
    return any(abs(v) > 1e-9 for v in state.current_a.values())


def _motor_turn(link_rad: float, calibration: Calibration, window: tuple[float, float]) -> float:
    """The motor angle of a link angle, on the turn nearest the middle of the motor window."""
    base = calibration.motor_position(link_rad)
    middle = 0.5 * (window[0] + window[1])
    return base + 2.0 * math.pi * round((middle - base) / (2.0 * math.pi))


def _foot_force_at(
    lengths: LinkLengths, pose: PlannedPose, tau_a: float, tau_d: float
) -> np.ndarray:
    state = inverse_kinematics(lengths, pose.foot_m[0], pose.foot_m[1], pose.mode)
    return np.asarray(foot_force(jacobian(lengths, state), tau_a, tau_d))


def _sign(value: float) -> Literal[-1, 1]:
    """+1 or -1 of a sign the model computed (never 0)."""
    return 1 if value >= 0 else -1


def lengths_text(lengths: LinkLengths) -> str:
    """``A 10 B 20 C 20 D 10 E 5 N 10 cm`` for messages."""
    return " ".join(f"{k} {v * 100:g}" for k, v in lengths.as_dict().items()) + " cm"


def _position_key(item: tuple[str, str]) -> tuple[int, int, str]:
    parts = item[0].rsplit(":", 2)
    try:
        return int(parts[1]), int(parts[2]), item[1]
    except (IndexError, ValueError):
        return 0, 0, item[1]


def make_plan(protocol: Loaded[spec.Protocol], rig: Loaded[Rig]) -> Plan:
    """Resolve and check ``protocol`` on ``rig``; ``ProtocolError`` lists every problem."""
    return Planner(protocol, rig).plan()
