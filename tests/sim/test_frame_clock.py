"""A motor twin obeys a CAN frame at the moment it reached the motor (its bus time), however late
its thread handles it, and while frames come nothing else runs the world past the last one."""

from __future__ import annotations

import time

import pytest

from benchrig.devices.ak60.codec import MitCommand, codec_for
from benchrig.sim.ak60_twin import Ak60Twin
from benchrig.sim.frame_clock import FRAME_HOLD_S, FrameClock, frame_time
from benchrig.sim.legs_world import LegWorlds
from benchrig.sim.world import SimWorld

TORQUE = MitCommand(torque_nm=0.5)  # no gains: the joint spins up at tau / J
LATE_S = 0.08  # how long the frame waited for the twins' thread


def _frame(motor_id: int, cmd: MitCommand, waited_s: float):
    msg = codec_for("mit-v3").encode_command(motor_id, cmd)
    msg.timestamp = time.time() - waited_s  # python-can's virtual bus stamps frames on send
    return msg


def _speed_after_late_frame(waited_s: float) -> float:
    """A torque frame that waited ``waited_s`` for the twins' thread, then a zero-torque frame
    on time, handled one right after the other: the joint's speed after them."""
    world = SimWorld("baseline")
    twin = Ak60Twin(world, "A", 1)
    time.sleep(waited_s + 0.02)  # the world has not been looked at since it started
    twin.handle(_frame(1, TORQUE, waited_s))
    twin.handle(_frame(1, MitCommand(), 0.0))
    return world.joints["A"].velocity_rad_s


def test_a_late_handled_frame_takes_effect_at_its_bus_time() -> None:
    # The torque acted from the frame's bus time to the next frame's: the joint spun up for the
    # time the frame waited (0.5 N·m on 2e-3 kg m² is 250 rad/s², damped a little), not for
    # the moment between the thread handling the two.
    late = _speed_after_late_frame(LATE_S)
    on_time = _speed_after_late_frame(0.0)
    assert late == pytest.approx(0.5 / 2e-3 * LATE_S, rel=0.25)
    assert on_time < 0.1 * late


def test_while_frames_come_a_look_at_the_world_stops_at_the_last_frame() -> None:
    frames = FrameClock()
    assert frames.target(10.0) == 10.0  # no frame yet: the wall clock
    assert frames.target(10.0, 9.9) == 9.9  # a frame that waited 100 ms
    assert frames.target(10.01) == 9.9  # a reader does not run past it
    assert frames.target(10.02, 9.95) == 9.95
    assert frames.target(10.02, 9.93) == 9.93  # an older frame is its own time ...
    assert frames.target(10.03) == 9.95  # ... and the readers keep to the newest
    assert frames.target(10.02 + FRAME_HOLD_S + 0.01) == pytest.approx(10.03 + FRAME_HOLD_S)


def test_a_frame_without_a_bus_time_is_taken_as_arriving_now() -> None:
    assert frame_time(5.0, 0.0) is None
    assert frame_time(5.0, time.time() + 1.0) is None  # stamped in the future
    assert frame_time(5.0, time.time() - 0.05) == pytest.approx(4.95, abs=0.01)


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_the_legs_are_integrated_in_whole_steps() -> None:
    clock = _Clock()
    legs = LegWorlds({leg: SimWorld("baseline", clock=clock) for leg in ("left", "right")})
    step_s = legs.first.step_s()
    for world in legs.worlds.values():
        world.command("A", TORQUE)
    clock.t += 0.4 * step_s
    legs.advance()
    assert legs.worlds["left"].joints["A"].velocity_rad_s == 0.0  # less than a step: not yet
    clock.t += 2.0 * step_s
    legs.advance()
    speeds = [w.joints["A"].velocity_rad_s for w in legs.worlds.values()]
    assert speeds[0] == speeds[1] > 0.0  # in lockstep
    assert legs._t == pytest.approx(100.0 + 2.0 * step_s)  # two whole steps, the rest later
