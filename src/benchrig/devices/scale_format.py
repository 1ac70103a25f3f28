"""The crane-scale indicator line ``ST,GS,+0010.6kg<CR><LF>`` and readings in newtons.

Fields: status ST (stable) / US (unstable) / OL (overload), mode GS (gross) / NT (net), a sign
(a space for + in some layouts), the value, the unit (kg, lb, g or N). Mass units are turned into
newtons with standard gravity. Shared by the serial driver and the scale twin.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass

from benchrig.errors import DeviceError

STANDARD_GRAVITY_M_S2 = 9.80665
LB_KG = 0.45359237

#: unit -> newtons per unit.
NEWTONS_PER_UNIT: dict[str, float] = {
    "kg": STANDARD_GRAVITY_M_S2,
    "g": STANDARD_GRAVITY_M_S2 / 1000.0,
    "lb": LB_KG * STANDARD_GRAVITY_M_S2,
    "N": 1.0,
}

_LINE = re.compile(
    r"^\s*(?P<status>ST|US|OL)\s*,\s*(?P<mode>GS|NT)\s*,\s*(?P<sign>[+\- ]?)\s*"
    r"(?P<value>\d+(?:\.\d*)?|\.\d+)?\s*(?P<unit>kg|lb|g|N)?\s*$"
)


@dataclass(frozen=True)
class ScaleReading:
    """One reading: the raw text, the displayed value and unit, and the force in newtons."""

    raw: str
    value: float
    unit: str
    force_n: float
    stable: bool
    overload: bool
    mode: str  # gross | net
    source: str  # serial | manual
    timestamp: float  # s since the epoch, at receipt

    def as_dict(self) -> dict[str, object]:
        """The ``/scale/sample`` log fields."""
        return {
            "raw": self.raw,
            "value": self.value,
            "unit": self.unit,
            "force_n": self.force_n,
            "stable": self.stable,
            "overload": self.overload,
            "mode": self.mode,
            "source": self.source,
        }


def to_newtons(value: float, unit: str) -> float:
    """A displayed value in kg, g, lb or N as newtons."""
    try:
        return value * NEWTONS_PER_UNIT[unit]
    except KeyError:
        raise DeviceError(
            f"unknown scale unit {unit!r}; units are {', '.join(NEWTONS_PER_UNIT)}"
        ) from None


def parse_scale_line(line: str | bytes, *, timestamp: float | None = None) -> ScaleReading:
    """Parse one indicator line; ``DeviceError`` quoting the line if it is not one.

    An overload line may carry no number: its value is then NaN.
    """
    text = line.decode("ascii", errors="replace") if isinstance(line, bytes) else line
    raw = text.strip("\r\n")
    match = _LINE.match(raw)
    if not match:
        raise DeviceError(f"not a scale line: {raw!r} (expected like 'ST,GS,+0010.6kg')")
    status, mode, sign = match["status"], match["mode"], match["sign"]
    unit = match["unit"] or "kg"
    if match["value"] is None:
        if status != "OL":
            raise DeviceError(f"scale line without a value: {raw!r}")
        value = math.nan
    else:
        value = float(match["value"]) * (-1.0 if sign == "-" else 1.0)
    return ScaleReading(
        raw=raw,
        value=value,
        unit=unit,
        force_n=to_newtons(value, unit),
        stable=status == "ST",
        overload=status == "OL",
        mode="gross" if mode == "GS" else "net",
        source="serial",
        timestamp=time.time() if timestamp is None else timestamp,
    )


def format_scale_line(
    value: float,
    unit: str = "kg",
    *,
    stable: bool = True,
    overload: bool = False,
    net: bool = False,
    decimals: int = 1,
) -> bytes:
    """The bytes an indicator sends for a displayed value, e.g. ``b"ST,GS,+0010.6kg\\r\\n"``."""
    status = "OL" if overload else ("ST" if stable else "US")
    sign = "-" if value < 0 else "+"
    width = 5 + decimals
    body = f"{abs(value):0{width}.{decimals}f}"
    return f"{status},{'NT' if net else 'GS'},{sign}{body}{unit}\r\n".encode("ascii")
