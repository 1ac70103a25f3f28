"""python-can's real ``slcan`` interface, end to end through the adapter twin's pty."""

from __future__ import annotations

import can
import pytest

from benchrig.devices import Ak60Motor, open_bus
from benchrig.sim import SimulatedBench


@pytest.mark.parametrize("protocol", ["mit-v3", "mit-legacy"])
def test_driver_over_slcan(protocol):
    with SimulatedBench(protocol=protocol, instant=True, slcan=True) as bench:
        assert bench.slcan_port is not None
        bus = open_bus("slcan", bench.slcan_port, 1_000_000, sleep_after_open=0)
        try:
            assert isinstance(bus, can.BusABC)
            motor = Ak60Motor(bus, 1, name="A", protocol=protocol, reply_timeout_s=0.5)
            state = motor.enable()
            assert state.motor_id == 1
            loaded = motor.torque(0.5)
            assert loaded is not None
            assert loaded.current_a == pytest.approx(0.5 / 0.78, abs=0.02)
            motor.close()
        finally:
            bus.shutdown()
        # python-can's init: close, bitrate, (no data bitrate), open, and open again.
        assert bench.slcan.commands[:5] == ["C", "S8", "", "O", "O"]
        assert bench.slcan.frames_to_bus >= 3
        assert bench.slcan.frames_to_host >= 2
        last = bench.twins["A"].last_frame()
        assert last.kind == ("command" if protocol == "mit-v3" else "exit")


def test_slcan_line_format():
    from benchrig.sim import SlcanTwin

    std = can.Message(arbitration_id=0x001, is_extended_id=False, data=bytes.fromhex("7fff"))
    ext = can.Message(arbitration_id=0x2901, is_extended_id=True, data=bytes(8))
    assert SlcanTwin.format_frame(std) == b"t00127FFF\r"
    assert SlcanTwin.format_frame(ext) == b"T00002901" + b"8" + b"00" * 8 + b"\r"
    twin = SlcanTwin("slcan-format-test")
    try:
        assert twin.handle("t0012FFFF") == b"\a"  # not open yet
        assert twin.handle("O") == b"\r"
        assert twin.handle("t0012FFFF") == b"z\r"
        assert twin.handle("t0013FF") == b"\a"  # DLC 3 with 1 byte
        assert twin.handle("X") == b"\a"
    finally:
        twin.close()
