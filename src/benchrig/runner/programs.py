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
    commanded stay the planned ones.

    A reported state is older than the command: a cycle (the horizon's first half), more when
    the replies come late. With ``answered_of`` (the command that state answered and how long
    ago it was sent) the position error is the one the motor had then, grown at the rate it had
    then for as long as the state is old: measured against the new command, a state 50 ms old
    in a fast swing looks like a foot left ``kp x speed x 50 ms`` behind, and the gains were
    cut to a fifth for a torque the motor never needed (the biped's swings, when the twins'
    replies came late). At the usual age of one cycle the law held to the horizon's end is the
    same as without it."""

    ceiling_nm: Mapping[str, float]
    state_of: Callable[[str], MotorState | None]
    horizon_s: float = 0.0
    answered_of: Callable[[str], tuple[MitCommand, float] | None] | None = None
    refuse_nm: Mapping[str, float] | None = None
    """The torque above which the motor's driver refuses a command (its MIT law at the last
    reported state, against the rig's limits): a softened command still passes that check."""
    latest_of: Callable[[str], MotorState | None] | None = None
    """The newest reply, which the driver checks a command at (default: ``state_of``'s)."""

    def limit(self, motor: str, cmd: MitCommand) -> MitCommand:
        """``cmd``, its gains scaled down if its MIT law would exceed the ceiling."""
        state = self.state_of(motor)
        if state is None:
            return cmd
        share = _share(self._law(motor, cmd, state), self.ceiling_nm[motor] - abs(cmd.torque_nm))
        if self.refuse_nm is not None:
            latest = (self.latest_of(motor) if self.latest_of is not None else None) or state
            refused = REFUSE_MARGIN * self.refuse_nm[motor] - abs(cmd.torque_nm)
            share = min(share, _share(_mit_law(cmd, latest), refused))
        if share >= 1.0:
            return cmd
        return MitCommand(
            cmd.position_rad, cmd.velocity_rad_s, cmd.kp * share, cmd.kd * share, cmd.torque_nm
        )

    def _law(self, motor: str, cmd: MitCommand, state: MotorState) -> float:
        """The larger of the law of ``cmd`` at the state and where it is heading, held over
        the horizon; with the command the state answered, the state's error taken to now and
        held for the rest of the horizon (at least the half that is the command's own)."""
        answered = self.answered_of(motor) if self.answered_of is not None else None
        if answered is None:
            law_now, hold_s = _mit_law(cmd, state), self.horizon_s
        else:
            then, age_s = answered
            error = then.position_rad - state.position_rad
            error += (then.velocity_rad_s - state.velocity_rad_s) * age_s
            law_now = cmd.kp * error + cmd.kd * (cmd.velocity_rad_s - state.velocity_rad_s)
            hold_s = max(self.horizon_s - age_s, 0.5 * self.horizon_s)
        drift = cmd.kp * state.velocity_rad_s * hold_s
        return max(law_now, law_now - drift, key=abs)


def _mit_law(cmd: MitCommand, state: MotorState) -> float:
    """The MIT law of ``cmd`` at ``state`` (its feed-forward torque left out)."""
    return cmd.kp * (cmd.position_rad - state.position_rad) + cmd.kd * (
        cmd.velocity_rad_s - state.velocity_rad_s
    )


#: Share of the driver's refusal torque a softened command keeps to (its check may see a
#: newer state than the one the command was softened for).
REFUSE_MARGIN = 0.95


def _share(law_nm: float, room_nm: float) -> float:
    """The share of the gains that keeps a law of ``law_nm`` within ``room_nm`` (1: all)."""
    if abs(law_nm) <= room_nm or abs(law_nm) < 1e-12:
        return 1.0
    return max(min(room_nm / abs(law_nm), 1.0), 0.0)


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
