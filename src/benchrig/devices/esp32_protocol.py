"""The benchrig ESP32 line protocol (``docs/esp32-line-protocol.md``): lines, replies, codes.

ASCII lines ending in LF (CR LF accepted), one request at a time. Each request gets zero or more
``status`` lines and exactly one final line, ``ok [text]`` or ``err <code> <text>``. Positions
are whole steps from the axis's home; the host converts mm. Shared by the driver and the twin.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from benchrig.errors import DeviceError, RigError

PROTOCOL_VERSION = 1
BANNER = "benchrig-esp32"
AXES: tuple[str, ...] = ("N", "B", "C")
COMMANDS: tuple[str, ...] = ("HELLO", "MOVE", "STATUS", "STOP", "HOME", "SPEED")


class Esp32ErrorCode(IntEnum):
    """``err <code> <text>`` codes."""

    UNKNOWN_COMMAND = 1
    BAD_ARGUMENT = 2
    UNKNOWN_AXIS = 3
    OUT_OF_TRAVEL = 4
    NOT_HOMED = 5
    BLOCKED = 6
    BUSY = 7


@dataclass(frozen=True)
class AxisStatusLine:
    """``status <axis> pos=<steps> target=<steps> moving=<0|1> homed=<0|1> fault=<code>``."""

    axis: str
    position_steps: int
    target_steps: int
    moving: bool
    homed: bool
    fault: int = 0

    def format(self) -> str:
        """The line, without terminator."""
        return (
            f"status {self.axis} pos={self.position_steps} target={self.target_steps} "
            f"moving={int(self.moving)} homed={int(self.homed)} fault={self.fault}"
        )

    @classmethod
    def parse(cls, line: str) -> AxisStatusLine:
        """Inverse of :meth:`format`; ``DeviceError`` quoting the line if malformed."""
        parts = line.split()
        try:
            if parts[0] != "status":
                raise ValueError("not a status line")
            values = dict(p.split("=", 1) for p in parts[2:])
            return cls(
                axis=parts[1],
                position_steps=int(values["pos"]),
                target_steps=int(values["target"]),
                moving=values["moving"] == "1",
                homed=values["homed"] == "1",
                fault=int(values.get("fault", "0")),
            )
        except (IndexError, KeyError, ValueError) as err:
            raise DeviceError(f"malformed ESP32 status line {line!r}: {err}") from None


def format_ok(text: str = "") -> str:
    """The final success line."""
    return f"ok {text}".rstrip()


def format_err(code: Esp32ErrorCode, text: str) -> str:
    """The final error line."""
    return f"err {int(code)} {text}"


def parse_final(line: str) -> tuple[bool, int, str]:
    """(is_ok, code, text) of a final line; ``DeviceError`` for anything else."""
    if line == "ok" or line.startswith("ok "):
        return True, 0, line[3:]
    if line.startswith("err "):
        _, _, rest = line.partition(" ")
        code_text, _, text = rest.partition(" ")
        try:
            return False, int(code_text), text
        except ValueError:
            pass
    raise DeviceError(f"unexpected ESP32 line {line!r} (expected 'ok ...' or 'err <code> ...')")


@dataclass(frozen=True)
class AxisConfig:
    """One axis from the rig file: travel in mm, step scale, and where step 0 (home) is."""

    name: str
    steps_per_mm: float
    min_mm: float
    max_mm: float
    home_mm: float | None = None  # position of step 0; default min_mm

    def __post_init__(self) -> None:
        if not self.steps_per_mm > 0:
            raise RigError(f"axis {self.name}: steps_per_mm must be > 0, got {self.steps_per_mm}")
        if not self.min_mm < self.max_mm:
            raise RigError(f"axis {self.name}: travel [{self.min_mm}, {self.max_mm}] mm is empty")

    @property
    def origin_mm(self) -> float:
        """Millimetres at step 0."""
        return self.min_mm if self.home_mm is None else self.home_mm

    def to_steps(self, position_mm: float) -> int:
        """Nearest whole step of a position."""
        return round((position_mm - self.origin_mm) * self.steps_per_mm)

    def to_mm(self, steps: int) -> float:
        """Position of a step count."""
        return self.origin_mm + steps / self.steps_per_mm


#: The paper's bench: NEMA 23 ball screw (200 steps x 16 microsteps / 5 mm lead = 640 steps/mm,
#: 200 mm travel) for N; capstans for B and C (64-273 mm, encoder counts per mm of the worm-gear
#: motor). The rig file overrides these.
DEFAULT_AXES: dict[str, AxisConfig] = {
    "N": AxisConfig("N", steps_per_mm=640.0, min_mm=0.0, max_mm=200.0),
    "B": AxisConfig("B", steps_per_mm=100.0, min_mm=64.0, max_mm=273.0),
    "C": AxisConfig("C", steps_per_mm=100.0, min_mm=64.0, max_mm=273.0),
}
