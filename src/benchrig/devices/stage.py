"""The ESP32 that drives the ground-link stage N and the capstans B and C, over a serial line.

:class:`StageAxis` speaks millimetres and enforces the travel limits before anything is sent;
the wire speaks steps (``steps_per_mm`` from the rig file). Moves are accepted at once and
followed by polling ``STATUS`` (the firmware sends nothing unasked).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from benchrig.devices.esp32_protocol import (
    BANNER,
    DEFAULT_AXES,
    AxisConfig,
    AxisStatusLine,
    Esp32ErrorCode,
    parse_final,
)
from benchrig.errors import DeviceError, DeviceTimeout, LimitError, RigError

__all__ = [
    "DEFAULT_AXES",
    "AxisConfig",
    "AxisStatus",
    "Esp32Link",
    "Esp32Stage",
    "StageAxis",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AxisStatus:
    """Where an axis is, in mm (the ``/stage/<axis>/position`` log fields)."""

    axis: str
    position_mm: float
    target_mm: float
    moving: bool
    homed: bool
    fault: int


class Esp32Link:
    """The serial line to the ESP32: one request at a time, replies collected to the final line."""

    def __init__(self, url: str, *, baudrate: int = 115200, reply_timeout_s: float = 0.5) -> None:
        import serial

        self.url = url
        self.reply_timeout_s = reply_timeout_s
        self._lock = threading.Lock()
        self._buffer = bytearray()
        try:
            self._port = serial.serial_for_url(url, baudrate=baudrate, timeout=0.02)
        except (serial.SerialException, OSError, ValueError) as err:
            raise RigError(f"cannot open the ESP32 port {url!r}: {err}") from err
        self._closed = False

    def _read_line(self, deadline: float, request: str) -> str:
        import serial

        while True:
            newline = self._buffer.find(b"\n")
            if newline >= 0:
                line = bytes(self._buffer[:newline]).decode("ascii", errors="replace")
                del self._buffer[: newline + 1]
                return line.strip("\r")
            if time.monotonic() >= deadline:
                raise DeviceTimeout(
                    f"the ESP32 on {self.url} did not answer {request!r} within "
                    f"{self.reply_timeout_s * 1000:.0f} ms"
                )
            try:
                self._buffer.extend(self._port.read(max(1, self._port.in_waiting)))
            except (serial.SerialException, OSError) as err:
                raise DeviceError(f"the ESP32 on {self.url} disconnected: {err}") from err

    def request(self, line: str) -> tuple[list[str], str]:
        """Send one request; (status lines, text of ``ok``). ``err`` becomes a ``DeviceError``
        (``LimitError`` for out-of-travel) with the firmware's code and text."""
        import serial

        if self._closed:
            raise DeviceError(f"the ESP32 link {self.url} is closed")
        with self._lock:
            try:
                self._port.write(line.encode("ascii") + b"\n")
                self._port.flush()
            except (serial.SerialException, OSError) as err:
                raise DeviceError(f"the ESP32 on {self.url} disconnected: {err}") from err
            deadline = time.monotonic() + self.reply_timeout_s
            status: list[str] = []
            while True:
                reply = self._read_line(deadline, line)
                if reply.startswith("status "):
                    status.append(reply)
                    continue
                if not reply:
                    continue
                ok, code, text = parse_final(reply)
                if ok:
                    return status, text
                name = (
                    Esp32ErrorCode(code).name.lower()
                    if code in Esp32ErrorCode._value2member_map_
                    else "unknown"
                )
                message = f"the ESP32 refused {line!r}: err {code} ({name}) {text}"
                if code == Esp32ErrorCode.OUT_OF_TRAVEL:
                    raise LimitError(message)
                raise DeviceError(message)

    def hello(self) -> str:
        """``HELLO``: the banner; ``DeviceError`` if the firmware is not ours."""
        _, text = self.request("HELLO")
        if not text.startswith(BANNER):
            raise DeviceError(f"the device on {self.url} is not a {BANNER} (said {text!r})")
        return text

    def close(self) -> None:
        """Close the port (safe to call twice)."""
        if not self._closed:
            self._closed = True
            self._port.close()


class StageAxis:
    """One axis (N, B or C) in mm, with its travel limits enforced here."""

    def __init__(
        self,
        link: Esp32Link,
        config: AxisConfig,
        *,
        poll_s: float = 0.02,
        speed_mm_s: float | None = None,
        on_status: Callable[[AxisStatus], None] | None = None,
    ) -> None:
        self.link = link
        self.config = config
        self.name = config.name
        self.poll_s = poll_s
        self.on_status = on_status
        if speed_mm_s is not None:
            self.link.request(f"SPEED {self.name} {round(speed_mm_s * config.steps_per_mm)}")

    def _status(self, line: AxisStatusLine) -> AxisStatus:
        status = AxisStatus(
            axis=line.axis,
            position_mm=self.config.to_mm(line.position_steps),
            target_mm=self.config.to_mm(line.target_steps),
            moving=line.moving,
            homed=line.homed,
            fault=line.fault,
        )
        if self.on_status is not None:
            self.on_status(status)
        return status

    def status(self) -> AxisStatus:
        """``STATUS <axis>`` in mm."""
        lines, _ = self.link.request(f"STATUS {self.name}")
        for raw in lines:
            line = AxisStatusLine.parse(raw)
            if line.axis == self.name:
                return self._status(line)
        raise DeviceError(f"the ESP32 sent no status for axis {self.name}")

    def check_target(self, position_mm: float) -> int:
        """The step target of a position; ``LimitError`` outside the axis travel."""
        c = self.config
        if not c.min_mm <= position_mm <= c.max_mm:
            raise LimitError(
                f"axis {self.name}: target {position_mm:g} mm outside its travel "
                f"[{c.min_mm:g}, {c.max_mm:g}] mm"
            )
        return c.to_steps(position_mm)

    def move_to(
        self, position_mm: float, *, wait: bool = True, timeout_s: float = 120.0
    ) -> AxisStatus:
        """Move to ``position_mm`` (checked against the travel first); wait until it stops."""
        steps = self.check_target(position_mm)
        self.link.request(f"MOVE {self.name} {steps}")
        return self.wait_idle(timeout_s) if wait else self.status()

    def home(self, *, wait: bool = True, timeout_s: float = 120.0) -> AxisStatus:
        """``HOME``: run to the home switch; step 0 is then ``home_mm``."""
        self.link.request(f"HOME {self.name}")
        return self.wait_idle(timeout_s) if wait else self.status()

    def stop(self) -> None:
        """``STOP <axis>``."""
        self.link.request(f"STOP {self.name}")

    def wait_idle(self, timeout_s: float = 120.0) -> AxisStatus:
        """Poll until the axis stops; ``DeviceTimeout`` past the deadline (the axis is then
        told to stop), ``DeviceError`` if it reports a fault."""
        deadline = time.monotonic() + timeout_s
        while True:
            status = self.status()
            if status.fault:
                raise DeviceError(
                    f"axis {self.name} reports fault {status.fault} at {status.position_mm:.2f} mm"
                )
            if not status.moving:
                return status
            if time.monotonic() >= deadline:
                self.stop()
                raise DeviceTimeout(
                    f"axis {self.name} still moving after {timeout_s:g} s "
                    f"(at {status.position_mm:.2f} mm, target {status.target_mm:.2f} mm): stopped"
                )
            time.sleep(self.poll_s)


class Esp32Stage:
    """The ESP32 board: one serial link and its axes by name."""

    def __init__(
        self,
        url: str,
        axes: Iterable[AxisConfig] | None = None,
        *,
        baudrate: int = 115200,
        reply_timeout_s: float = 0.5,
        poll_s: float = 0.02,
        speeds_mm_s: Mapping[str, float] | None = None,
        on_status: Callable[[AxisStatus], None] | None = None,
    ) -> None:
        self.link = Esp32Link(url, baudrate=baudrate, reply_timeout_s=reply_timeout_s)
        speeds = speeds_mm_s or {}
        try:
            self.banner = self.link.hello()
            configs = list(axes) if axes is not None else list(DEFAULT_AXES.values())
            self.axes = {
                c.name: StageAxis(
                    self.link, c, poll_s=poll_s, speed_mm_s=speeds.get(c.name), on_status=on_status
                )
                for c in configs
            }
        except BaseException:
            self.link.close()
            raise

    def __enter__(self) -> Esp32Stage:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def axis(self, name: str) -> StageAxis:
        """The axis called ``name``; ``RigError`` listing the axes otherwise."""
        try:
            return self.axes[name]
        except KeyError:
            raise RigError(f"no stage axis {name!r}; axes are {', '.join(self.axes)}") from None

    def stop_all(self) -> None:
        """``STOP`` every axis."""
        self.link.request("STOP")

    def close(self) -> None:
        """Close the link (safe to call twice)."""
        self.link.close()
