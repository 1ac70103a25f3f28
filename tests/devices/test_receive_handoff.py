"""A bus's receive side handed to a control loop and back: while taken, frames wait on the bus
until the loop polls (nothing lost, nothing read twice); a poll can wait for the first frame;
given back, the receive thread routes again; closing with the side still taken stops it."""

from __future__ import annotations

import threading
import time

import can
from twinkit import wait_until

from benchrig.devices import ZERO_COMMAND, Ak60Motor
from benchrig.devices.canbus import CanDispatcher, LeanVirtualBus


def test_frames_wait_for_the_loop_while_it_holds_the_receive_side(bench, bus, protocol):
    motor = Ak60Motor(bus, 1, name="A", protocol=protocol)
    try:
        motor.enable()
        dispatcher = motor.dispatcher
        assert dispatcher.take_receive(timeout_s=1.0)
        try:
            before = motor.replies_received
            for _ in range(3):
                motor.send_command(ZERO_COMMAND)
            time.sleep(0.05)  # the twin answered long ago; nobody routed the replies
            assert motor.replies_received == before
            routed = dispatcher.poll()
            while motor.replies_received < before + 3:
                routed += dispatcher.poll(wait_s=0.05)
            assert motor.replies_received == before + 3 and routed == 3
            # A poll that waits returns as soon as a frame comes, not at the end of its wait.
            motor.send_command(ZERO_COMMAND)
            started = time.monotonic()
            assert dispatcher.poll(wait_s=1.0) == 1
            assert time.monotonic() - started < 0.5
            assert dispatcher.poll() == 0  # nothing left, nothing read twice
        finally:
            dispatcher.give_back_receive()
        assert not dispatcher.receive_taken
        ticket = motor.send_command(ZERO_COMMAND)
        assert motor.wait_reply(ticket, timeout_s=0.5) is not None  # the thread reads again
    finally:
        motor.close()


def test_closing_a_dispatcher_whose_receive_side_is_taken_stops_its_thread(bench):
    bus = can.Bus(interface="virtual", channel=bench.can_channel)
    try:
        dispatcher = CanDispatcher(bus)
        assert dispatcher.take_receive()
        dispatcher.close()  # the no-leak guard fails the test if the thread stays
        assert dispatcher.closed
        receivers = [t for t in threading.enumerate() if t.name.startswith("benchrig-can-rx")]
        wait_until(lambda: not any(t.is_alive() for t in receivers))
    finally:
        bus.shutdown()


FRAMES = [
    can.Message(arbitration_id=0x001, is_extended_id=False, data=bytes(range(8))),
    can.Message(arbitration_id=0x2901, is_extended_id=True, data=b"\x7f\xff"),
    can.Message(arbitration_id=0x002, is_extended_id=False, is_remote_frame=True, dlc=8),
    can.Message(arbitration_id=0x088, is_error_frame=True, dlc=8, data=bytes(8)),
    can.Message(arbitration_id=0x003, is_extended_id=False, data=b""),
]


def test_the_lean_virtual_bus_delivers_what_pythons_virtual_bus_does(bench):
    """Each receiver on the channel, lean or python-can's own, gets an equal frame of its own
    (stamped at the send, marked received, on the channel), and the sender none."""
    lean = LeanVirtualBus(channel=bench.can_channel)
    plain = can.Bus(interface="virtual", channel=bench.can_channel)
    other = LeanVirtualBus(channel=bench.can_channel)
    try:
        for frame in FRAMES:
            before = time.time()
            lean.send(frame)
            got = [plain.recv(1.0), other.recv(1.0)]
            assert lean.recv(0.0) is None  # not its own frame back
            for copy in got:
                assert copy is not None and copy is not frame
                assert copy.equals(frame, timestamp_delta=None, check_channel=False)
                assert copy.is_rx and copy.channel == bench.can_channel
                assert before <= copy.timestamp <= time.time()
            assert got[0].data is not got[1].data and got[0].data is not frame.data
            if frame.data:
                got[0].data[0] ^= 0xFF  # one receiver's copy is its own
                assert got[1].data == frame.data
        plain.send(FRAMES[0])  # and python-can's bus reaches the lean one
        back = lean.recv(1.0)
        assert back is not None and back.equals(
            FRAMES[0], timestamp_delta=None, check_channel=False
        )
    finally:
        for bus in (lean, plain, other):
            bus.shutdown()
