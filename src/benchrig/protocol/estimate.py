"""How long each step takes on the bench (the plan's estimate), operator time not counted.

Each figure follows what the runner does for its step: the stage axes of a geometry change
move together, each at its rig speed (the speed the ESP32 is told), the move seen done at the
next status poll; a pose runs its trajectory, then waits ``POSE_SETTLE_S`` for the joints to
settle before its error is checked; a scale sample first waits for the line under way when it
flushed (half a line on average), then one line per sample at the indicator's rate; a hold, a
wait and a current ramp last what they say; a prompt lasts what the operator takes, which is not
counted (on the simulated rig the twin operator answers at once).
"""

from __future__ import annotations

from collections.abc import Mapping

from benchrig.model.paths import approach_duration_s

#: After a trajectory the joints settle this long before the pose error is checked (s).
POSE_SETTLE_S = 0.25
#: The stage driver polls the ESP32's status this often (s): a move is seen done at a poll.
STAGE_POLL_S = 0.02
#: Nominal rate of the crane scale's indicator (lines per second).
SCALE_RATE_HZ = 10.0
#: Operator time is not counted.
PROMPT_S = 0.0


def set_geometry_s(moves_mm: Mapping[str, float], speeds_mm_s: Mapping[str, float]) -> float:
    """The stage moves of a geometry change (signed mm per axis), all axes at once."""
    if not moves_mm:
        return 0.0
    slowest = max(abs(mm) / speeds_mm_s[axis] for axis, mm in moves_mm.items())
    return slowest + STAGE_POLL_S


def pose_s(distance_m: float, speed_m_s: float) -> float:
    """A pose: the approach of ``distance_m`` at peak foot speed ``speed_m_s``, then settling."""
    return approach_duration_s(distance_m, speed_m_s) + POSE_SETTLE_S


def sample_scale_s(samples: int | None, duration_s: float | None) -> float:
    """A scale sample: ``duration_s`` if given, else ``samples`` lines, after the half line the
    flush waits for on average (a ``wait_stable`` sample also waits out unstable lines, which
    depend on the scale's settling: not counted)."""
    if duration_s is not None:
        return duration_s
    return ((samples or 1) + 0.5) / SCALE_RATE_HZ


def follow_path_s(
    distance_m: float, approach_speed_m_s: float, cycles: int, period_s: float
) -> float:
    """A walk: the approach to its start (settled), then its cycles (settled at the end)."""
    return pose_s(distance_m, approach_speed_m_s) + cycles * period_s + POSE_SETTLE_S
