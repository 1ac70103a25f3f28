"""A CAN bus between processes: SocketCAN's own frames over AF_UNIX sequenced-packet sockets.

A :class:`CanHub` is the wire of one channel, hosted by one node (the twins' node reads it as its
bus): every frame a member sends reaches every other member and the host, as on a CAN bus (no
echo to the sender). A :class:`UnixCanBus` is a member (a python-can
bus): it carries each frame as Linux's ``struct can_frame`` / ``struct canfd_frame`` bytes, built
and read by python-can's SocketCAN code, and takes each frame's timestamp from the kernel
(``SO_TIMESTAMPNS``: when the hub put it on the member's socket), so a frame's bus time does not
depend on when the reader's thread gets to it. Waiting in ``recv`` releases the GIL. The
channel is an abstract socket name (Linux), so nothing is left on disk.
"""

from __future__ import annotations

import errno
import logging
import select
import selectors
import socket
import struct
import time

import can
from can.interfaces.socketcan import constants
from can.interfaces.socketcan.socketcan import build_can_frame, capture_message

log = logging.getLogger(__name__)

#: The interface name :func:`benchrig.devices.canbus.open_bus` knows this bus by.
UNIX_CAN_INTERFACE = "benchrig-unix"
#: A member's receive and send buffers (bytes): at 1 kHz a few seconds of frames.
SOCKET_BUFFER_BYTES = 1 << 20


def _address(channel: str) -> str:
    """The abstract socket name of ``channel`` (a leading NUL: no file on disk)."""
    return f"\0benchrig-can/{channel}"


def _sized(sock: socket.socket) -> socket.socket:
    """``sock`` with its buffers as large as the system allows up to ``SOCKET_BUFFER_BYTES``."""
    for option in (socket.SO_SNDBUF, socket.SO_RCVBUF):
        sock.setsockopt(socket.SOL_SOCKET, option, SOCKET_BUFFER_BYTES)
    return sock


class UnixCanBus(can.BusABC):
    """One node on a :class:`CanHub`'s channel (python-can bus ``benchrig-unix``)."""

    def __init__(self, channel: str, **kwargs: object) -> None:
        self._sock = _sized(socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET))
        try:
            self._sock.connect(_address(channel))
        except OSError as err:
            self._sock.close()
            raise can.CanInitializationError(
                f"no CAN hub serves channel {channel!r}: {err}"
            ) from err
        self._sock.setsockopt(socket.SOL_SOCKET, constants.SO_TIMESTAMPNS, 1)
        self.channel_info = f"benchrig-unix channel {channel!r}"
        super().__init__(channel=channel, **kwargs)  # type: ignore[arg-type]

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Put ``msg`` on the channel (waiting at most ``timeout`` for room)."""
        frame = build_can_frame(msg)
        if timeout is not None and not select.select([], [self._sock], [], timeout)[1]:
            raise can.CanOperationError(f"the CAN hub took no frame for {timeout} s")
        try:
            self._sock.send(frame)
        except OSError as err:
            raise can.CanOperationError(f"cannot send on {self.channel_info}: {err}") from err

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        try:
            ready = select.select([self._sock], [], [], timeout)[0]
        except (OSError, ValueError) as err:  # closed meanwhile
            raise can.CanOperationError(f"{self.channel_info} is closed: {err}") from err
        if not ready:
            return None, False
        try:
            return capture_message(self._sock), False
        except (struct.error, AssertionError) as err:  # an empty read: the hub is gone
            raise can.CanOperationError(f"the CAN hub of {self.channel_info} is gone") from err

    def fileno(self) -> int:
        """The member's socket (for select)."""
        return self._sock.fileno()

    def shutdown(self) -> None:
        """Leave the channel (safe to call twice)."""
        if self._is_shutdown:
            return
        super().shutdown()
        self._sock.close()


class CanHub(can.BusABC):
    """The wire of one channel, as the bus of the node that hosts it (python-can bus): each
    member's frame goes to every other member and comes out of :meth:`recv`; what this node
    sends goes to every member. The wire works while its node reads it (the twins' node reads
    all the time): one thread, one wake-up per frame.

    A member whose receive buffer is full loses the frame (as a SocketCAN socket that is not
    read overflows); the losses are counted in ``dropped``.
    """

    def __init__(self, channel: str, **kwargs: object) -> None:
        self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        try:
            self._listener.bind(_address(channel))
            self._listener.listen(16)
        except OSError as err:
            self._listener.close()
            raise can.CanInitializationError(
                f"cannot serve CAN channel {channel!r}: {err}"
            ) from err
        self._listener.setblocking(False)
        self._selector = selectors.DefaultSelector()
        self._selector.register(self._listener, selectors.EVENT_READ)
        self._members: tuple[socket.socket, ...] = ()
        self.channel_name = channel
        self.frames = 0
        self.dropped = 0
        self.channel_info = f"benchrig-unix hub {channel!r}"
        super().__init__(channel=channel, **kwargs)  # type: ignore[arg-type]

    @property
    def members(self) -> int:
        """Members connected now."""
        return len(self._members)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            wait_s = None if deadline is None else max(0.0, deadline - time.monotonic())
            for key, _ in self._selector.select(wait_s):
                if key.fileobj is self._listener:
                    self._accept()
                    continue
                msg = self._take(key.fileobj)  # type: ignore[arg-type]
                if msg is not None:
                    return msg, False
            if deadline is not None and time.monotonic() >= deadline:
                return None, False

    def _accept(self) -> None:
        try:
            member, _ = self._listener.accept()
        except BlockingIOError:
            return
        member.setblocking(False)
        _sized(member).setsockopt(socket.SOL_SOCKET, constants.SO_TIMESTAMPNS, 1)
        self._selector.register(member, selectors.EVENT_READ)
        self._members = (*self._members, member)

    def _take(self, member: socket.socket) -> can.Message | None:
        """A member's frame (passed on to the other members), or None if it left."""
        try:
            msg = capture_message(member)
        except can.CanOperationError as err:
            if err.error_code == errno.EAGAIN:
                return None
            msg = None
        except (struct.error, AssertionError):  # an empty read: the member left
            msg = None
        if msg is None:
            self._selector.unregister(member)
            member.close()
            self._members = tuple(m for m in self._members if m is not member)
            return None
        self.frames += 1
        if len(self._members) > 1:
            self._pass(build_can_frame(msg), but=member)
        return msg

    def _pass(self, frame: bytes, but: socket.socket | None = None) -> None:
        for other in self._members:
            if other is but:
                continue
            try:
                other.send(frame)
            except BlockingIOError:
                self.dropped += 1
            except OSError:
                pass  # leaving: its empty read comes next

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Put ``msg`` on the wire: every member receives it."""
        self._pass(build_can_frame(msg))

    def shutdown(self) -> None:
        """Stop the wire: every member's next read says the hub is gone (safe to call twice)."""
        if self._is_shutdown:
            return
        super().shutdown()
        self._selector.close()
        for member in self._members:
            member.close()
        self._members = ()
        self._listener.close()
