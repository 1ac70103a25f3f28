"""The streamer's slots: commands are prepared before the slot, and at the slot only frames go
out; what is prepared is still checked at the send (a program swapped, a fault latched, a motor
made safe since), and the program's time runs on the slot grid."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import can
import pytest

from benchrig.devices import Ak60Motor, MitCommand, PreparedCommand
from benchrig.errors import DeviceError, LimitError
from benchrig.runner.programs import HoldPosition, Setpoint
from benchrig.runner.streamer import MAX_STEP_PERIODS, Streamer

RATE_HZ = 500.0
PERIOD_S = 1.0 / RATE_HZ


@contextlib.contextmanager
def _sent_commands(motor: Ak60Motor) -> Iterator[list[MitCommand]]:
    """The MIT commands to ``motor`` that go on the bus meanwhile (decoded from the frames the
    dispatcher's bus sends)."""
    seen: list[MitCommand] = []
    command_id = motor.codec.encode_command(motor.motor_id, MitCommand()).arbitration_id

    def listener(msg: can.Message) -> None:
        if msg.arbitration_id == command_id and len(msg.data) == 8:
            seen.append(motor.codec.decode_command(bytes(msg.data)))

    motor.dispatcher.bus.add_tx_listener(listener)
    try:
        yield seen
    finally:
        motor.dispatcher.bus.remove_tx_listener(listener)


def _refused_unsent(motor: Ak60Motor, prepared: PreparedCommand, match: str) -> None:
    """``send_prepared`` refuses ``prepared`` (``match``) and no frame goes out."""
    with _sent_commands(motor) as seen, pytest.raises(DeviceError, match=match):
        motor.send_prepared(prepared)
    assert seen == []


def _hold(pair: dict[str, Ak60Motor], offset_rad: float) -> HoldPosition:
    here = {m: motor.state.position_rad + offset_rad for m, motor in pair.items()}
    return HoldPosition(here, dict.fromkeys(pair, 5.0), dict.fromkeys(pair, 0.1))


@dataclass
class _TimesAsked:
    """A program that holds still and notes the program times it is asked for (motor A)."""

    inner: HoldPosition
    asked: list[float] = field(default_factory=list)
    duration_s: float = 0.0

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        if motor == "A":
            self.asked.append(t_s)
        return self.inner.setpoint(motor, t_s)


def test_a_program_set_after_the_commands_were_prepared_is_what_goes_out(twin_pair):
    _, pair = twin_pair
    streamer = Streamer(pair, RATE_HZ)
    old, new = _hold(pair, 0.0), _hold(pair, 0.02)
    streamer.set_program(old)
    streamer._prepare(time.perf_counter())  # the stretch before a slot: old's commands ready
    with _sent_commands(pair["A"]) as seen:
        streamer.set_program(new)  # a step swaps the program before the slot
        streamer._send_prepared()  # the slot
    assert len(seen) == 1
    wanted = new.setpoint("A", 0.0).command.position_rad
    assert seen[0].position_rad == pytest.approx(wanted, abs=1e-3)
    assert abs(seen[0].position_rad - old.setpoint("A", 0.0).command.position_rad) > 0.01


def test_program_time_runs_on_the_slot_grid(twin_pair):
    """Each cycle's commands are of the program at its slot's time: consecutive program times
    differ by whole periods (one, or a few after a stall, never more than the cap), not by
    whenever the thread happened to run."""
    _, pair = twin_pair
    program = _TimesAsked(_hold(pair, 0.0))
    streamer = Streamer(pair, RATE_HZ)
    streamer.set_program(program)
    streamer.start()
    try:
        streamer.wait(0.3)
    finally:
        streamer.stop()
    streamer.check()
    steps = [b - a for a, b in zip(program.asked[1:], program.asked[2:], strict=False)]
    assert len(steps) > 0.2 * RATE_HZ
    for step in steps:
        periods = step / PERIOD_S
        assert 1 <= round(periods) <= MAX_STEP_PERIODS, step
        assert math.isclose(periods, round(periods), abs_tol=1e-6), step


def test_a_prepared_command_was_checked_and_nothing_went_out_for_a_refused_one(twin_pair):
    _, pair = twin_pair
    motor = pair["A"]
    with _sent_commands(motor) as seen:
        with pytest.raises(LimitError):
            motor.prepare_command(MitCommand(position_rad=math.nan, kp=1.0))
        prepared = motor.prepare_command(MitCommand(position_rad=0.1, kp=1.0, kd=0.1))
        assert seen == []  # preparing sends nothing
        motor.send_prepared(prepared)
    assert len(seen) == 1
    assert seen[0].position_rad == pytest.approx(0.1, abs=1e-3)


def test_a_prepared_command_is_refused_by_a_motor_made_safe_since(twin_pair):
    _, pair = twin_pair
    motor = pair["A"]
    prepared = motor.prepare_command(MitCommand(position_rad=0.1, kp=1.0, kd=0.1))
    assert motor.make_safe().verified
    _refused_unsent(motor, prepared, "made safe")


def test_a_fault_latched_after_preparing_stops_the_send(twin_pair):
    bench, pair = twin_pair
    motor = pair["D"]
    prepared = motor.prepare_command(MitCommand(torque_nm=0.1))
    bench.arm_fault("over_temperature=D")
    with pytest.raises(DeviceError, match="over_temperature"):
        motor.wait_reply(motor.send_command(MitCommand(torque_nm=0.1)))
    _refused_unsent(motor, prepared, "over_temperature")


def test_replies_are_routed_before_a_slot_only_while_there_is_time(twin_pair):
    _, pair = twin_pair
    motor = pair["A"]
    streamer = Streamer(pair, RATE_HZ)
    streamer._take_receive()  # the loop reads the bus itself, as while it runs
    try:
        before = motor.replies_received
        motor.send_command(MitCommand(position_rad=motor.state.position_rad, kp=1.0, kd=0.1))
        time.sleep(0.05)  # the twin's reply waits on the bus, unread
        streamer._poll(time.perf_counter())  # no time left before the slot: left for later
        assert motor.replies_received == before
        streamer._poll(time.perf_counter() + 0.01)
        assert motor.replies_received == before + 1
    finally:
        streamer._release_receive()


def test_a_fault_a_reply_latches_before_the_slot_stops_the_slots_send(twin_pair):
    bench, pair = twin_pair
    streamer = Streamer(pair, RATE_HZ)
    streamer.set_program(_hold(pair, 0.0))
    streamer._take_receive()
    try:
        streamer._prepare(time.perf_counter())  # D's command ready before its fault is known
        bench.arm_fault("over_temperature=D")
        pair["D"].send_command(MitCommand(torque_nm=0.1))  # its reply reports the fault
        time.sleep(0.05)
        streamer._poll(time.perf_counter() + 0.01)  # routed in the stretch: the fault latches
        with _sent_commands(pair["D"]) as seen, pytest.raises(DeviceError, match="over_temp"):
            streamer._send_prepared()
    finally:
        streamer._release_receive()
    assert seen == []
