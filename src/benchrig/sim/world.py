"""The simulated physical bench: two joints under the MIT law, the clamp, link lengths, forces.

Time is the wall clock (``time.monotonic``) and the state is integrated lazily up to "now" each
time anything looks at it, so the world needs no thread of its own; a motor's frame takes effect
at its bus time, and while frames come a look integrates only up to the last
(``benchrig.sim.frame_clock``). Free joints are a reflected
rotor inertia with damping and Coulomb friction, integrated semi-implicitly (stable at any Kp,
Kd of the MIT ranges). Clamped joints sit at the clamp pose plus a small compliance, and the foot
pushes with F = J^-T tau_actual (``benchrig.model``). A free foot may walk on the rail's carriage
(``engage_ground``, ``benchrig.sim.ground``): the carriage's force on the foot acts on the joints
as J^T F. Thread-safe.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from benchrig.devices.ak60.codec import ZERO_COMMAND, MitCommand
from benchrig.errors import DeviceError, RigError, UnreachablePose
from benchrig.model import (
    LINK_NAMES,
    Calibration,
    LinkLengths,
    foot_force,
    forward_kinematics,
    jacobian,
    preset,
)
from benchrig.sim.frame_clock import FrameClock, frame_time
from benchrig.sim.ground import GroundEvent, GroundParams, GroundReading, Load, RailGround

JOINTS: tuple[str, ...] = ("A", "D")
#: Integration step while the foot is on the carriage (its contact is stiff), and the most
#: steps one catch-up may take (a 5 s host stall).
GROUND_STEP_S = 2.5e-4
GROUND_MAX_SUBSTEPS = 20_000
#: The foot's position is re-linearised once the joints moved this far (rad, sum of both).
FOOT_RELINEARISE_RAD = 2e-3
#: A bound on the foot's second derivative in the link angles (m/rad²; the links are 0.05-0.27 m):
#: the first-order foot is off by at most half this times the angle moved, squared. A foot in
#: the air is re-linearised only once that could reach half its clearance, not every 2 mrad
#: (in a fast swing that was a forward kinematics every step of both legs, and the twins' thread
#: fell behind the command stream).
FOOT_CURVATURE_M = 2.0


#: The twin's true calibration: motor zero at the baseline pose with the foot at (0.05, -0.20) m.
HOME_Q_A_RAD = -2.6220141886630850
HOME_Q_D_RAD = 0.0
DEFAULT_CALIBRATION: dict[str, Calibration] = {
    "A": Calibration(HOME_Q_A_RAD, 1),
    "D": Calibration(HOME_Q_D_RAD, 1),
}


@dataclass(frozen=True)
class WorldParams:
    """Physical parameters of the twin bench and its discrepancies from the ideal model."""

    inertia_kg_m2: float = 2e-3
    """Reflected rotor plus link inertia about each motor axis."""
    damping_nm_s_per_rad: float = 0.01
    """Viscous damping of each joint."""
    friction_nm: float = 0.0
    """Coulomb friction per joint (a discrepancy: it eats torque before the foot)."""
    joint_stiffness_nm_per_rad: float = 500.0
    """Compliance of a clamped joint: it yields tau / k from the clamp pose."""
    torque_constant_nm_per_a: float = 0.78
    """Kt the firmware uses to turn torque commands into current (and reports current with);
    ``SimWorld(torque_constants=...)`` sets one per joint instead."""
    torque_constant_error: float = 1.0
    """Actual Kt / firmware Kt (a discrepancy common to both motors)."""
    peak_current_a: float = 11.2
    """Phase-current ceiling of the driver."""
    ambient_c: float = 25.0
    thermal_rise_c_per_a2: float = 1.5
    """Steady temperature rise per A² of current."""
    thermal_time_constant_s: float = 120.0
    trip_temperature_c: float = 100.0
    """Firmware over-temperature trip: torque cut, error 1 latched."""
    supply_voltage_v: float = 24.0
    bus_current_limit_a: float | None = None
    """Supply current limit (the paper's "1 A"), shared by both motors; None: unlimited."""
    phase_resistance_ohm: float = 0.3
    """Per-phase resistance of each motor: its copper loss is 3/2 R I² with I the q-axis
    current (I_d = 0), what the motor reports (an assumed AK60-6 figure, see the rig schema)."""
    driver_quiescent_w: float = 2.4
    """Each driver's own draw from the supply (the manual's standby <= 50 mA at 48 V)."""
    scale_sign: int = 1
    """The scale reads max(scale_sign * F_x, 0)."""
    max_step_s: float = 5e-4
    """Largest integration step; longer gaps are split (at most ``max_substeps`` steps)."""
    max_substeps: int = 400
    ground_step_s: float = GROUND_STEP_S
    """Integration step while the foot is on the carriage (its contact is stiff)."""


@dataclass
class JointState:
    """One actuator: mechanics, firmware command, electrical and thermal state (internal)."""

    name: str
    position_rad: float = 0.0
    velocity_rad_s: float = 0.0
    command: MitCommand = ZERO_COMMAND
    active: bool = True
    weak_factor: float = 1.0
    friction_nm: float = 0.0
    firmware_torque_nm: float = 0.0
    current_a: float = 0.0
    actual_torque_nm: float = 0.0
    temperature_c: float = 25.0
    error: int = 0
    forced_temperature_c: float | None = None
    clamp_position_rad: float = 0.0
    torque_constant_nm_per_a: float = 0.78


@dataclass(frozen=True)
class JointReading:
    """What the firmware can report of a joint (its own frame, SI units)."""

    position_rad: float
    velocity_rad_s: float
    current_a: float
    torque_nm: float
    temperature_c: float
    error: int


@dataclass
class _Clamp:
    foot_m: tuple[float, float]
    jacobian: np.ndarray  # J at the clamp pose, 2x2


@dataclass(frozen=True)
class _FootLine:
    """Foot position and Jacobian at one pair of link angles (a first-order model near them)."""

    q_a: float
    q_d: float
    x: float
    y: float
    jac: tuple[tuple[float, float], tuple[float, float]]

    def at(self, q_a: float, q_d: float) -> tuple[float, float]:
        """The foot at nearby link angles."""
        (j00, j01), (j10, j11) = self.jac
        da, dd = q_a - self.q_a, q_d - self.q_d
        return self.x + j00 * da + j01 * dd, self.y + j10 * da + j11 * dd

    def velocity(self, w_a: float, w_d: float) -> tuple[float, float]:
        """J q_dot."""
        (j00, j01), (j10, j11) = self.jac
        return j00 * w_a + j01 * w_d, j10 * w_a + j11 * w_d

    def torques(self, fx: float, fy: float) -> tuple[float, float]:
        """J^T F: the link torques of a force on the foot."""
        (j00, j01), (j10, j11) = self.jac
        return j00 * fx + j10 * fy, j01 * fx + j11 * fy


class SimWorld:
    """The bench's physics and geometry, advanced lazily to the wall clock."""

    def __init__(
        self,
        lengths: LinkLengths | str = "baseline",
        *,
        params: WorldParams | None = None,
        calibration: Mapping[str, Calibration] | None = None,
        torque_constants: Mapping[str, float] | None = None,
        clock: Callable[[], float] = time.monotonic,
        ground: GroundParams | None = None,
    ) -> None:
        self.params = params or WorldParams()
        self.ground_params = ground or GroundParams()
        self.ground: RailGround | None = None
        self._ground_last: tuple[GroundReading, list[GroundEvent]] | None = None
        self._foot_line: _FootLine | None = None
        self._clock = clock
        self._lock = threading.RLock()
        self._group_advance: Callable[[float | None], None] | None = None
        self._frames = FrameClock()
        self._setting = preset(lengths) if isinstance(lengths, str) else lengths
        self._length_errors: dict[str, float] = {}
        self._lengths = self._setting
        self.calibration = dict(calibration or DEFAULT_CALIBRATION)
        kts = dict(torque_constants or {})
        for given in (self.calibration, kts):
            _only_joints(given)
        self.joints = {
            name: JointState(
                name,
                friction_nm=self.params.friction_nm,
                temperature_c=self.params.ambient_c,
                torque_constant_nm_per_a=kts.get(name, self.params.torque_constant_nm_per_a),
            )
            for name in JOINTS
        }
        self._clamp: _Clamp | None = None
        self._start = clock()
        self._t = self._start

    # ---- time ---------------------------------------------------------------------------
    def now_s(self) -> float:
        """Seconds since the world started."""
        return self._clock() - self._start

    def wait_s(self, seconds: float) -> None:
        """Let ``seconds`` of the world's time pass (a person doing something slowly); nothing
        to wait for on a clock that is not the wall's (a test's own clock moves by itself)."""
        if self._clock is time.monotonic and seconds > 0.0:
            time.sleep(seconds)

    def frame_time(self, bus_timestamp_s: float) -> float | None:
        """This world's clock at a CAN frame's bus time (None: the frame has no usable one)."""
        return frame_time(self._clock(), bus_timestamp_s)

    def join(self, lock: threading.RLock, advance: Callable[[float | None], None]) -> None:
        """Be advanced with other worlds in lockstep (legs of one body on one floor): one lock
        for all of them, and ``advance`` integrating them together (before any thread runs)."""
        self._lock = lock
        self._group_advance = advance

    def step_s(self) -> float:
        """The integration step this world needs now (s)."""
        if self.ground is not None:
            return min(self.params.max_step_s, self.params.ground_step_s)
        return self.params.max_step_s

    def advance(self, frame_s: float | None = None) -> None:
        """Integrate up to now, or up to a motor's frame of time ``frame_s`` (while frames come,
        a look at the world integrates to the last frame: ``benchrig.sim.frame_clock``)."""
        if self._group_advance is not None:
            self._group_advance(frame_s)
            return
        with self._lock:
            now = self._frames.target(self._clock(), frame_s)
            gap = now - self._t
            if gap <= 0:
                return
            step_s, most = self.params.max_step_s, self.params.max_substeps
            if self.ground is not None:
                step_s, most = min(step_s, self.params.ground_step_s), GROUND_MAX_SUBSTEPS
            steps = min(max(1, math.ceil(gap / step_s)), most)
            dt = gap / steps
            for _ in range(steps):
                self._step(dt)
            self._t = now

    # ---- the actuators ------------------------------------------------------------------
    def command(self, joint: str, cmd: MitCommand, frame_s: float | None = None) -> None:
        """The firmware of ``joint`` takes a new MIT command (held until the next), at the
        frame's time ``frame_s`` (world clock) if given."""
        with self._lock:
            self.advance(frame_s)
            self.joints[joint].command = cmd
            self._drive()  # the current loop takes the new command at once

    def set_active(self, joint: str, active: bool) -> None:
        """Motor mode on or off (legacy enter/exit); off means no torque."""
        with self._lock:
            self.advance()
            state = self.joints[joint]
            state.active = active
            if not active:
                state.command = ZERO_COMMAND

    def set_zero(self, joint: str) -> None:
        """The firmware's encoder zero moves to the present position (the true calibration
        follows, so the link angle is unchanged)."""
        with self._lock:
            self.advance()
            state = self.joints[joint]
            self.calibration[joint] = self.calibration[joint].at_zero(state.position_rad)
            state.clamp_position_rad -= state.position_rad
            state.position_rad = 0.0
            state.command = ZERO_COMMAND

    def set_weak(self, joint: str, factor: float) -> None:
        """Actual torque = ``factor`` x what the firmware believes (a weak motor)."""
        with self._lock:
            self.advance()
            self.joints[joint].weak_factor = factor

    def set_friction(self, joint: str, friction_nm: float) -> None:
        """Coulomb friction of a joint."""
        with self._lock:
            self.advance()
            self.joints[joint].friction_nm = friction_nm

    def set_torque_constant_error(self, factor: float) -> None:
        """Actual Kt / firmware Kt of both motors."""
        with self._lock:
            self.advance()
            self.params = replace(self.params, torque_constant_error=factor)

    def force_temperature(self, joint: str, temperature_c: float | None) -> None:
        """Pin a motor's temperature (over-temperature fault); None releases it."""
        with self._lock:
            self.advance()
            self.joints[joint].forced_temperature_c = temperature_c
            self._check_trip(self.joints[joint])

    def reading(self, joint: str, frame_s: float | None = None) -> JointReading:
        """What the firmware measures now (at the frame's time ``frame_s``, if given)."""
        with self._lock:
            self.advance(frame_s)
            s = self.joints[joint]
            return JointReading(
                position_rad=s.position_rad,
                velocity_rad_s=s.velocity_rad_s,
                current_a=s.current_a,
                torque_nm=s.current_a * s.torque_constant_nm_per_a,
                temperature_c=s.temperature_c,
                error=s.error,
            )

    def link_angles(self) -> tuple[float, float]:
        """True (q_A, q_D) in rad."""
        with self._lock:
            self.advance()
            return (
                self.calibration["A"].link_angle(self.joints["A"].position_rad),
                self.calibration["D"].link_angle(self.joints["D"].position_rad),
            )

    def set_link_angles(self, q_a: float, q_d: float) -> None:
        """Put the free leg at these link angles by hand (at rest)."""
        with self._lock:
            self.advance()
            if self._clamp is not None:
                raise DeviceError("the foot is clamped: release it before moving the leg by hand")
            for name, q in (("A", q_a), ("D", q_d)):
                state = self.joints[name]
                state.position_rad = self.calibration[name].motor_position(q)
                state.velocity_rad_s = 0.0

    # ---- geometry and the clamp ---------------------------------------------------------
    @property
    def lengths(self) -> LinkLengths:
        """Present link lengths."""
        with self._lock:
            return self._lengths

    def axis_lengths_mm(self) -> dict[str, float]:
        """Link lengths by the name of the axis that would set them (the link's), mm."""
        return {k: v * 1000.0 for k, v in self.lengths.as_dict().items()}

    def set_lengths(self, **lengths_m: float) -> LinkLengths:
        """Change link lengths (the stage, the capstans, or the operator's holes): the links
        are set to these, and are as built (each set length plus its length error)."""
        with self._lock:
            if self._clamp is not None:
                raise DeviceError("the foot is clamped: release it before changing link lengths")
            if self.ground is not None:
                raise DeviceError("the foot is on the carriage: lift the leg off it first")
            self._setting = self._setting.with_overrides(**lengths_m)
            self._lengths = self._as_built()
            self._foot_line = None
            return self._lengths

    # ---- the rail's carriage under a walking foot ---------------------------------------
    def engage_ground(
        self, surface_y_m: float, load: Load, rail: RailGround | None = None
    ) -> RailGround:
        """The leg is lowered onto the carriage: its surface at ``surface_y_m`` (leg frame, the
        leg on its stop), ``load`` behind the scale; ``rail``: its foot on a floor it shares
        with other legs (``benchrig.sim.ground.SharedFloor``)."""
        with self._lock:
            self.advance()
            if self._clamp is not None:
                raise DeviceError("the foot is clamped: release it before walking on the rail")
            self.ground = rail or RailGround(
                self.ground_params, surface_y_m, load, self.params.scale_sign
            )
            return self.ground

    def clear_ground(self) -> None:
        """The leg is lifted off the carriage and the load unhooked (its last reading and events
        are kept for one more ``ground_reading``)."""
        with self._lock:
            self.advance()
            if self.ground is not None:
                self._ground_last = (self.ground.reading(), self.ground.drain_events())
            self.ground = None

    def set_foot_friction(self, static: float, kinetic: float) -> None:
        """The foot's friction on the carriage (a slippery foot), now and for later walks."""
        with self._lock:
            self.advance()
            self.ground_params = replace(
                self.ground_params, foot_static_friction=static, foot_kinetic_friction=kinetic
            )
            if self.ground is not None:
                self.ground.params = self.ground_params

    def ground_reading(self) -> tuple[GroundReading, list[GroundEvent]] | None:
        """The rail now and its events since the last call (None: the foot is not on it)."""
        with self._lock:
            self.advance()
            if self.ground is None:
                last, self._ground_last = self._ground_last, None
                return last
            return self.ground.reading(), self.ground.drain_events()

    def set_length_error(self, link: str, error_m: float) -> None:
        """The link as built is ``error_m`` longer than whatever it is set to (an as-built
        twin: a hole drilled off, a stage zeroed off); the model and the rig file do not know."""
        with self._lock:
            if self._clamp is not None:
                raise DeviceError("the foot is clamped: release it before changing link lengths")
            if self.ground is not None:
                raise DeviceError("the foot is on the carriage: lift the leg off it first")
            if link not in LINK_NAMES:
                raise RigError(f"no link {link!r}; links are {', '.join(LINK_NAMES)}")
            self._length_errors[link] = error_m
            self._lengths = self._as_built()
            self._foot_line = None

    def _as_built(self) -> LinkLengths:
        built = {k: v + self._length_errors.get(k, 0.0) for k, v in self._setting.as_dict().items()}
        short = [k for k, v in built.items() if v < 0.0]
        if short:
            raise RigError(
                f"link {short[0]} as built would be {built[short[0]] * 1000:.1f} mm long: "
                "its length error is larger than the link"
            )
        return LinkLengths(**built)

    def set_offset_error(self, joint: str, error_rad: float) -> None:
        """The motor's true calibration offset is ``error_rad`` more than the rig file says:
        the twin reports the same motor angle while the link sits ``error_rad`` further."""
        with self._lock:
            self.advance()
            cal = self.calibration[joint]
            self.calibration[joint] = Calibration(cal.offset_rad + error_rad, cal.direction)

    @property
    def clamped(self) -> bool:
        """True while the foot is clamped to the rail."""
        with self._lock:
            return self._clamp is not None

    def foot_m(self) -> tuple[float, float]:
        """Foot position now (NaN if the leg cannot assemble at these angles)."""
        q_a, q_d = self.link_angles()
        with self._lock:
            state = forward_kinematics(self._lengths, np.float64(q_a), np.float64(q_d), "down")
        return float(state.foot[0]), float(state.foot[1])

    def clamp(self) -> tuple[float, float]:
        """Clamp the foot where it is; the joints are then held there (with compliance)."""
        with self._lock:
            self.advance()
            if self.ground is not None:
                raise DeviceError("the foot is on the carriage: lift the leg off it first")
            q_a, q_d = self.link_angles()
            try:
                state = forward_kinematics(self._lengths, q_a, q_d, "down")
            except Exception as err:
                raise DeviceError(f"cannot clamp: the leg does not assemble ({err})") from err
            jac = jacobian(self._lengths, state)
            if not np.all(np.isfinite(jac)) or abs(np.linalg.det(jac)) < 1e-9:
                raise DeviceError("cannot clamp: the leg is at a singular pose")
            for s in self.joints.values():
                s.clamp_position_rad = s.position_rad
                s.velocity_rad_s = 0.0
            self._clamp = _Clamp((float(state.foot[0]), float(state.foot[1])), jac)
            return self._clamp.foot_m

    def release(self) -> None:
        """Free the foot."""
        with self._lock:
            self.advance()
            self._clamp = None
            for s in self.joints.values():
                s.velocity_rad_s = 0.0

    def foot_force_n(self) -> tuple[float, float]:
        """Force of the foot on the ground (F_x, F_y) in N: the clamp's, the carriage's, or
        zero for a foot in the air."""
        with self._lock:
            self.advance()
            if self._clamp is None:
                return self.ground.foot_force_n() if self.ground is not None else (0.0, 0.0)
            tau_link = [
                self.calibration[n].to_link(self.joints[n].actual_torque_nm) for n in JOINTS
            ]
            force = foot_force(self._clamp.jacobian, tau_link[0], tau_link[1])
            return float(force[0]), float(force[1])

    def cable_tension_n(self) -> float:
        """What the crane scale's cable carries: max(scale_sign * F_x, 0) with the foot clamped
        (the scale anchors the rail), the cable to the dragged load on the carriage."""
        with self._lock:
            self.advance()
            if self._clamp is None and self.ground is not None:
                return self.ground.tension_n
        fx, _ = self.foot_force_n()
        return max(self.params.scale_sign * fx, 0.0)

    # ---- integration --------------------------------------------------------------------
    def _gain(self, s: JointState) -> float:
        return self.params.torque_constant_error * s.weak_factor

    def _firmware_torque(self, s: JointState, p: float, v: float) -> float:
        if not s.active or s.error:
            return 0.0
        c = s.command
        tau = c.kp * (c.position_rad - p) + c.kd * (c.velocity_rad_s - v) + c.torque_nm
        ceiling = self.params.peak_current_a * s.torque_constant_nm_per_a
        return min(max(tau, -ceiling), ceiling)

    def _step(self, dt: float) -> None:
        clamped = self._clamp is not None
        external = self._ground_torques(dt) if not clamped and self.ground is not None else {}
        for s in self.joints.values():
            if clamped:
                self._clamped_pose(s)
            else:
                self._free_step(s, dt, external.get(s.name, 0.0))
        self._drive()
        for s in self.joints.values():
            self._thermal(s, dt)

    def _drive(self) -> None:
        """The firmware's law at the joints' state: its torque, the current (within the
        supply's limit) and the torque delivered."""
        clamped = self._clamp is not None
        for s in self.joints.values():
            s.firmware_torque_nm = self._firmware_torque(s, s.position_rad, s.velocity_rad_s)
            s.current_a = s.firmware_torque_nm / s.torque_constant_nm_per_a
        self._supply_limit()
        for s in self.joints.values():
            delivered = s.current_a * s.torque_constant_nm_per_a * self._gain(s)
            if clamped:  # static: friction eats torque before it reaches the foot
                delivered = math.copysign(max(abs(delivered) - s.friction_nm, 0.0), delivered)
            s.actual_torque_nm = delivered

    def _ground_torques(self, dt: float) -> dict[str, float]:
        """Step the carriage with the foot's motion; the motor-frame torque its force puts on
        each joint (J^T F, F the carriage's force on the foot)."""
        ground = self.ground
        assert ground is not None
        cal = self.calibration
        a, d = self.joints["A"], self.joints["D"]
        q_a, q_d = cal["A"].link_angle(a.position_rad), cal["D"].link_angle(d.position_rad)
        line = self._foot_near(q_a, q_d)
        if line is None:  # the leg does not assemble: it touches nothing
            return {}
        foot = line.at(q_a, q_d)
        velocity = line.velocity(
            cal["A"].to_link(a.velocity_rad_s), cal["D"].to_link(d.velocity_rad_s)
        )
        ground.step(dt, foot, velocity)
        tau_a, tau_d = line.torques(*ground.force_on_foot())
        return {"A": cal["A"].to_motor(tau_a), "D": cal["D"].to_motor(tau_d)}

    def _foot_near(self, q_a: float, q_d: float) -> _FootLine | None:
        """The foot's first-order model near (q_a, q_d), re-linearised when the joints moved."""
        line = self._foot_line
        if line is not None:
            moved = abs(q_a - line.q_a) + abs(q_d - line.q_d)
            if moved <= FOOT_RELINEARISE_RAD or self._clear_of_ground(line, q_a, q_d, moved):
                return line
        try:
            state = forward_kinematics(self._lengths, np.float64(q_a), np.float64(q_d), "down")
        except UnreachablePose:
            return None
        jac = jacobian(self._lengths, state)
        if not np.all(np.isfinite(jac)):
            return None
        self._foot_line = _FootLine(
            q_a,
            q_d,
            float(state.foot[0]),
            float(state.foot[1]),
            ((float(jac[0, 0]), float(jac[0, 1])), (float(jac[1, 0]), float(jac[1, 1]))),
        )
        return self._foot_line

    def _clear_of_ground(self, line: _FootLine, q_a: float, q_d: float, moved: float) -> bool:
        """The first-order foot ``line`` cannot be wrong about touching the carriage: its error
        after ``moved`` rad is under half the clearance it gives."""
        if self.ground is None:
            return False
        clearance = line.at(q_a, q_d)[1] - self.ground.surface_y_m
        return FOOT_CURVATURE_M * moved * moved < clearance

    def _free_step(self, s: JointState, dt: float, external_nm: float = 0.0) -> None:
        """Semi-implicit Euler of J dv/dt = g tau_MIT(p, v) - b v - friction + external (the
        carriage's push through the leg)."""
        p = self.params
        c, g, inertia = s.command, self._gain(s), p.inertia_kg_m2
        if s.active and not s.error:
            kp, kd = g * c.kp, g * c.kd
            drive = g * (
                c.kp * (c.position_rad - s.position_rad) + c.kd * c.velocity_rad_s + c.torque_nm
            )
        else:
            kp = kd = drive = 0.0
        h = dt / inertia
        denom = 1.0 + h * (kp * dt + kd + p.damping_nm_s_per_rad)
        v_new = (s.velocity_rad_s + h * (drive + external_nm)) / denom
        # The firmware saturates at its peak current: redo explicitly when it would.
        tau_fw = self._firmware_torque(s, s.position_rad + dt * v_new, v_new)
        unsat = (
            c.kp * (c.position_rad - s.position_rad - dt * v_new)
            + c.kd * (c.velocity_rad_s - v_new)
            + c.torque_nm
        )
        if s.active and not s.error and abs(unsat) > abs(tau_fw) + 1e-12:
            v_new = (s.velocity_rad_s + h * (g * tau_fw + external_nm)) / (
                1.0 + h * p.damping_nm_s_per_rad
            )
        # Coulomb friction, implicitly: it can stop the joint but never reverse it.
        impulse = h * s.friction_nm / (1.0 + h * p.damping_nm_s_per_rad)
        if abs(v_new) <= impulse:
            v_new = 0.0
        else:
            v_new -= math.copysign(impulse, v_new)
        s.velocity_rad_s = v_new
        s.position_rad += dt * v_new

    def _clamped_pose(self, s: JointState) -> None:
        """Quasi-static: k (p - p_clamp) = g tau_MIT(p), solved for p (unsaturated first)."""
        k = self.params.joint_stiffness_nm_per_rad
        c, g = s.command, self._gain(s)
        if s.active and not s.error:
            p_new = (
                s.clamp_position_rad
                + g * (c.kp * c.position_rad + c.kd * c.velocity_rad_s + c.torque_nm) / k
            ) / (1.0 + g * c.kp / k)
            tau = self._firmware_torque(s, p_new, 0.0)
            unsat = c.kp * (c.position_rad - p_new) + c.kd * c.velocity_rad_s + c.torque_nm
            if abs(unsat) > abs(tau) + 1e-12:
                p_new = s.clamp_position_rad + g * tau / k
        else:
            p_new = s.clamp_position_rad
        s.position_rad = p_new
        s.velocity_rad_s = 0.0

    def _supply_limit(self) -> None:
        """Scale both currents down when the supply's current would exceed its limit: the
        power balance is each motor's copper loss 3/2 R I² plus its mechanical power, and each
        driver's quiescent draw (at stall no mechanical power: copper loss and quiescent)."""
        p = self.params
        if p.bus_current_limit_a is None:
            return
        quiescent_w = p.driver_quiescent_w * len(self.joints)
        available_w = p.supply_voltage_v * p.bus_current_limit_a - quiescent_w
        demand_w = 0.0
        for s in self.joints.values():
            mech = s.current_a * s.torque_constant_nm_per_a * self._gain(s) * s.velocity_rad_s
            demand_w += max(1.5 * p.phase_resistance_ohm * s.current_a**2 + mech, 0.0)
        if demand_w > available_w:
            scale = math.sqrt(max(available_w, 0.0) / demand_w)
            for s in self.joints.values():
                s.current_a *= scale
                s.firmware_torque_nm = s.current_a * s.torque_constant_nm_per_a

    def _thermal(self, s: JointState, dt: float) -> None:
        p = self.params
        if s.forced_temperature_c is not None:
            s.temperature_c = s.forced_temperature_c
        else:
            target = p.ambient_c + p.thermal_rise_c_per_a2 * s.current_a**2
            alpha = 1.0 - math.exp(-dt / p.thermal_time_constant_s)
            s.temperature_c += (target - s.temperature_c) * alpha
        self._check_trip(s)

    def _check_trip(self, s: JointState) -> None:
        if s.error == 0 and s.temperature_c >= self.params.trip_temperature_c:
            s.error = 1  # over-temperature in both variants' error byte
            s.current_a = s.firmware_torque_nm = s.actual_torque_nm = 0.0


def _only_joints(per_joint: Mapping[str, object]) -> None:
    """The twin has joints A and D only: anything else is a rig it cannot represent."""
    unknown = sorted(set(per_joint) - set(JOINTS))
    if unknown:
        raise RigError(
            f"the simulated bench has motors {' and '.join(JOINTS)} only, not {', '.join(unknown)}"
        )


__all__ = [
    "DEFAULT_CALIBRATION",
    "JOINTS",
    "JointReading",
    "JointState",
    "SimWorld",
    "WorldParams",
]
