"""The walk's torque ceiling judges a reported state against the command it answered: a state one
cycle old in a fast swing is no foot left behind, a blocked joint is, and a softened command still
passes the driver's check of its MIT law at the newest state."""

from __future__ import annotations

import pytest

from benchrig.devices import MitCommand, MotorState
from benchrig.runner.programs import REFUSE_MARGIN, TorqueCeiling

KP, KD = 160.0, 1.2
CEILING_NM = 2.65  # 85 % of 4 A at 0.78 N·m/A
REFUSE_NM = 3.12  # the driver refuses a law above 4 A
CYCLE_S = 0.004
SWING_RAD_S = 3.75  # motor D's fastest in the biped's rescue swing


def _state(position_rad: float, velocity_rad_s: float) -> MotorState:
    return MotorState("D", 1, position_rad, velocity_rad_s, 0.0, 0.0, 25.0, 0, "none", 0.0, 0.0, 0)


def _ceiling(
    state: MotorState, answered: MitCommand | None, latest: MotorState | None = None
) -> TorqueCeiling:
    return TorqueCeiling(
        {"D": CEILING_NM},
        lambda _: state,
        2 * CYCLE_S,
        answered_of=None if answered is None else (lambda _: (answered, CYCLE_S)),
        refuse_nm={"D": REFUSE_NM},
        latest_of=None if latest is None else (lambda _: latest),
    )


def _command(position_rad: float, velocity_rad_s: float) -> MitCommand:
    return MitCommand(position_rad, velocity_rad_s, KP, KD, 0.0)


def test_a_state_a_cycle_old_in_a_fast_swing_keeps_the_gains() -> None:
    # The joint tracks its path 2 mrad behind; the state answered the command a cycle ago.
    then = _command(0.0, SWING_RAD_S)
    state = _state(-0.002, SWING_RAD_S)
    now = _command(SWING_RAD_S * CYCLE_S, SWING_RAD_S)  # the path moved on by 15 mrad
    assert _ceiling(state, then).limit("D", now).kp == KP
    # Against the new command the same state looks 17 mrad behind (2.7 N·m of law): the gains
    # were cut when the ceiling did not know which command the state answered.
    assert _ceiling(state, None).limit("D", now).kp < KP


def test_a_state_many_cycles_old_is_taken_to_now_not_against_the_moved_path() -> None:
    # The replies came 50 ms late: the path moved on 190 mrad since the state's command.
    then = _command(0.0, SWING_RAD_S)
    state = _state(-0.004, SWING_RAD_S)
    now = _command(SWING_RAD_S * 0.05, SWING_RAD_S)
    ceiling = TorqueCeiling(
        {"D": CEILING_NM}, lambda _: state, 2 * CYCLE_S, answered_of=lambda _: (then, 0.05)
    )
    assert ceiling.limit("D", now).kp == KP
    assert _ceiling(state, None).limit("D", now).kp < 0.1 * KP


def test_a_blocked_joint_is_held_to_the_ceiling() -> None:
    # The foot stalls (no speed) while its path moves on: the error grows a cycle's worth.
    then = _command(0.015, 0.6)
    state = _state(0.0, 0.0)
    now = _command(0.015 + 0.6 * CYCLE_S, 0.6)
    limited = _ceiling(state, then).limit("D", now)
    law = limited.kp * (0.015 + 0.6 * CYCLE_S) + limited.kd * 0.6
    assert limited.kp < KP
    assert law == pytest.approx(CEILING_NM, rel=0.02)


def test_a_softened_command_passes_the_drivers_check_at_the_newest_state() -> None:
    # The streamer's state says the joint is on its path; a newer reply (the one the driver
    # checks commands at) says it is 30 mrad behind: 4.8 N·m of law at full gains.
    then = _command(0.0, 0.0)
    state = _state(0.0, 0.0)
    latest = _state(-0.030, 0.0)
    limited = _ceiling(state, then, latest).limit("D", _command(0.0, 0.0))
    at_latest = limited.kp * 0.030
    assert at_latest == pytest.approx(REFUSE_MARGIN * REFUSE_NM, rel=0.01)
    assert at_latest < REFUSE_NM
