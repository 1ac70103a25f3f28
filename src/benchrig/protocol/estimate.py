"""How long each step takes on the bench (the plan's estimate), operator time not counted.

Each figure follows what the runner does for its step: the stage axes of a geometry change
move together, each at its rig speed (the speed the ESP32 is told), the move seen done at the
next status poll; a pose runs the approach the runner will choose from where the joints are
(a straight foot line slowed to the rig's joint speed limit when the leg is on it, else a
joint-space move), then waits ``POSE_SETTLE_S`` for the joints to settle before its error is
checked; a scale sample first waits for the line under way when it
flushed (half a line on average), then one line per sample at the indicator's rate, and for a
``wait_stable`` sample the unstable lines the indicator's settling and noise give
(``scale_wait``); a hold, a
wait and a current ramp last what they say; a prompt lasts what the operator takes, which is not
counted (on the simulated rig the twin operator answers at once).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from benchrig.errors import UnreachablePose
from benchrig.model import LinkLengths, forward_kinematics, wrap_angle
from benchrig.model.paths import MIN_JERK_PEAK_RATIO, JointPath, approach_duration_s, approach_path
from benchrig.plan.steps import Point
from benchrig.protocol.scale_wait import SCALE_RATE_HZ

#: After a trajectory the joints settle this long before the pose error is checked (s).
POSE_SETTLE_S = 0.25
#: The stage driver polls the ESP32's status this often (s): a move is seen done at a poll.
STAGE_POLL_S = 0.02
#: Operator time is not counted.
PROMPT_S = 0.0
#: Sample rate of the joint paths the runner streams (Hz).
PATH_RATE_HZ = 200.0
#: Peak joint speed of a joint-space move (rad/s), and its shortest duration (s).
JOINT_MOVE_PEAK_RAD_S = 1.5
JOINT_MOVE_MIN_S = 0.5
#: Joint samples closer than this to the present angles are the leg already on the line (rad).
SAME_MODE_RAD = 0.05
#: Tries at slowing a foot line down to the joint speed limit.
_SLOWDOWN_TRIES = 3


def set_geometry_s(moves_mm: Mapping[str, float], speeds_mm_s: Mapping[str, float]) -> float:
    """The stage moves of a geometry change (signed mm per axis), all axes at once."""
    if not moves_mm:
        return 0.0
    slowest = max(abs(mm) / speeds_mm_s[axis] for axis, mm in moves_mm.items())
    return slowest + STAGE_POLL_S


def pose_s(distance_m: float, speed_m_s: float) -> float:
    """A pose: the approach of ``distance_m`` at peak foot speed ``speed_m_s``, then settling."""
    return approach_duration_s(distance_m, speed_m_s) + POSE_SETTLE_S


def joint_move_s(span_rad: float) -> float:
    """A min-jerk joint-space move whose largest joint turn is ``span_rad``."""
    return max(JOINT_MOVE_MIN_S, MIN_JERK_PEAK_RATIO * span_rad / JOINT_MOVE_PEAK_RAD_S)


def speed_limited_line(
    lengths: LinkLengths,
    start_m: Point,
    target_m: Point,
    mode: str,
    speed_m_s: float,
    joint_speed_max_rad_s: float,
    rate_hz: float = PATH_RATE_HZ,
) -> JointPath | None:
    """The straight foot line, slowed until no joint turns faster than the rig allows (near a
    singularity a modest foot speed is a fast joint); None if infeasible or still too fast
    after three tries. The runner moves along it; the estimate times it."""
    for _ in range(_SLOWDOWN_TRIES):
        line = approach_path(lengths, start_m, target_m, speed_m_s, rate_hz, mode)
        if not line.feasible:
            return None
        fastest = float(max(np.abs(line.q_a_dot).max(), np.abs(line.q_d_dot).max()))
        if fastest <= joint_speed_max_rad_s:
            return line
        speed_m_s *= 0.95 * joint_speed_max_rad_s / fastest
    return None


def approach_s(
    lengths: LinkLengths,
    q_now_rad: Mapping[str, float],
    target_m: Point,
    goal_rad: Mapping[str, float],
    mode: str,
    speed_m_s: float,
    joint_speed_max_rad_s: float,
) -> float:
    """A pose's approach from link angles ``q_now_rad`` (A, D), settling included: the foot line
    when the leg is on it (same working mode, no jump), else a joint-space move to the link
    angles ``goal_rad`` on the turns the motors will take."""
    line: JointPath | None = None
    try:
        here = forward_kinematics(lengths, q_now_rad["A"], q_now_rad["D"], "down").foot
    except UnreachablePose:
        here = None
    if here is not None:
        start = (float(here[0]), float(here[1]))
        line = speed_limited_line(lengths, start, target_m, mode, speed_m_s, joint_speed_max_rad_s)
    if line is not None and _on_line(line, q_now_rad):
        return line.duration_s + POSE_SETTLE_S
    span = max(abs(goal_rad[m] - q_now_rad[m]) for m in ("A", "D"))
    return joint_move_s(span) + POSE_SETTLE_S


def _on_line(line: JointPath, q_now_rad: Mapping[str, float]) -> bool:
    """The leg is where the line starts, and the line turns no joint by a jump."""
    starts = ((line.q_a, q_now_rad["A"]), (line.q_d, q_now_rad["D"]))
    same = all(abs(float(wrap_angle(q[0] - now))) < SAME_MODE_RAD for q, now in starts)
    smooth = all(bool(np.all(np.abs(np.diff(np.unwrap(q))) < 0.1)) for q, _ in starts)
    return same and smooth


def sample_scale_s(
    samples: int | None,
    duration_s: float | None,
    lines: float | None = None,
    rate_hz: float = SCALE_RATE_HZ,
) -> float:
    """A scale sample: ``duration_s`` if given, else the lines read (``lines``, the stable
    wait's prediction; one a sample without it) after the half line the flush waits for on
    average."""
    if duration_s is not None:
        return duration_s
    return (((samples or 1) if lines is None else lines) + 0.5) / rate_hz


def follow_path_s(
    distance_m: float, approach_speed_m_s: float, cycles: int, period_s: float
) -> float:
    """A walk: the approach to its start (settled), then its cycles (settled at the end)."""
    return pose_s(distance_m, approach_speed_m_s) + cycles * period_s + POSE_SETTLE_S
