"""A USB-CAN adapter twin speaking slcan (Lawicel) on a pty, bridged to a ``virtual`` bus.

python-can's ``slcan`` interface opens with ``C``, ``S8``, an empty line, ``O`` and ``O`` again:
each is acknowledged with CR (errors with BEL). ``t``/``T`` lines go onto the virtual bus;
frames from it come back as ``tIIIL<hex>`` / ``TIIIIIIIIL<hex>`` once the channel is open.
"""

from __future__ import annotations

import threading

import can

from benchrig.sim.pty_port import PtyPort

_OK, _ERROR = b"\r", b"\a"


class SlcanTwin:
    """One adapter: a pty for python-can's slcan bus, a virtual bus on ``channel``."""

    def __init__(self, channel: str) -> None:
        self.port = PtyPort()
        self.path = self.port.path
        self.bus = can.Bus(interface="virtual", channel=channel)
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
        if head in "tT" and self.open:
            try:
                msg = self._parse_frame(line)
            except ValueError:
                return _ERROR
            self.bus.send(msg)
            self.frames_to_bus += 1
            return b"z\r" if head == "t" else b"Z\r"
        return _ERROR

    @staticmethod
    def _parse_frame(line: str) -> can.Message:
        extended = line[0] == "T"
        width = 8 if extended else 3
        arbitration_id = int(line[1 : 1 + width], 16)
        dlc = int(line[1 + width])
        payload = line[2 + width : 2 + width + 2 * dlc]
        if dlc > 8 or len(payload) != 2 * dlc:
            raise ValueError(line)
        return can.Message(
            arbitration_id=arbitration_id,
            is_extended_id=extended,
            dlc=dlc,
            data=bytes.fromhex(payload),
        )

    @staticmethod
    def format_frame(msg: can.Message) -> bytes:
        """The slcan line of a received frame."""
        if msg.is_extended_id:
            head = f"T{msg.arbitration_id:08X}{msg.dlc:d}"
        else:
            head = f"t{msg.arbitration_id:03X}{msg.dlc:d}"
        return (head + bytes(msg.data).hex().upper()).encode("ascii") + b"\r"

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
                if self.open and not msg.is_error_frame:
                    self.port.write(self.format_frame(msg))
                    self.frames_to_host += 1

    def close(self) -> None:
        """Stop, shut the virtual bus, close the pty (safe to call twice)."""
        self._stop.set()
        if self._started:
            self._thread.join(timeout=2.0)
        self.bus.shutdown()
        self.port.close()
