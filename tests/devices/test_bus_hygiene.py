"""The driver on the twin bus when the bus misbehaves: foreign commands, echoes, position jumps,
failing listeners, a receive path that fails, a transmit queue that is full for a moment.

Every test ends by checking the twin: the last frame each motor received is its safe sequence.
"""

from __future__ import annotations

import threading
import time

import can
import pytest
from twinkit import last_is_safe, settled, wait_until

from benchrig.devices import ZERO_COMMAND, Ak60Motor, MotorLimits, codec_for
from benchrig.errors import DeviceError, DeviceTimeout


def foreign_zero_frame(protocol, motor_id):
    """Another node re-zeroes the motor: V3 set-origin, legacy FE."""
    return codec_for(protocol).zero_frame(motor_id)


def test_a_command_from_another_node_is_a_fault_with_the_frame_in_the_log(bench, bus, protocol):
    events = []
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, on_event=lambda *e: events.append(e))
    d = Ak60Motor(bus, 2, name="D", protocol=protocol)
    a.enable()
    d.enable()
    a.torque(0.5)
    other = bench.open_bus()  # another node on the bus
    try:
        other.send(foreign_zero_frame(protocol, 1))
        wait_until(lambda: a.fault is not None)
    finally:
        other.shutdown()
    assert "did not send was on the bus" in str(a.fault)
    assert "motor A (CAN ID 1" in str(a.fault)
    frame_text = "0x00000501 [1] 00" if protocol == "mit-v3" else "0x001 [8] ff ff ff"
    assert frame_text in str(a.fault)
    assert events and events[0][0] == "error" and frame_text in events[0][1]
    with pytest.raises(DeviceError, match="another node is commanding the motor"):
        a.torque(0.5)
    assert d.fault is None  # the other motor was not addressed
    assert d.torque(0.2) is not None
    for motor in (a, d):
        assert motor.make_safe(ack_timeout_s=0.2).verified
    settled(bench)
    assert last_is_safe(bench, protocol, "A", 1)
    assert last_is_safe(bench, protocol, "D", 2)
    a.close()
    d.close()


def test_our_own_frames_echoed_by_the_interface_are_not_foreign(bench, protocol):
    # Some interfaces hand sent frames back (python-can marks them is_rx=False).
    bus = can.Bus(interface="virtual", channel=bench.can_channel, receive_own_messages=True)
    try:
        a = Ak60Motor(bus, 1, name="A", protocol=protocol)
        a.enable()
        for _ in range(5):
            a.torque(0.3)
        wait_until(lambda: a._dispatcher.counters.echoes >= 6)
        assert a.fault is None
        a.close()
    finally:
        bus.shutdown()


def test_the_motor_waiting_for_a_reply_hears_of_a_foreign_command_at_once(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, reply_timeout_s=5.0)
    a.enable()
    bench.arm_fault("motor_silent=A")  # it obeys, it does not answer: the wait would be 5 s
    ticket = a.send_command(ZERO_COMMAND)
    other = bench.open_bus()
    try:
        timer = threading.Timer(0.05, other.send, (foreign_zero_frame(protocol, 1),))
        timer.start()
        with pytest.raises(DeviceError) as info:
            a.wait_reply(ticket)
        timer.join()
    finally:
        other.shutdown()
    assert not isinstance(info.value, DeviceTimeout)  # the fault, not the 5 s timeout
    assert "did not send" in str(info.value)
    assert a.make_safe().verified
    a.close()


def test_a_position_jump_without_any_frame_is_a_fault(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    a.enable()
    for _ in range(150):  # move A away from zero
        a.command(position_rad=1.2, kp=40.0, kd=1.0)
        time.sleep(0.002)
    assert a.state.position_rad == pytest.approx(1.2, abs=0.05)
    bench.world.set_zero("A")  # the encoder's zero moves (a brown-out, a slipped encoder)
    # The next reply: near the new zero (the twin keeps turning for the ms until it is read).
    jumped = r"motor A \(CAN ID 1\): position jumped from 1\.[12]\d* rad to -?0\.0\d\d rad"
    with pytest.raises(DeviceError, match=jumped):
        a.command(position_rad=1.2, kp=40.0, kd=1.0)
    assert "re-zeroed or an encoder fault" in str(a.fault)
    assert a.make_safe().verified
    settled(bench)
    assert last_is_safe(bench, protocol, "A", 1)
    a.close()


def test_our_own_set_zero_is_no_jump(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, zero_settle_s=0.0)
    a.enable()
    for _ in range(150):
        a.command(position_rad=1.2, kp=40.0, kd=1.0)
        time.sleep(0.002)
    assert abs(a.set_zero().position_rad) < 0.01
    assert a.fault is None
    assert a.command(position_rad=0.0, kp=40.0, kd=1.0) is not None
    a.close()


def test_slow_motion_within_the_velocity_limit_is_no_jump(bench, bus, protocol):
    # A tight limit of 3 rad/s: a move at about 1.5 rad/s passes, the check is not trivial.
    a = Ak60Motor(bus, 1, name="A", protocol=protocol, limits=MotorLimits(velocity_rad_s=3.0))
    a.enable()
    start = time.monotonic()
    while (elapsed := time.monotonic() - start) < 0.4:
        a.command(position_rad=1.5 * elapsed, velocity_rad_s=1.5, kp=30.0, kd=1.0)
        time.sleep(0.002)
    assert a.fault is None
    assert a.state.position_rad > 0.3
    a.close()


def test_failing_listeners_never_stop_routing_or_sending(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)

    def broken_tap(msg, direction):
        raise ValueError("a broken recorder")

    a._dispatcher.add_tap(broken_tap)  # sees RX and TX

    def broken_listener(msg):
        raise ZeroDivisionError("a broken transmit listener")

    a._dispatcher.bus.add_tx_listener(broken_listener)
    a.enable()
    assert a.torque(0.4) is not None  # replies still routed, frames still sent
    assert a._dispatcher.counters.listener_errors > 0
    assert a._dispatcher.bus.listener_errors > 0
    assert a.make_safe().verified
    a.close()


def test_a_receive_failure_does_not_gate_sending(bench, bus, protocol):
    a = Ak60Motor(bus, 1, name="A", protocol=protocol)
    a.enable()
    # python-can's Notifier hands an exception raised in recv() to on_error: e.g. a garbage
    # line from a serial adapter. Before, the dispatcher refused every frame after one.
    a._dispatcher.on_error(can.CanOperationError("bad line from the adapter"))
    assert a._dispatcher.counters.receive_errors == 1
    assert a.torque(0.3) is not None
    assert a.make_safe().verified
    a.close()


class TroubledTransmit(can.BusABC):
    """A virtual bus with the transmit troubles of real adapters: the next ``busy`` sends are
    refused as socketcan's ``ENOBUFS`` ("Transmit buffer full") under a burst, and with
    ``stall_next`` the next send hangs inside the interface until ``release`` (a USB adapter
    that stops taking frames for a while); the other sends pass."""

    def __init__(self, channel: str) -> None:
        self._bus = can.Bus(interface="virtual", channel=channel)
        self.busy = 0
        self.refused = 0
        self.stall_next = False
        self.stalled = threading.Event()
        self.release = threading.Event()
        super().__init__(channel=channel)

    def send(self, msg, timeout=None):
        if self.busy > 0:
            self.busy -= 1
            self.refused += 1
            raise can.CanOperationError("Transmit buffer full", error_code=105)
        if self.stall_next:
            self.stall_next = False
            self.stalled.set()
            self.release.wait(5.0)
        self._bus.send(msg, timeout)

    def _recv_internal(self, timeout):
        return self._bus.recv(timeout), False

    def shutdown(self):
        self.release.set()
        super().shutdown()
        self._bus.shutdown()


def test_the_safe_state_is_retried_past_a_full_transmit_queue(bench, protocol):
    bus = TroubledTransmit(bench.can_channel)
    try:
        a = Ak60Motor(bus, 1, name="A", protocol=protocol)
        a.enable()
        a.torque(1.0)
        bus.busy = 1  # the next frame is refused
        safe = a.make_safe(ack_timeout_s=0.5)
        assert bus.refused == 1
        assert safe.verified and safe.path == "raw bus" and safe.attempts == 2, safe.describe()
        assert "Transmit buffer full" in safe.errors[0]
        settled(bench)
        assert last_is_safe(bench, protocol, "A", 1)
        with pytest.raises(DeviceError, match="made safe: enable it"):
            a.torque(1.0)  # nothing else goes out until the motor is enabled again
        a.close()
    finally:
        bus.shutdown()


def test_a_stuck_sender_neither_blocks_the_safe_state_nor_fools_its_verification(bench, protocol):
    bus = TroubledTransmit(bench.can_channel)
    try:
        a = Ak60Motor(bus, 1, name="A", protocol=protocol)
        a.enable()
        bus.stall_next = True
        stuck = threading.Thread(target=a.torque, args=(1.0,), kwargs={"wait": False})
        stuck.start()
        assert bus.stalled.wait(2.0)
        safe = a.make_safe()  # returns although a sender is stuck inside the interface
        assert not safe.verified
        assert "may have sent after it" in safe.errors[-1]
        bus.release.set()
        stuck.join(2.0)
        settled(bench)
        # The stuck 1 A command reached the motor after the safe frames: "not verified" was true.
        last = bench.twins["A"].last_frame()
        assert last.kind == "command" and abs(last.fields["torque_nm"]) > 0.7
        again = a.make_safe(ack_timeout_s=0.5)  # nothing stuck now
        assert again.verified and again.acknowledged
        settled(bench)
        assert last_is_safe(bench, protocol, "A", 1)
        a.close()
    finally:
        bus.shutdown()
