"""What one walk left in the log, as arrays: the foot where the motors say it was, where the plan
had it, its velocity, the predicted foot force, each motor's power, the stances, the scale's
samples and the rail's slips.

Everything comes from the log alone: the commands of kind ``walk`` are the planned path as it was
streamed (their positions and velocities are the plan's, whatever gains the torque ceiling
softened), the reported motor states give the foot by forward kinematics through the plan's
calibration, its velocity as J q_dot from the reported velocities, and the force as
F = J^-T tau from the reported currents. A stance is a run of commands whose foot velocity is the
planned stance velocity on the stance line.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from benchrig.model import LinkLengths, MotorModel, foot_force, forward_kinematics, jacobian
from benchrig.model.kinematics import AssemblyBranch
from benchrig.model.legs import joint_map
from benchrig.plan import MOTORS, FollowPathStep
from benchrig.record import schemas
from benchrig.record.columns import Columns
from benchrig.report.gather import Tables
from benchrig.report.source import RunSource

FloatArray = NDArray[np.float64]
#: A command is on the stance when its foot velocity is the stance's within this share of the
#: stance speed (and this many m/s) and its foot is this close to the stance line (m).
STANCE_SPEED_SHARE = 0.02
STANCE_SPEED_FLOOR_M_S = 1e-4
STANCE_LINE_M = 2e-4
#: The core of a stance leaves out this share at each end (the touchdown and lift-off).
STANCE_EDGE_SHARE = 0.1
#: Runs of stance commands this close (ns) are one stance (a command of D paired with the wrong
#: cycle's A after a thread switch); a stance is at least this share of the planned one.
STANCE_GAP_NS = 25_000_000
STANCE_MIN_SHARE = 0.5
#: The rail's slip onsets are its warnings (``benchrig.sim.ground_log``).
GROUND_SOURCE = "sim.ground"
WALK_KIND = "walk"


def leg_models(motors: Mapping[str, MotorModel], leg: str) -> dict[str, MotorModel]:
    """The models of ``leg``'s motors, by joint (``A``, ``D``)."""
    return {joint: motors[name] for joint, name in joint_map(leg).items()}


@dataclass(frozen=True)
class Stance:
    """One stance of a walk (ns): its span and its core."""

    start_ns: int
    end_ns: int

    @property
    def core_ns(self) -> tuple[int, int]:
        """The stance without its first and last ``STANCE_EDGE_SHARE``."""
        edge = round((self.end_ns - self.start_ns) * STANCE_EDGE_SHARE)
        return self.start_ns + edge, self.end_ns - edge


@dataclass(frozen=True)
class WalkSeries:
    """One ``follow_path`` step as the log tells it (states at the rate the motors replied)."""

    step_index: int
    t0_ns: int  # the first walk command
    time_ns: NDArray[np.int64]
    foot_m: FloatArray  # (n, 2): forward kinematics of the reported angles
    planned_m: FloatArray  # (n, 2): of the commanded angles in effect
    foot_velocity_m_s: FloatArray  # (n, 2): J q_dot of the reported velocities
    force_n: FloatArray  # (n, 2): F = J^-T tau of the reported currents
    power_w: dict[str, FloatArray]  # tau q_dot per motor, link frame
    stances: tuple[Stance, ...]
    stance_velocity_m_s: tuple[float, float]
    stance_y_m: float
    on_ground: bool  # the foot walked on the carriage (with a load, or the carriage alone)
    scale_time_ns: NDArray[np.int64]
    scale_n: FloatArray
    slip_time_ns: NDArray[np.int64] | None  # None: the log has no slip sensor
    rail: Columns | None = field(default=None, repr=False)  # /sim/ground in the walk

    def in_stances(self, times_ns: np.ndarray, core: bool = True) -> NDArray[np.bool_]:
        """Which of ``times_ns`` fall in a stance (its core, by default)."""
        inside = np.zeros(len(times_ns), dtype=bool)
        for stance in self.stances:
            lo, hi = stance.core_ns if core else (stance.start_ns, stance.end_ns)
            inside |= (times_ns >= lo) & (times_ns <= hi)
        return inside


def _latest(times: np.ndarray, at: np.ndarray) -> NDArray[np.intp]:
    """Index of the latest of ``times`` at or before each of ``at`` (the first if none)."""
    return np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(times) - 1)


def _nearest(times: np.ndarray, at: np.ndarray) -> NDArray[np.intp]:
    """Index of the nearest of ``times`` to each of ``at``: the streamer sends (and the motors
    answer) A then D within a cycle, so D's nearest is of the same cycle, its latest before
    A's the cycle before."""
    after = np.clip(np.searchsorted(times, at, side="left"), 0, len(times) - 1)
    before = np.clip(after - 1, 0, len(times) - 1)
    closer = np.abs(times[before] - at) < np.abs(times[after] - at)
    return np.where(closer, before, after)


@dataclass(frozen=True)
class _Joints:
    """Paired link angles and velocities of A and D at A's times."""

    time_ns: NDArray[np.int64]
    q: dict[str, FloatArray]
    w: dict[str, FloatArray]
    extra: dict[str, FloatArray]  # currents (states) or nothing (commands)


def _pair(
    frames: Mapping[str, Columns], motors: Mapping[str, MotorModel], current: bool
) -> _Joints | None:
    """Each row of A with the row of D nearest in time (the same control cycle), link frame."""
    a, d = frames["A"], frames["D"]
    if a.empty or d.empty:
        return None
    times = a.log_time_ns
    j = _nearest(d.log_time_ns, times)
    q, w, extra = {}, {}, {}
    for motor, frame, rows in (("A", a, slice(None)), ("D", d, j)):
        model = motors[motor]
        q[motor] = model.link_angle(frame.floats("position_rad")[rows])
        w[motor] = model.calibration.to_link(frame.floats("velocity_rad_s")[rows])
        if current:
            extra[motor] = model.link_torque_nm(frame.floats("current_a")[rows])
    return _Joints(times, q, w, extra)


def _kinematics(
    lengths: LinkLengths, joints: _Joints, branch: AssemblyBranch
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Foot position, foot velocity (J q_dot) and the Jacobians at the joints."""
    state = forward_kinematics(lengths, joints.q["A"], joints.q["D"], branch)
    jac = jacobian(lengths, state)
    w = np.stack((joints.w["A"], joints.w["D"]), axis=-1)
    with np.errstate(invalid="ignore"):
        velocity = np.einsum("nij,nj->ni", jac, w)
    return np.asarray(state.foot, dtype=np.float64), velocity, jac


def _stances(
    time_ns: np.ndarray, foot: FloatArray, velocity: FloatArray, step: FollowPathStep
) -> tuple[tuple[Stance, ...], tuple[float, float]]:
    """The runs of commands on the stance line at the stance velocity."""
    p = step.params
    v = (
        (p.stance_end_m[0] - p.stance_start_m[0]) / p.stance_duration_s,
        (p.stance_end_m[1] - p.stance_start_m[1]) / p.stance_duration_s,
    )
    speed = float(np.hypot(*v))
    with np.errstate(invalid="ignore"):
        off = np.hypot(velocity[:, 0] - v[0], velocity[:, 1] - v[1])
        on = (off <= STANCE_SPEED_SHARE * speed + STANCE_SPEED_FLOOR_M_S) & (
            np.abs(foot[:, 1] - p.stance_start_m[1]) <= STANCE_LINE_M
        )
    edges = np.diff(np.concatenate(([0], on.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    runs: list[list[int]] = []
    for a, b in zip(time_ns[starts].tolist(), time_ns[ends].tolist(), strict=True):
        if runs and a - runs[-1][1] <= STANCE_GAP_NS:
            runs[-1][1] = b
        else:
            runs.append([a, b])
    shortest = STANCE_MIN_SHARE * p.stance_duration_s * 1e9
    return tuple(Stance(a, b) for a, b in runs if b - a >= shortest), v


def _slips(
    source: RunSource, start_ns: int, end_ns: int, leg: str = ""
) -> NDArray[np.int64] | None:
    """Times of the rail's slip onsets in [start, end] (under ``leg``'s foot); None when the
    log has no rail topic."""
    if source.table(_ground_topic(leg)) is None:
        return None
    events = source.table(schemas.RUN_EVENT)
    if events is None or events.empty:
        return np.empty(0, dtype=np.int64)
    rows = events.between(start_ns, end_ns)
    slip = rows.equals("source", GROUND_SOURCE + (f".{leg}" if leg else ""))
    slip &= rows.equals("level", "warning")
    return np.asarray(rows.log_time_ns[slip], dtype=np.int64)


def _scale(tables: Tables, start_ns: int, end_ns: int) -> tuple[NDArray[np.int64], FloatArray]:
    if tables.scale is None or tables.scale.empty:
        return np.empty(0, dtype=np.int64), np.empty(0)
    rows = tables.scale.between(start_ns, end_ns)
    force = rows.floats("force_n")
    keep = np.isfinite(force)
    return rows.log_time_ns[keep], force[keep]


def _walk_commands(tables: Tables, start_ns: int, end_ns: int) -> dict[str, Columns] | None:
    frames = {}
    for motor in MOTORS:
        frame = tables.commands.get(motor)
        if frame is None or frame.empty or "kind" not in frame:
            return None
        rows = frame.between(start_ns, end_ns)
        frames[motor] = rows.rows(rows.equals("kind", WALK_KIND))
    return frames


def _ground_topic(leg: str) -> str:
    """The twin's rail under ``leg``'s foot (``/sim/ground`` on a one-leg bench)."""
    return f"/sim/{leg}/ground" if leg else schemas.SIM_GROUND


def walk_series(
    source: RunSource,
    tables: Tables,
    lengths: LinkLengths,
    step: FollowPathStep,
    window_ns: tuple[int, int],
    leg: str = "",
) -> WalkSeries | None:
    """The evidence of one walk of ``leg`` inside ``window_ns`` (its step's events; ``tables``
    of that leg's motors), or None when the log holds no walk command or no motor state."""
    commands = _walk_commands(tables, *window_ns)
    if commands is None:
        return None
    models = leg_models(source.motors, leg)
    planned = _pair(commands, models, current=False)
    if planned is None:
        return None
    t0, t1 = int(planned.time_ns[0]), int(planned.time_ns[-1])
    states = {m: tables.motors[m].between(t0, t1) for m in MOTORS}
    reported = _pair(states, models, current=True)
    if reported is None:
        return None
    branch = step.params.start_pose.branch
    planned_foot, planned_v, _ = _kinematics(lengths, planned, branch)
    foot, velocity, jac = _kinematics(lengths, reported, branch)
    stances, v_stance = _stances(planned.time_ns, planned_foot, planned_v, step)
    force = foot_force(jac, reported.extra["A"], reported.extra["D"])
    power = {m: reported.extra[m] * reported.w[m] for m in MOTORS}
    scale_t, scale_n = _scale(tables, t0, t1)
    rail = source.table(_ground_topic(leg))
    return WalkSeries(
        step_index=step.index,
        t0_ns=t0,
        time_ns=reported.time_ns,
        foot_m=foot,
        planned_m=planned_foot[_latest(planned.time_ns, reported.time_ns)],
        foot_velocity_m_s=velocity,
        force_n=np.asarray(force, dtype=np.float64),
        power_w=power,
        stances=stances,
        stance_velocity_m_s=v_stance,
        stance_y_m=step.params.stance_start_m[1],
        on_ground=step.params.load is not None,
        scale_time_ns=scale_t,
        scale_n=scale_n,
        slip_time_ns=_slips(source, t0, t1, leg),
        rail=None if rail is None else rail.between(t0, t1),
    )
