"""Faults on demand, parsed from ``NAME=VALUE`` strings (``benchrig run --sim-fault ...``).

``weak_motor=0.7`` or ``weak_motor=A:0.7``; ``motor_silent=A@2.0``; ``scale_disconnect=3.0``;
``over_temperature=D@1.0``; ``bus_errors=20@1.5`` (a burst of 20 error frames);
``torque_constant_error=0.9``; ``friction=0.05`` or ``friction=D:0.05`` (N·m). Times are seconds
after the bench starts, or after the fault is armed.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from dataclasses import dataclass

from benchrig.errors import InputError

MOTORS: tuple[str, ...] = ("A", "D")

#: name -> (syntax, what it does)
FAULTS: dict[str, tuple[str, str]] = {
    "weak_motor": ("[A:|D:]FACTOR", "actual torque = FACTOR x commanded (both motors by default)"),
    "motor_silent": ("A|D[@SECONDS]", "the motor stops answering (it still obeys) at SECONDS"),
    "scale_disconnect": ("SECONDS", "the scale's serial port vanishes at SECONDS"),
    "over_temperature": ("A|D[@SECONDS]", "the motor overheats: error 1, torque cut"),
    "bus_errors": ("COUNT[@SECONDS]", "a burst of COUNT CAN error frames at SECONDS"),
    "torque_constant_error": ("FACTOR", "actual Kt = FACTOR x the firmware's Kt, both motors"),
    "friction": ("[A:|D:]NEWTON_METRES", "Coulomb friction per joint"),
}


class FaultSpecError(InputError, ValueError):
    """A ``--sim-fault`` that does not parse: unknown name or bad value (exit 2)."""


@dataclass(frozen=True)
class Fault:
    """One parsed fault: which motor (None: both or not a motor fault), value and time."""

    name: str
    motor: str | None = None
    value: float | None = None
    at_s: float = 0.0
    text: str = ""


def _number(text: str, what: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FaultSpecError(f"fault {spec!r}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise FaultSpecError(f"fault {spec!r}: {what} must be finite")
    return value


def _motor(text: str, spec: str) -> str:
    motor = text.strip().upper()
    if motor not in MOTORS:
        raise FaultSpecError(f"fault {spec!r}: motor {text!r} unknown; motors are A, D")
    return motor


def _at(text: str, spec: str) -> tuple[str, float]:
    head, sep, tail = text.partition("@")
    at_s = _number(tail, "time", spec) if sep else 0.0
    if at_s < 0:
        raise FaultSpecError(f"fault {spec!r}: time {at_s:g} s must be >= 0")
    return head, at_s


def parse_fault(spec: str) -> Fault:
    """One ``NAME=VALUE``; ``FaultSpecError`` with "did you mean" for unknown names."""
    name, sep, value = (part.strip() for part in spec.partition("="))
    if name not in FAULTS:
        hint = difflib.get_close_matches(name, FAULTS, n=1, cutoff=0.5) or [
            f for f in FAULTS if name and f.startswith(name)
        ]
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise FaultSpecError(f"unknown fault {name!r}{tip}; faults are {', '.join(FAULTS)}")
    if not sep or not value:
        raise FaultSpecError(f"fault {name!r} needs a value: {name}={FAULTS[name][0]}")
    motor: str | None = None
    number: float | None = None
    at_s = 0.0
    if name in ("weak_motor", "friction"):
        head, colon, tail = value.rpartition(":")
        if colon:
            motor = _motor(head, spec)
        number = _number(tail, "value", spec)
        if name == "weak_motor" and not 0.0 <= number <= 2.0:
            raise FaultSpecError(f"fault {spec!r}: factor {number:g} outside [0, 2]")
        if name == "friction" and number < 0:
            raise FaultSpecError(f"fault {spec!r}: friction {number:g} N·m must be >= 0")
    elif name in ("motor_silent", "over_temperature"):
        head, at_s = _at(value, spec)
        motor = _motor(head, spec)
    elif name == "bus_errors":
        head, at_s = _at(value, spec)
        number = _number(head, "count", spec)
        if number < 1 or number != int(number):
            raise FaultSpecError(f"fault {spec!r}: count must be a whole number >= 1")
    elif name == "scale_disconnect":
        at_s = _number(value, "time", spec)
        if at_s < 0:
            raise FaultSpecError(f"fault {spec!r}: time {at_s:g} s must be >= 0")
    elif name == "torque_constant_error":
        number = _number(value, "factor", spec)
        if not 0.0 < number <= 2.0:
            raise FaultSpecError(f"fault {spec!r}: factor {number:g} outside (0, 2]")
    return Fault(name=name, motor=motor, value=number, at_s=at_s, text=spec)


def parse_faults(specs: Iterable[str | Fault]) -> list[Fault]:
    """Parse many (already parsed ones pass through)."""
    return [s if isinstance(s, Fault) else parse_fault(s) for s in specs]
