"""The inter-process CAN wire: SocketCAN's own frame layout on the socket, every member's frame
to every other member and the host (never back to its sender), the kernel's time of sending as
the frame's timestamp however late it is read, and a wire that is gone said so."""

from __future__ import annotations

import itertools
import os
import socket
import struct
import time
from collections.abc import Iterator

import can
import pytest

from benchrig.devices.canbus import open_bus
from benchrig.devices.unix_can import UNIX_CAN_INTERFACE, CanHub, UnixCanBus

_CHANNELS = itertools.count()


@pytest.fixture
def hub() -> Iterator[CanHub]:
    wire = CanHub(f"test-unix-can-{os.getpid()}-{next(_CHANNELS)}")
    yield wire
    wire.shutdown()


def _members(hub: CanHub, count: int) -> list[can.BusABC]:
    members = [open_bus(UNIX_CAN_INTERFACE, hub.channel_name) for _ in range(count)]
    deadline = time.monotonic() + 2.0
    while hub.members < count and time.monotonic() < deadline:
        hub.recv(0.01)  # the host accepts members while it reads
    assert hub.members == count
    return members


def test_a_members_frame_reaches_the_host_and_the_others_not_its_sender(hub: CanHub):
    a, b = _members(hub, 2)
    try:
        sent = can.Message(arbitration_id=0x101, data=b"\x01\x02\x03", is_extended_id=False)
        a.send(sent)
        got = hub.recv(1.0)
        assert (
            got is not None and got.arbitration_id == 0x101 and bytes(got.data) == b"\x01\x02\x03"
        )
        assert not got.is_extended_id
        other = b.recv(1.0)
        assert other is not None and bytes(other.data) == b"\x01\x02\x03"
        assert a.recv(0.05) is None  # no echo to the sender
        hub.send(can.Message(arbitration_id=0x2001, data=bytes(8), is_extended_id=True))
        for member in (a, b):
            reply = member.recv(1.0)
            assert reply is not None and reply.arbitration_id == 0x2001 and reply.is_extended_id
    finally:
        for member in (a, b):
            member.shutdown()


def test_the_socket_carries_linux_can_frame_bytes(hub: CanHub):
    """A raw member reads exactly ``struct can_frame`` (16 bytes) and ``canfd_frame`` (72)."""
    raw = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    raw.connect(f"\0benchrig-can/{hub.channel_name}")
    try:
        while hub.members < 1:
            hub.recv(0.01)
        hub.send(can.Message(arbitration_id=0x141, data=b"\xaa\xbb", is_extended_id=True))
        frame = raw.recv(100)
        can_id, length, _pad, _res, _len8 = struct.unpack_from("=IBBBB", frame)
        assert len(frame) == 16 and can_id == 0x141 | 0x8000_0000 and length == 2
        assert frame[8:10] == b"\xaa\xbb"
        hub.send(can.Message(arbitration_id=0x7, data=bytes(range(12)), is_fd=True))
        assert len(raw.recv(100)) == 72
        hub.send(can.Message(arbitration_id=0x88, is_error_frame=True, dlc=8, data=bytes(8)))
        assert struct.unpack_from("=I", raw.recv(100))[0] & 0x2000_0000  # CAN_ERR_FLAG
    finally:
        raw.close()


def test_a_frame_read_late_keeps_the_time_it_was_sent(hub: CanHub):
    (member,) = _members(hub, 1)
    try:
        sent_at = time.time()
        hub.send(can.Message(arbitration_id=0x1, data=b"\x00"))
        time.sleep(0.2)  # the reader is late
        got = member.recv(1.0)
        assert got is not None and abs(got.timestamp - sent_at) < 0.05
    finally:
        member.shutdown()


def test_a_member_that_leaves_and_a_wire_that_goes_are_told(hub: CanHub):
    a, b = _members(hub, 2)
    a.shutdown()
    hub.send(can.Message(arbitration_id=0x3, data=b"\x03"))  # a is gone: b still hears
    assert b.recv(1.0) is not None
    hub.recv(0.05)  # the host notices a leaving
    assert hub.members == 1
    hub.shutdown()
    with pytest.raises(can.CanOperationError, match="gone"):
        b.recv(1.0)
    b.shutdown()
    with pytest.raises(Exception, match="no CAN hub"):
        UnixCanBus("nobody-serves-this-channel")
