"""An ESP32 stage/capstan firmware twin on a pty, speaking ``docs/esp32-line-protocol.md``.

Axes move at a set speed in steps/s (or at once with ``instant``) and drive the world's link
lengths: N (0-200 mm) is L_N, the capstans B and C (64-273 mm) are L_B and L_C. A move the world
refuses (the foot is clamped) stops the axis with fault 6 (blocked).
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

from benchrig.devices.esp32_protocol import (
    BANNER,
    DEFAULT_AXES,
    PROTOCOL_VERSION,
    AxisConfig,
    AxisStatusLine,
    Esp32ErrorCode,
    format_err,
    format_ok,
)
from benchrig.errors import BenchrigError
from benchrig.sim.legs_world import LegWorlds
from benchrig.sim.pty_port import PtyPort
from benchrig.sim.world import SimWorld

log = logging.getLogger(__name__)


@dataclass
class _Axis:
    config: AxisConfig
    position_steps: float
    target_steps: int
    speed_steps_s: float
    homed: bool
    fault: int = 0

    @property
    def moving(self) -> bool:
        return round(self.position_steps) != self.target_steps and not self.fault

    def line(self) -> AxisStatusLine:
        return AxisStatusLine(
            axis=self.config.name,
            position_steps=round(self.position_steps),
            target_steps=self.target_steps,
            moving=self.moving,
            homed=self.homed,
            fault=self.fault,
        )


class Esp32Twin:
    """The stage firmware: one request line at a time, status by polling, moves in the loop."""

    def __init__(
        self,
        world: SimWorld | LegWorlds,
        axes: dict[str, AxisConfig] | None = None,
        *,
        speed_mm_s: float = 20.0,
        instant: bool = False,
        homed: bool = True,
    ) -> None:
        self.world = world
        self.instant = instant
        self.port = PtyPort()
        self.path = self.port.path
        self.requests: list[str] = []
        self._lock = threading.Lock()
        lengths_mm = world.axis_lengths_mm()
        self.axes: dict[str, _Axis] = {}
        for name, config in (axes or DEFAULT_AXES).items():
            start = min(max(lengths_mm.get(name, config.origin_mm), config.min_mm), config.max_mm)
            steps = config.to_steps(start)
            self.axes[name] = _Axis(
                config, float(steps), steps, speed_mm_s * config.steps_per_mm, homed
            )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="sim-esp32", daemon=True)
        self._started = False

    def start(self) -> None:
        """Start the firmware loop."""
        if not self._started:
            self._started = True
            self._thread.start()

    def position_mm(self, axis: str) -> float:
        """Where an axis is now."""
        with self._lock:
            a = self.axes[axis]
            return a.config.to_mm(round(a.position_steps))

    # ---- requests -----------------------------------------------------------------------
    def handle(self, line: str) -> list[str]:
        """Answer one request line (status lines, then the final ``ok``/``err``)."""
        self.requests.append(line)
        parts = line.split()
        if not parts:
            return []
        command, args = parts[0].upper(), parts[1:]
        with self._lock:
            try:
                return self._dispatch(command, args)
            except (ValueError, IndexError):
                return [format_err(Esp32ErrorCode.BAD_ARGUMENT, f"bad arguments for {command}")]

    def _axis(self, name: str) -> _Axis | None:
        return self.axes.get(name) or self.axes.get(name.upper())

    def _dispatch(self, command: str, args: list[str]) -> list[str]:
        if command == "HELLO":
            return [format_ok(f"{BANNER} {PROTOCOL_VERSION} {','.join(self.axes)}")]
        if command == "STATUS":
            return self._status(args)
        if command == "STOP":
            return self._stop_axes(args)
        if command not in ("MOVE", "HOME", "SPEED"):
            return [format_err(Esp32ErrorCode.UNKNOWN_COMMAND, f"unknown command {command}")]
        if not args:
            return [format_err(Esp32ErrorCode.BAD_ARGUMENT, f"{command} needs an axis")]
        axis = self._axis(args[0])
        if axis is None:
            return [format_err(Esp32ErrorCode.UNKNOWN_AXIS, f"no axis {args[0]}")]
        if command == "SPEED":
            return self._speed(axis, int(args[1]))
        if self.world.clamped:
            return [format_err(Esp32ErrorCode.BLOCKED, "blocked: the foot is clamped")]
        if command == "HOME":
            axis.target_steps, axis.homed, axis.fault = 0, True, 0
            return [format_ok()]
        return self._move_to(axis, int(args[1]))

    def _status(self, args: list[str]) -> list[str]:
        names = [args[0] if args[0] in self.axes else args[0].upper()] if args else list(self.axes)
        if any(n not in self.axes for n in names):
            return [format_err(Esp32ErrorCode.UNKNOWN_AXIS, f"no axis {args[0]}")]
        return [*(self.axes[n].line().format() for n in names), format_ok()]

    def _stop_axes(self, args: list[str]) -> list[str]:
        if args and self._axis(args[0]) is None:
            return [format_err(Esp32ErrorCode.UNKNOWN_AXIS, f"no axis {args[0]}")]
        for a in [self._axis(args[0])] if args else list(self.axes.values()):
            assert a is not None
            a.target_steps = round(a.position_steps)
            a.position_steps = float(a.target_steps)
        return [format_ok()]

    def _speed(self, axis: _Axis, speed: int) -> list[str]:
        if speed <= 0:
            return [format_err(Esp32ErrorCode.BAD_ARGUMENT, "speed must be > 0 steps/s")]
        axis.speed_steps_s = float(speed)
        return [format_ok()]

    def _move_to(self, axis: _Axis, target: int) -> list[str]:
        if not axis.homed:
            return [format_err(Esp32ErrorCode.NOT_HOMED, f"axis {axis.config.name} not homed")]
        c = axis.config
        low, high = c.to_steps(c.min_mm), c.to_steps(c.max_mm)
        if not low <= target <= high:
            return [
                format_err(Esp32ErrorCode.OUT_OF_TRAVEL, f"target {target} outside {low}..{high}")
            ]
        axis.target_steps, axis.fault = target, 0
        return [format_ok()]

    # ---- motion -------------------------------------------------------------------------
    def _move(self, dt_s: float) -> None:
        with self._lock:
            for name, a in self.axes.items():
                if not a.moving:
                    continue
                if self.instant:
                    new = float(a.target_steps)
                else:
                    step = a.speed_steps_s * dt_s
                    delta = a.target_steps - a.position_steps
                    new = (
                        a.target_steps
                        if abs(delta) <= step
                        else a.position_steps + (step if delta > 0 else -step)
                    )
                try:
                    self.world.set_lengths(**{name: a.config.to_mm(round(new)) / 1000.0})
                except BenchrigError as err:
                    log.warning("sim ESP32: axis %s blocked: %s", name, err)
                    a.fault = int(Esp32ErrorCode.BLOCKED)
                    a.target_steps = round(a.position_steps)
                    continue
                a.position_steps = float(new)

    def _run(self) -> None:
        buffer = bytearray()
        last = time.monotonic()
        while not self._stop.is_set():
            data = self.port.read(0.005)
            now = time.monotonic()
            self._move(now - last)
            last = now
            if not data:
                continue
            buffer.extend(data)
            while (newline := buffer.find(b"\n")) >= 0:
                raw = bytes(buffer[:newline]).decode("ascii", errors="replace").strip("\r ")
                del buffer[: newline + 1]
                for reply in self.handle(raw):
                    self.port.write(reply.encode("ascii") + b"\n")

    def close(self) -> None:
        """Stop the loop and close the pty (safe to call twice)."""
        self._stop.set()
        if self._started:
            self._thread.join(timeout=2.0)
        self.port.close()
