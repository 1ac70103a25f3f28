"""A USB-CAN adapter twin speaking slcan (Lawicel) on a pty, bridged to a ``virtual`` bus.

python-can's ``slcan`` interface opens with ``C``, ``S8``, an empty line, ``O`` and ``O`` again:
each is acknowledged with CR (errors with BEL). ``t``/``T`` (data) and ``r``/``R`` (remote) lines
go onto the virtual bus; frames from it come back as ``tIIIL<hex>`` / ``TIIIIIIIIL<hex>``, and
remote frames as ``rIIIL`` / ``RIIIIIIIIL`` (a DLC, no data), once the channel is open. A line
that does not parse is answered with BEL and never stops the adapter.
"""

from __future__ import annotations

import threading

import can

from benchrig.devices.canbus import open_bus
from benchrig.sim.pty_port import PtyPort

_OK, _ERROR = b"\r", b"\a"
_HEX = frozenset("0123456789abcdefABCDEF")


def _is_hex(text: str) -> bool:
    return all(c in _HEX for c in text)


class SlcanTwin:
    """One adapter: a pty for python-can's slcan bus, a bus on ``channel`` (``virtual``, or the
    simulated rig's wire between processes)."""

    def __init__(self, channel: str, interface: str = "virtual") -> None:
        self.port = PtyPort()
        self.path = self.port.path
        self.bus = (
            can.Bus(interface="virtual", channel=channel)
            if interface == "virtual"
            else open_bus(interface, channel)
        )
        self.open = False
        self.bitrate_code: str | None = None
        self.commands: list[str] = []
        self.frames_to_bus = 0
        self.frames_to_host = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sim-slcan", daemon=True)
        self._started = False

    def start(self) -> None:
        """Start bridging."""
        if not self._started:
            self._started = True
            self._thread.start()

    def handle(self, line: str) -> bytes:
        """Answer one slcan command line (without its CR)."""
        self.commands.append(line)
        if line == "":
            return _OK
        head = line[0]
        if head == "C":
            self.open = False
            return _OK
        if head in "OL":
            self.open = True
            return _OK
        if head == "S" and len(line) == 2 and line[1] in "012345678":
            self.bitrate_code = line
            return _OK
        if head == "Y":
            return _OK
        if head == "V":
            return b"V1013\r"
        if head == "N":
            return b"NSIM0\r"
        if head in "tTrR" and self.open:
            try:
                msg = self._parse_frame(line)
            except ValueError:
                return _ERROR
            self.bus.send(msg)
            self.frames_to_bus += 1
            return b"z\r" if head in "tr" else b"Z\r"
        return _ERROR

    @staticmethod
    def _parse_frame(line: str) -> can.Message:
        """``t``/``T``: id, DLC digit, 2 x DLC hex digits; ``r``/``R``: id and DLC only."""
        extended = line[0] in "TR"
        remote = line[0] in "rR"
        width = 8 if extended else 3
        head, dlc_text = line[1 : 1 + width], line[1 + width : 2 + width]
        payload = line[2 + width :]
        if len(head) != width or not dlc_text.isdigit() or not _is_hex(head):
            raise ValueError(line)
        arbitration_id, dlc = int(head, 16), int(dlc_text)
        limit = 0x1FFFFFFF if extended else 0x7FF
        if dlc > 8 or arbitration_id > limit:
            raise ValueError(line)
        if remote:
            if payload:
                raise ValueError(line)
            return can.Message(
                arbitration_id=arbitration_id,
                is_extended_id=extended,
                is_remote_frame=True,
                dlc=dlc,
            )
        if len(payload) != 2 * dlc or not _is_hex(payload):
            raise ValueError(line)
        return can.Message(
            arbitration_id=arbitration_id,
            is_extended_id=extended,
            dlc=dlc,
            data=bytes.fromhex(payload),
        )

    @staticmethod
    def format_frame(msg: can.Message) -> bytes:
        """The slcan line of a received frame: ``T``/``t`` with the data, ``R``/``r`` (DLC
        only) for a remote frame. The DLC digit and the bytes are the frame's own, so a frame
        whose DLC disagrees with its data reaches python-can as that same frame."""
        if msg.is_remote_frame:
            kind = "R" if msg.is_extended_id else "r"
            data = ""
        else:
            kind = "T" if msg.is_extended_id else "t"
            data = bytes(msg.data).hex().upper()
        ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
        return f"{kind}{ident}{min(max(msg.dlc, 0), 8):d}{data}".encode("ascii") + b"\r"

    def _run(self) -> None:
        buffer = bytearray()
        while not self._stop.is_set():
            data = self.port.read(0.002)
            if data:
                buffer.extend(data)
                while (cr := buffer.find(b"\r")) >= 0:
                    line = bytes(buffer[:cr]).decode("ascii", errors="replace")
                    del buffer[: cr + 1]
                    self.port.write(self.handle(line))
            while (msg := self.bus.recv(0)) is not None:
                # Classic slcan has no line for error or FD frames: the adapter drops them.
                if self.open and not msg.is_error_frame and not msg.is_fd:
                    self.port.write(self.format_frame(msg))
                    self.frames_to_host += 1

    def close(self) -> None:
        """Stop, shut the virtual bus, close the pty (safe to call twice)."""
        self._stop.set()
        if self._started:
            self._thread.join(timeout=2.0)
        self.bus.shutdown()
        self.port.close()
