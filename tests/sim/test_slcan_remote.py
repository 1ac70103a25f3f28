"""Remote and short frames through python-can's real ``slcan`` interface and the adapter twin:
RTR frames travel as ``r``/``R`` lines (a DLC, no data), in both directions, and the driver
on the far side classifies them as remote, never as data."""

from __future__ import annotations

import time

import can
import pytest

from benchrig.devices import Ak60Motor, open_bus
from benchrig.sim import SimulatedBench, SlcanTwin


def wait_until(condition, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.005)


def test_remote_frames_are_r_lines():
    ext = can.Message(arbitration_id=0x2968, is_extended_id=True, is_remote_frame=True, dlc=8)
    std = can.Message(arbitration_id=0x000, is_extended_id=False, is_remote_frame=True, dlc=8)
    assert SlcanTwin.format_frame(ext) == b"R000029688\r"
    assert SlcanTwin.format_frame(std) == b"r0008\r"
    # The DLC of a data frame is its own, even when the payload is shorter (as python-can can
    # hand over): python-can's slcan reader reads the same inconsistent frame back.
    short = can.Message(
        arbitration_id=0x2968, is_extended_id=True, dlc=8, data=b"\x01\x02\x03", check=False
    )
    assert SlcanTwin.format_frame(short) == b"T000029688010203\r"
    twin = SlcanTwin("slcan-remote-lines")
    listener = can.Bus(interface="virtual", channel="slcan-remote-lines")
    try:
        assert twin.handle("O") == b"\r"
        assert twin.handle("R000029688") == b"Z\r"
        assert twin.handle("r0008") == b"z\r"
        assert twin.handle("r00080011") == b"\a"  # a remote frame carries no data
        assert twin.handle("R0000296") == b"\a"  # cut short
        assert twin.handle("T00002968") == b"\a"  # no DLC
        assert twin.handle("t0019") == b"\a"  # DLC 9
        assert twin.handle("tXYZ0") == b"\a"  # not hex
        sent = []
        while (msg := listener.recv(0.1)) is not None:
            sent.append(msg)
        assert [(m.arbitration_id, m.is_remote_frame, m.dlc, bytes(m.data)) for m in sent] == [
            (0x2968, True, 8, b""),
            (0x000, True, 8, b""),
        ]
    finally:
        listener.shutdown()
        twin.close()


@pytest.mark.parametrize("protocol", ["mit-v3", "mit-legacy"])
def test_remote_and_short_frames_cross_the_adapter_and_are_ignored(protocol):
    v3 = protocol == "mit-v3"
    with SimulatedBench(protocol=protocol, instant=True, slcan=True) as bench:
        assert bench.slcan_port is not None
        bus = open_bus("slcan", bench.slcan_port, 1_000_000, sleep_after_open=0)
        other = bench.open_bus()  # another node on the twins' side of the adapter
        try:
            motor = Ak60Motor(bus, 1, name="A", protocol=protocol, reply_timeout_s=0.5)
            motor.enable()
            reply_id = 0x2901 if v3 else 0x000
            other.send(
                can.Message(arbitration_id=reply_id, is_extended_id=v3, is_remote_frame=True, dlc=8)
            )
            other.send(
                can.Message(
                    arbitration_id=reply_id,
                    is_extended_id=v3,
                    dlc=8,
                    data=b"\x01\x02\x03",
                    check=False,
                )
            )
            counters = motor._dispatcher.counters
            wait_until(lambda: sum(counters.ignored.values()) >= 2)
            assert counters.ignored == {"remote": 1, "wrong_length": 1}
            assert counters.listener_errors == counters.receive_errors == 0
            # The host's own remote frame reaches the twins as a remote frame, not as data.
            command_id = 0x801 if v3 else 0x001
            bus.send(
                can.Message(
                    arbitration_id=command_id, is_extended_id=v3, is_remote_frame=True, dlc=8
                )
            )
            twin = bench.twins["A"]
            wait_until(lambda: twin.counters.rejected.get("remote") == 1)
            assert motor.torque(0.5) is not None
            assert motor.make_safe(ack_timeout_s=0.5).verified
            motor.close()
        finally:
            other.shutdown()
            bus.shutdown()
        last = bench.twins["A"].last_frame()
        assert last.kind == ("command" if v3 else "exit")
        assert bench.node.handler_errors == 0
