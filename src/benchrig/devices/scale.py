"""Crane-scale drivers: an indicator streaming lines on a serial port, or the operator typing.

Both give :class:`ScaleReading` in newtons and can wait for a stable value with a timeout. The
paper's ASANI scale has no data port, hence :class:`ManualScale` with an injected ``ask``.
"""

from __future__ import annotations

import logging
import math
import re
import termios
import time
from collections.abc import Callable
from typing import Protocol

from benchrig.devices.scale_format import (
    NEWTONS_PER_UNIT,
    ScaleReading,
    parse_scale_line,
    to_newtons,
)
from benchrig.errors import DeviceError, DeviceTimeout, RigError

log = logging.getLogger(__name__)


class Scale(Protocol):
    """What the runner needs of a scale."""

    def read(self, timeout_s: float | None = None) -> ScaleReading:
        """The next reading."""
        ...

    def read_stable(self, timeout_s: float = 5.0) -> ScaleReading:
        """The next stable reading, or ``DeviceTimeout``."""
        ...

    def flush(self) -> None:
        """Drop readings queued before now, so the next read is fresh (no-op if none queue)."""
        ...

    def close(self) -> None:
        """Release the device (safe to call twice)."""
        ...


class SerialScale:
    """An indicator that streams ``ST,GS,+0010.6kg`` lines (pyserial ``serial_for_url``, so
    ``/dev/ttyUSB0``, a pty path, ``loop://`` or ``socket://`` all work)."""

    def __init__(
        self,
        url: str,
        *,
        baudrate: int = 9600,
        silence_timeout_s: float = 1.0,
        max_bad_lines: int = 3,
        on_sample: Callable[[ScaleReading], None] | None = None,
    ) -> None:
        import serial

        self.url = url
        self.silence_timeout_s = silence_timeout_s
        self.max_bad_lines = max_bad_lines
        self.on_sample = on_sample
        self._buffer = bytearray()
        try:
            self._port = serial.serial_for_url(url, baudrate=baudrate, timeout=0.05)
        except (serial.SerialException, OSError, ValueError) as err:
            raise RigError(f"cannot open the scale port {url!r}: {err}") from err
        self._closed = False

    def __enter__(self) -> SerialScale:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read_line(self, timeout_s: float) -> bytes:
        import serial

        deadline = time.monotonic() + timeout_s
        while True:
            newline = self._buffer.find(b"\n")
            if newline >= 0:
                line = bytes(self._buffer[: newline + 1])
                del self._buffer[: newline + 1]
                return line
            if time.monotonic() >= deadline:
                raise DeviceTimeout(
                    f"the scale on {self.url} sent no complete line for {timeout_s:g} s "
                    "(cable, power, baud rate, or its output mode is not 'continuous')"
                )
            try:
                chunk = self._port.read(max(1, self._port.in_waiting))
            except (serial.SerialException, OSError, termios.error) as err:
                raise DeviceError(f"the scale on {self.url} disconnected: {err}") from err
            self._buffer.extend(chunk)

    def read(self, timeout_s: float | None = None) -> ScaleReading:
        """The next reading in the stream (lines that do not parse are skipped, a few)."""
        if self._closed:
            raise DeviceError(f"the scale on {self.url} is closed")
        timeout = self.silence_timeout_s if timeout_s is None else timeout_s
        bad: list[bytes] = []
        while True:
            line = self._read_line(timeout)
            try:
                reading = parse_scale_line(line)
            except DeviceError:
                bad.append(line)
                log.warning("scale on %s: skipped %r", self.url, line)
                if len(bad) > self.max_bad_lines:
                    raise DeviceError(
                        f"the scale on {self.url} sends no readable lines: last {line!r} "
                        "(expected like 'ST,GS,+0010.6kg')"
                    ) from None
                continue
            if self.on_sample is not None:
                self.on_sample(reading)
            return reading

    def flush(self) -> None:
        """Drop what is buffered, and the partial line that follows, to read fresh values."""
        import serial

        try:
            self._port.reset_input_buffer()
        except (serial.SerialException, OSError, termios.error) as err:
            raise DeviceError(f"the scale on {self.url} disconnected: {err}") from err
        self._buffer.clear()
        self._read_line(self.silence_timeout_s)  # the line under way when we flushed

    def read_stable(self, timeout_s: float = 5.0, *, fresh: bool = True) -> ScaleReading:
        """The first stable (ST) reading from now; ``DeviceTimeout`` naming the last value."""
        deadline = time.monotonic() + timeout_s
        if fresh:
            self.flush()
        last: ScaleReading | None = None
        while time.monotonic() < deadline:
            last = self.read()
            if last.stable and not last.overload:
                return last
        shown = f"last {last.raw!r}" if last is not None else "nothing read"
        raise DeviceTimeout(
            f"the scale on {self.url} gave no stable reading in {timeout_s:g} s ({shown})"
        )

    def close(self) -> None:
        """Close the port (safe to call twice)."""
        if not self._closed:
            self._closed = True
            self._port.close()


#: What a person may type: a number and optionally a unit (kg, N, lb); nothing else.
_TYPED = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+))\s*([a-zA-Z]*)\s*$")
#: Units a typed reading may carry, as typed (case-insensitive) -> the unit's name.
TYPED_UNITS: dict[str, str] = {"kg": "kg", "n": "N", "lb": "lb", "lbs": "lb"}
#: How the accepted units are named in prompts and messages.
TYPED_UNITS_TEXT = "kg, N or lb"


class ManualScale:
    """The operator reads the display and types it (``"10.6"``, ``"10.6 kg"``, ``"23 lb"``).

    ``ask(prompt) -> str`` is injected (a console prompt, or the simulated operator). Typed
    values count as stable; ``timeout_s`` cannot interrupt a person and is ignored. The runner
    asks through its own prompts and uses :meth:`parse`; :meth:`read` serves callers without.
    """

    def __init__(
        self,
        ask: Callable[[str], str],
        *,
        unit: str = "kg",
        prompt: str = "Type the crane scale reading",
        max_attempts: int = 3,
        on_sample: Callable[[ScaleReading], None] | None = None,
    ) -> None:
        if unit not in NEWTONS_PER_UNIT:
            raise RigError(f"unknown scale unit {unit!r}; units are {', '.join(NEWTONS_PER_UNIT)}")
        self.ask = ask
        self.unit = unit
        self.prompt = prompt
        self.max_attempts = max_attempts
        self.on_sample = on_sample

    def parse(self, text: str) -> ScaleReading:
        """A typed answer as a reading (no unit: the display's ``unit``); ``DeviceError``
        saying why when it is no reading (no number, another unit, a negative tension)."""
        match = _TYPED.match(text)
        if not match:
            raise DeviceError(
                f"{text.strip()!r} is not a scale reading: type a number with an optional "
                f"unit ({TYPED_UNITS_TEXT}), e.g. 10.6 kg"
            )
        value = float(match.group(1))
        typed_unit = match.group(2)
        unit = TYPED_UNITS.get(typed_unit.lower(), "") if typed_unit else self.unit
        if not unit:
            raise DeviceError(
                f"unit {typed_unit!r} is not accepted: type kg, N or lb (or no unit for "
                f"{self.unit})"
            )
        if value < 0:
            raise DeviceError(
                f"{text.strip()!r} is negative: a crane scale reads the cable's tension (>= 0)"
            )
        force = to_newtons(value, unit)
        if not math.isfinite(force):
            raise DeviceError(f"{text!r} is not a finite reading")
        return ScaleReading(
            raw=text,
            value=value,
            unit=unit,
            force_n=force,
            stable=True,
            overload=False,
            mode="gross",
            source="manual",
            timestamp=time.time(),
        )

    def read(self, timeout_s: float | None = None) -> ScaleReading:
        """Ask until a number is typed (``DeviceError`` after ``max_attempts``)."""
        problem = ""
        for _ in range(self.max_attempts):
            answer = self.ask(f"{self.prompt} ({self.unit}){problem}: ")
            try:
                reading = self.parse(answer)
            except DeviceError as err:
                problem = f" [{err}]"
                continue
            if self.on_sample is not None:
                self.on_sample(reading)
            return reading
        raise DeviceError(f"no scale reading after {self.max_attempts} attempts{problem}")

    def read_stable(self, timeout_s: float = 5.0) -> ScaleReading:
        """Same as :meth:`read`: a person types a settled value."""
        return self.read(timeout_s)

    def flush(self) -> None:
        """Nothing queues: every reading is typed when asked for."""

    def close(self) -> None:
        """Nothing to release."""
