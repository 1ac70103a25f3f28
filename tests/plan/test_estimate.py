"""The plan's estimate of a pose follows the approach the runner will take from where the joints
are: a foot line (slowed to the joint speed limit) when the leg is on it, else a joint move."""

from __future__ import annotations

import math

import pytest

from benchrig.model import LinkLengths, forward_kinematics, inverse_kinematics
from benchrig.protocol import estimate

LENGTHS = LinkLengths(A=0.1, B=0.2, C=0.2, D=0.1, E=0.05, N=0.1)
TARGET = (0.05, -0.25)


def _angles(foot: tuple[float, float], mode: str) -> dict[str, float]:
    leg = inverse_kinematics(LENGTHS, foot[0], foot[1], mode)
    return {"A": float(leg.q_a), "D": float(leg.q_d)}


def test_on_the_line_the_estimate_is_the_foot_line_and_its_settling():
    start = (0.0, -0.2)
    q_now = _angles(start, "-+")
    here = forward_kinematics(LENGTHS, q_now["A"], q_now["D"], "down").foot
    assert math.dist(here, start) < 1e-9  # the mode's down assembly is where the leg is
    line = estimate.speed_limited_line(LENGTHS, start, TARGET, "-+", 0.3, 50.0)
    assert line is not None
    found = estimate.approach_s(LENGTHS, q_now, TARGET, _angles(TARGET, "-+"), "-+", 0.3, 50.0)
    assert found == pytest.approx(line.duration_s + estimate.POSE_SETTLE_S)
    distance = math.dist(start, TARGET)
    assert found == pytest.approx(estimate.pose_s(distance, 0.3), abs=0.01)


def test_a_joint_speed_limit_slows_the_line_down():
    start = (0.0, -0.2)
    q_now, goal = _angles(start, "-+"), _angles(TARGET, "-+")
    free = estimate.approach_s(LENGTHS, q_now, TARGET, goal, "-+", 0.3, 50.0)
    limited = estimate.approach_s(LENGTHS, q_now, TARGET, goal, "-+", 0.3, 1.0)
    assert limited > free + 0.1


def test_from_another_working_mode_the_estimate_is_a_joint_move():
    q_now = _angles(TARGET, "--")  # the foot is there, but in the other elbow configuration
    goal = _angles(TARGET, "-+")
    span = max(abs(goal[m] - q_now[m]) for m in "AD")
    assert span > 0.5
    found = estimate.approach_s(LENGTHS, q_now, TARGET, goal, "-+", 0.3, 50.0)
    assert found == pytest.approx(estimate.joint_move_s(span) + estimate.POSE_SETTLE_S)
    assert estimate.joint_move_s(span) == pytest.approx(1.875 * span / 1.5)
    assert estimate.joint_move_s(0.01) == estimate.JOINT_MOVE_MIN_S
