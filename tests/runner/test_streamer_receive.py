"""The streamer reads its buses itself while it runs: the receive thread is parked, every frame
is still routed and recorded, and the bus is handed back when the stream ends, however it ends
(a stop, a fault, a stuck program), so that the safe state's replies are read."""

from __future__ import annotations

import threading

import pytest

from benchrig.errors import FaultError
from benchrig.runner.programs import HoldPosition, Setpoint
from benchrig.runner.safe_state import make_motors_safe
from benchrig.runner.streamer import Streamer

RATE_HZ = 500.0


@pytest.fixture
def rig(twin_pair):
    """The twins, two motors on one bus, and every frame the bus's taps saw."""
    bench, pair = twin_pair
    seen: list[tuple[str, int]] = []
    dispatcher = pair["A"].dispatcher
    dispatcher.add_tap(lambda msg, direction: seen.append((direction, msg.arbitration_id)))
    return bench, pair, seen


def _hold(pair) -> HoldPosition:
    here = {m: motor.state.position_rad for m, motor in pair.items()}
    return HoldPosition(here, {"A": 5.0, "D": 5.0}, {"A": 0.1, "D": 0.1})


def test_the_loop_reads_the_bus_while_it_runs_and_hands_it_back(rig):
    bench, pair, seen = rig
    dispatcher = pair["A"].dispatcher
    assert pair["D"].dispatcher is dispatcher and not dispatcher.receive_taken
    replies_before = {m: motor.replies_received for m, motor in pair.items()}
    streamer = Streamer(pair, RATE_HZ)
    streamer.set_program(_hold(pair))
    seen.clear()
    streamer.start()
    try:
        streamer.wait(0.3)
        assert dispatcher.receive_taken  # the receive thread is parked meanwhile
    finally:
        streamer.stop()
    streamer.check()
    assert not dispatcher.receive_taken
    # Every command was answered, and every reply reached its motor and the taps.
    assert dispatcher.wait_quiet()
    for name, motor in pair.items():
        answered = motor.replies_received - replies_before[name]
        assert answered == bench.twins[name].counters.replies - 1  # less the enable's reply
    assert sum(1 for d, _ in seen if d == "rx") == sum(
        motor.replies_received - replies_before[m] for m, motor in pair.items()
    )
    assert sum(1 for d, _ in seen if d == "tx") >= 2 * streamer.cycles
    # The receive thread reads again: a command waits for its reply as before the stream.
    assert pair["A"].command(wait=True) is not None


class _Failing:
    """A program that breaks after a few cycles (a bug in a step)."""

    duration_s = 10.0

    def __init__(self, inner: HoldPosition) -> None:
        self.inner = inner
        self.calls = 0

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        self.calls += 1
        if self.calls > 40:
            raise RuntimeError("a step's program broke")
        return self.inner.setpoint(motor, t_s)


def _stream_until_the_program_breaks(pair) -> None:
    streamer = Streamer(pair, RATE_HZ)
    streamer.set_program(_Failing(_hold(pair)))
    streamer.start()
    try:
        with pytest.raises(FaultError, match="a step's program broke"):
            streamer.wait(2.0)
    finally:
        streamer.stop()


def test_a_fault_hands_the_bus_back_and_the_safe_state_is_verified(rig):
    _, pair, _ = rig
    dispatcher = pair["A"].dispatcher
    _stream_until_the_program_breaks(pair)
    assert not dispatcher.receive_taken
    report = make_motors_safe(pair, ack_timeout_s=0.2)  # needs the replies read again
    assert report.verified, report.summary()


class _Stuck:
    """A program that hangs (until released): the stream cannot stop in time."""

    duration_s = 10.0

    def __init__(self, inner: HoldPosition) -> None:
        self.inner = inner
        self.release = threading.Event()
        self.calls = 0

    def setpoint(self, motor: str, t_s: float) -> Setpoint:
        self.calls += 1
        if self.calls > 20:
            self.release.wait(5.0)
        return self.inner.setpoint(motor, t_s)


def test_a_stream_that_does_not_stop_in_time_still_hands_the_bus_back(rig):
    _, pair, _ = rig
    dispatcher = pair["A"].dispatcher
    program = _Stuck(_hold(pair))
    streamer = Streamer(pair, RATE_HZ)
    streamer.set_program(program)
    streamer.start()
    try:
        while program.calls <= 20:
            streamer.wait(0.01)
        streamer.stop(timeout_s=0.1)  # the thread is stuck in the program
        assert streamer._thread.is_alive() and not dispatcher.receive_taken
        report = make_motors_safe(pair, ack_timeout_s=0.2)
        assert report.verified, report.summary()
    finally:
        program.release.set()
        streamer.stop()
    assert not streamer._thread.is_alive()


def test_every_command_the_loop_sent_is_logged_in_order_the_last_ones_before_a_fault_too(rig):
    """The loop logs its commands in the slack before the next slot: none is lost, each once,
    in the order sent, stamped with its frame's send time, before the safe sequence's."""
    _, pair, _ = rig
    logged: dict[str, list] = {m: [] for m in pair}
    sent: dict[int, list[float]] = {}
    pair["A"].dispatcher.add_tap(
        lambda msg, direction: (
            sent.setdefault(msg.arbitration_id, []).append(msg.timestamp)
            if direction == "tx"
            else None
        )
    )
    for name, motor in pair.items():
        motor.on_command = logged[name].append
    _stream_until_the_program_breaks(pair)
    for name, motor in pair.items():
        kinds = [cmd.kind for cmd in logged[name]]
        loop = kinds.index("disable")  # the safe sequence comes after every loop command
        assert loop == 20 and set(kinds[:loop]) == {"hold"}
        stamps = [cmd.timestamp for cmd in logged[name]]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
        frame_id = motor.codec.encode_command(motor.motor_id, _hold(pair).setpoint(name, 0).command)
        assert stamps[:loop] == sent[frame_id.arbitration_id][:loop]
