"""Foot paths and their joint-space image: approach lines and stance-and-swing walking cycles.

Positions come from IK, joint velocities from J^-1 times the foot velocity, as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

from benchrig.model.jacobian import inverse, jacobian
from benchrig.model.kinematics import DEFAULT_MODE, FloatArray, LegState, inverse_kinematics
from benchrig.model.lengths import LinkLengths

#: Peak speed of a min-jerk profile over its mean speed.
MIN_JERK_PEAK_RATIO = 1.875


@dataclass(frozen=True)
class JointPath:
    """A timed foot path and the joint angles/velocities that follow it (arrays over time)."""

    t_s: FloatArray
    foot_m: FloatArray  # (n, 2)
    foot_velocity_m_s: FloatArray  # (n, 2)
    q_a: FloatArray
    q_d: FloatArray
    q_a_dot: FloatArray
    q_d_dot: FloatArray
    state: LegState

    @property
    def duration_s(self) -> float:
        """Time of the last sample."""
        return float(self.t_s[-1]) if self.t_s.size else 0.0

    @property
    def feasible(self) -> bool:
        """Every sample reachable with finite joint velocities."""
        return bool(
            self.state.reachable.all()
            and np.isfinite(self.q_a_dot).all()
            and np.isfinite(self.q_d_dot).all()
        )


def path_window(path: JointPath, start_s: float, duration_s: float) -> JointPath:
    """The samples of ``path`` from ``start_s`` for ``duration_s``, its time starting at 0 (a leg
    of a gait a share of a cycle ahead of another walks this window of a longer walk)."""
    keep = (path.t_s >= start_s - 1e-9) & (path.t_s <= start_s + duration_s + 1e-9)
    state = LegState(**{f.name: getattr(path.state, f.name)[keep] for f in fields(LegState)})
    return JointPath(
        path.t_s[keep] - path.t_s[keep][0],
        path.foot_m[keep],
        path.foot_velocity_m_s[keep],
        path.q_a[keep],
        path.q_d[keep],
        path.q_a_dot[keep],
        path.q_d_dot[keep],
        state,
    )


#: Share of a ground-matched swing at each end spent at the stance's velocity (the foot then
#: meets the ground moving with it whatever height it touches at). 0: the quintic spans the
#: whole swing, and a foot touching 3 mm above its stance line (at 95 % of a 20 mm swing) is
#: within a few % of the stance's speed; on the biped twin 15 % compressed the swing's return
#: and the legs fell further behind (8-17 mm RMS against 1.5-3.9 mm in rescue mode, same host).
LANDING_SHARE = 0.0


def _matched_swing(
    ts: FloatArray,
    duration_s: float,
    end: FloatArray,
    start: FloatArray,
    ground_velocity: FloatArray,
    foot: FloatArray,
    velocity: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Fill the swing samples (``ts`` >= 0) of ``foot`` and ``velocity``: at ``ground_velocity``
    for the first and last ``LANDING_SHARE`` of the swing, between them the quintic from ``end``
    to ``start`` (less those stretches) leaving and arriving at that velocity with no
    acceleration; returns the swing's time share and its rate (the lift is a half sine in
    time)."""
    tau = np.clip(ts / duration_s, 0.0, 1.0)
    edge = LANDING_SHARE
    p0 = end + ground_velocity * edge * duration_s
    p1 = start - ground_velocity * edge * duration_s
    span_s = (1.0 - 2.0 * edge) * duration_s
    u = np.clip((tau - edge) / (1.0 - 2.0 * edge), 0.0, 1.0)
    h0 = 1 - 10 * u**3 + 15 * u**4 - 6 * u**5
    h1 = u - 6 * u**3 + 8 * u**4 - 3 * u**5
    h4 = -4 * u**3 + 7 * u**4 - 3 * u**5
    d0 = (-30 * u**2 + 60 * u**3 - 30 * u**4) / span_s
    d1 = (1 - 18 * u**2 + 32 * u**3 - 15 * u**4) / span_s
    d4 = (-12 * u**2 + 28 * u**3 - 15 * u**4) / span_s
    col = (slice(None), None)
    v = ground_velocity * span_s
    x = h0[col] * p0 + h1[col] * v + (1 - h0)[col] * p1 + h4[col] * v
    xd = d0[col] * p0 + d1[col] * v - d0[col] * p1 + d4[col] * v
    leaving, landing = tau < edge, tau > 1.0 - edge
    x[leaving] = end + ground_velocity * (tau[leaving, None] * duration_s)
    x[landing] = start - ground_velocity * ((1.0 - tau[landing, None]) * duration_s)
    xd[leaving | landing] = ground_velocity
    sw = ts >= 0.0
    foot[sw], velocity[sw] = x[sw], xd[sw]
    rate = np.full_like(tau, 1.0 / duration_s)
    return tau, rate


def min_jerk(t: ArrayLike, duration_s: float) -> tuple[FloatArray, FloatArray]:
    """Min-jerk progress s(t) in [0, 1] and its rate ds/dt (1/s) over ``duration_s``."""
    tau = np.clip(np.asarray(t, dtype=np.float64) / duration_s, 0.0, 1.0)
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = (30.0 * tau**2 - 60.0 * tau**3 + 30.0 * tau**4) / duration_s
    return s, ds


def approach_duration_s(distance_m: float, peak_speed_m_s: float, minimum_s: float = 0.3) -> float:
    """Duration of a min-jerk move of ``distance_m`` whose peak speed is ``peak_speed_m_s``."""
    return max(minimum_s, MIN_JERK_PEAK_RATIO * distance_m / peak_speed_m_s)


def joint_path(
    lengths: LinkLengths,
    t_s: ArrayLike,
    foot_m: ArrayLike,
    foot_velocity_m_s: ArrayLike,
    mode: str = DEFAULT_MODE,
) -> JointPath:
    """IK positions and J^-1 velocities along a timed foot path (unreachable samples are NaN)."""
    foot = np.asarray(foot_m, dtype=np.float64)
    velocity = np.asarray(foot_velocity_m_s, dtype=np.float64)
    state = inverse_kinematics(lengths, foot[:, 0], foot[:, 1], mode)
    inv = inverse(jacobian(lengths, state))
    with np.errstate(invalid="ignore", over="ignore"):
        q_dot = np.einsum("nij,nj->ni", inv, velocity)
    return JointPath(
        np.asarray(t_s, dtype=np.float64),
        foot,
        velocity,
        state.q_a,
        state.q_d,
        q_dot[:, 0],
        q_dot[:, 1],
        state,
    )


def approach_path(
    lengths: LinkLengths,
    start_m: ArrayLike,
    end_m: ArrayLike,
    peak_speed_m_s: float,
    rate_hz: float,
    mode: str = DEFAULT_MODE,
) -> JointPath:
    """A straight foot line from ``start_m`` to ``end_m`` with a min-jerk time profile."""
    start, end = np.asarray(start_m, dtype=np.float64), np.asarray(end_m, dtype=np.float64)
    delta = end - start
    duration = approach_duration_s(float(np.hypot(*delta)), peak_speed_m_s)
    t = np.arange(0.0, duration + 0.5 / rate_hz, 1.0 / rate_hz)
    s, ds = min_jerk(t, duration)
    foot = start + s[:, None] * delta
    velocity = ds[:, None] * delta
    return joint_path(lengths, t, foot, velocity, mode)


def walk_cycle(
    lengths: LinkLengths,
    stance_start_m: ArrayLike,
    stance_end_m: ArrayLike,
    stance_duration_s: float,
    swing_duration_s: float,
    swing_height_m: float,
    cycles: int,
    rate_hz: float,
    mode: str = DEFAULT_MODE,
    match_ground: bool = False,
) -> JointPath:
    """``cycles`` stance-and-swing cycles: a flat constant-velocity stance from start to end, then
    a swing back over a half-sine arc of ``swing_height_m`` (min-jerk along x), repeated.
    ``match_ground``: the swing leaves and meets the ground at the stance's velocity (a quintic
    along x, the half sine in time), so a foot touching down on a floor another foot is moving
    does not scuff it (ground speed matching: the legs of a gait share one floor)."""
    start = np.asarray(stance_start_m, dtype=np.float64)
    end = np.asarray(stance_end_m, dtype=np.float64)
    period = stance_duration_s + swing_duration_s
    t = np.arange(0.0, cycles * period, 1.0 / rate_hz)
    phase = np.mod(t, period)
    in_stance = phase < stance_duration_s
    foot = np.empty((t.size, 2))
    velocity = np.empty((t.size, 2))
    # Stance: flat, constant velocity (y_dot = 0, x_dot constant), as the paper asks for dragging.
    u = phase / stance_duration_s
    stance_velocity = (end - start) / stance_duration_s
    foot[in_stance] = start + u[in_stance, None] * (end - start)
    velocity[in_stance] = stance_velocity
    # Swing: back from end to start, lifted by a half sine.
    ts = phase - stance_duration_s
    sw = ~in_stance
    if match_ground:
        s, ds = _matched_swing(ts, swing_duration_s, end, start, stance_velocity, foot, velocity)
    else:
        s, ds = min_jerk(ts, swing_duration_s)
        foot[sw] = end + s[sw, None] * (start - end)
        velocity[sw] = ds[sw, None] * (start - end)
    lift = swing_height_m * np.sin(np.pi * s)
    lift_rate = swing_height_m * np.pi * np.cos(np.pi * s) * ds
    foot[sw, 1] += lift[sw]
    velocity[sw, 1] += lift_rate[sw]
    return joint_path(lengths, t, foot, velocity, mode)
