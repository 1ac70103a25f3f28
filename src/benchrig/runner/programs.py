"""Setpoint programs: what each motor is commanded at time t of a step (motor frame, MIT fields).

A program keeps commanding its final value after its duration, so a ``hold`` is simply the
previous program continuing. Link angles become motor angles, and currents torques, through the
plan's ``benchrig.model.MotorModel`` of each motor (its calibration and torque constant).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from benchrig.devices import MitCommand, MotorState
from benchrig.model import Calibration, MotorModel
from benchrig.model.legs import split_name
from benchrig.model.paths import JointPath


@dataclass(frozen=True)
class Setpoint:
    """One motor command and, for current programs, the current it stands for."""

    command: MitCommand
    kind: str = "mit"
    current_a: float | None = None


class Program(Protocol):
    """Commands for each motor as a function of the time since the program started."""

    @property
    def duration_s(self) -> float:
        """How long the program runs before it keeps its final value (s)."""
        ...

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        """The command for ``motor`` at ``t_s`` (s since start; past the end: the final one)."""
        ...


@dataclass(frozen=True)
class Limp:
    """Zero torque, no stiffness: the V3 'off' frame content (the joint goes limp)."""

    duration_s: float = 0.0

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        """All-zero MIT fields."""
        return Setpoint(MitCommand(), kind="limp")


@dataclass(frozen=True)
class TorqueCeiling:
    """Keeps the MIT law of a tracking command within a torque per motor (motor frame, N·m), by
    softening that command's gains (kp and kd together): a leg that cannot follow (too weak,
    blocked, or a late command after a host stall) pushes at the ceiling and falls behind,
    which the log shows, instead of the command being refused. The law is taken at the
    motor's last reported state and where that state is heading over ``horizon_s`` (the motor
    keeps a command until the next one), the larger of the two. The position and velocity
    commanded stay the planned ones."""

    ceiling_nm: Mapping[str, float]
    state_of: Callable[[str], MotorState | None]
    horizon_s: float = 0.0

    def limit(self, motor: str, cmd: MitCommand) -> MitCommand:
        """``cmd``, its gains scaled down if its MIT law would exceed the ceiling."""
        state = self.state_of(motor)
        if state is None:
            return cmd
        error = cmd.position_rad - state.position_rad
        drift = cmd.kp * state.velocity_rad_s * self.horizon_s
        damping = cmd.kd * (cmd.velocity_rad_s - state.velocity_rad_s)
        law_now = cmd.kp * error + damping
        law = max(law_now, law_now - drift, key=abs)
        room = self.ceiling_nm[motor] - abs(cmd.torque_nm)
        if abs(law) <= room or abs(law) < 1e-12:
            return cmd
        share = max(min(room / abs(law), 1.0), 0.0)
        return MitCommand(
            cmd.position_rad, cmd.velocity_rad_s, cmd.kp * share, cmd.kd * share, cmd.torque_nm
        )


@dataclass(frozen=True)
class HoldPosition:
    """Hold motor positions with a spring and a damper (within ``ceiling``, if given)."""

    positions_rad: dict[str, float]
    kp: dict[str, float]
    kd: dict[str, float]
    duration_s: float = 0.0
    ceiling: TorqueCeiling | None = None

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        """Position command at the held angle."""
        cmd = MitCommand(self.positions_rad[motor], 0.0, self.kp[motor], self.kd[motor], 0.0)
        if self.ceiling is not None:
            cmd = self.ceiling.limit(motor, cmd)
        return Setpoint(cmd, kind="hold")


class TrackPath:
    """Follow a timed joint path (IK positions, J^-1 velocities) with position+velocity MIT;
    ``kind`` names the commands in the log (a walk's are ``walk``), ``ceiling`` saturates them."""

    def __init__(
        self,
        path: JointPath,
        calibration: dict[str, Calibration],
        kp: dict[str, float],
        kd: dict[str, float],
        kind: str = "track",
        ceiling: TorqueCeiling | None = None,
    ) -> None:
        self.duration_s = path.duration_s
        self._t = path.t_s
        self._calibration = calibration
        self._kp, self._kd = kp, kd
        self._q = {"A": path.q_a, "D": path.q_d}
        self._qd = {"A": path.q_a_dot, "D": path.q_d_dot}
        self.kind = kind
        self.ceiling = ceiling

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        """Interpolated position and velocity at ``t_s``; past the end, hold the last point."""
        cal = self._calibration[motor]
        if t_s >= self.duration_s:
            q, qd = float(self._q[motor][-1]), 0.0
        else:
            q = float(np.interp(t_s, self._t, self._q[motor]))
            qd = float(np.interp(t_s, self._t, self._qd[motor]))
        cmd = MitCommand(
            cal.motor_position(q), cal.to_motor(qd), self._kp[motor], self._kd[motor], 0.0
        )
        if self.ceiling is not None:
            cmd = self.ceiling.limit(motor, cmd)
        return Setpoint(cmd, kind=self.kind)


@dataclass(frozen=True)
class CurrentRamp:
    """A linear current ramp per motor (motor frame, signed), torque = Kt x current, with the
    damper only (kp = 0): the clamped leg is loaded through current, as on the paper's bench."""

    from_current_a: dict[str, float]
    to_current_a: dict[str, float]
    duration_s: float
    motors: Mapping[str, MotorModel]
    kd: dict[str, float]

    def current_a(self, motor: str, t_s: float) -> float:
        """The ramp's current for ``motor`` at ``t_s``."""
        share = 1.0 if self.duration_s <= 0 else min(max(t_s / self.duration_s, 0.0), 1.0)
        start, end = self.from_current_a[motor], self.to_current_a[motor]
        return start + share * (end - start)

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        """Torque feed-forward for the ramp's current."""
        current = self.current_a(motor, t_s)
        torque = self.motors[motor].motor_torque_nm(current)
        return Setpoint(MitCommand(0.0, 0.0, 0.0, self.kd[motor], torque), "current", current)


class LegPrograms:
    """Each leg's own program (speaking of joints A and D) behind the rig's motor names
    (``left.A``): the legs of a gait or a morph move together, each on its own path."""

    def __init__(self, programs: Mapping[str, Program]) -> None:
        self.programs = dict(programs)
        self.duration_s = max(p.duration_s for p in self.programs.values())
        kinds = {getattr(p, "kind", None) for p in self.programs.values()}
        self.kind = kinds.pop() if len(kinds) == 1 else None

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        """The setpoint of ``motor``'s joint in its leg's program."""
        leg, joint = split_name(motor)
        return self.programs[leg].setpoint(joint, t_s)
