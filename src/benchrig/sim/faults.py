"""Faults on demand, parsed from ``NAME=VALUE`` strings (``benchrig run --sim-fault ...``).

``weak_motor=0.7`` or ``weak_motor=A:0.7``; ``motor_silent=A@2.0``; ``scale_disconnect=3.0``;
``over_temperature=D@1.0``; ``bus_errors=20@1.5`` (a burst of 20 error frames);
``torque_constant_error=0.9``; ``friction=0.05`` or ``friction=D:0.05`` (N·m);
``foot_friction=0.1`` (a slippery foot on the rail's carriage). As-built twins:
``length_error=C:+2mm`` (any link, signed, with units as in protocols: the link is that much
longer than it is set to) and ``offset_error=A:0.5deg`` (the motor's true calibration offset is
that much more than the rig file says). Times are seconds after the bench starts, or after the
fault is armed. On a rig with legs a motor is named with its leg: ``motor_silent=right.D@2.0``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from benchrig.errors import InputError
from benchrig.model import LINK_NAMES
from benchrig.model.legs import LEG_NAME, motor_name, split_name
from benchrig.units import UnitError, parse_quantity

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
    "foot_friction": ("MU", "friction coefficient of the foot on the carriage, both kinds"),
    "length_error": ("LINK:±LENGTH", "the link as built is LENGTH longer (e.g. C:+2mm)"),
    "offset_error": ("A|D:±ANGLE", "the motor's true calibration offset is ANGLE more"),
}


class FaultSpecError(InputError, ValueError):
    """A ``--sim-fault`` that does not parse: unknown name or bad value (exit 2)."""


@dataclass(frozen=True)
class Fault:
    """One parsed fault: which motor or link (None: both or neither), value (SI) and time."""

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
    """``A``, ``d``, ``right.D``: a joint, with its leg on a rig with legs (the bench checks
    that the leg is one of its own)."""
    leg, joint = split_name(text.strip())
    if joint.upper() not in MOTORS or (leg and not LEG_NAME.fullmatch(leg.lower())):
        raise FaultSpecError(
            f"fault {spec!r}: motor {text!r} unknown; motors are A, D (with their leg on a "
            "rig with legs: left.A, right.D)"
        )
    return motor_name(leg.lower(), joint.upper())


def _at(text: str, spec: str) -> tuple[str, float]:
    head, sep, tail = text.partition("@")
    at_s = _number(tail, "time", spec) if sep else 0.0
    if at_s < 0:
        raise FaultSpecError(f"fault {spec!r}: time {at_s:g} s must be >= 0")
    return head, at_s


def _check_range(ok: bool, spec: str, problem: str) -> None:
    if not ok:
        raise FaultSpecError(f"fault {spec!r}: {problem}")


def _per_motor_value(name: str, value: str, spec: str) -> Fault:
    """``[A:|D:]NUMBER`` (weak_motor, friction): one motor or both."""
    head, colon, tail = value.rpartition(":")
    motor = _motor(head, spec) if colon else None
    number = _number(tail, "value", spec)
    if name == "weak_motor":
        _check_range(0.0 <= number <= 2.0, spec, f"factor {number:g} outside [0, 2]")
    else:
        _check_range(number >= 0, spec, f"friction {number:g} N·m must be >= 0")
    return Fault(name, motor, number, 0.0, spec)


def _motor_at(name: str, value: str, spec: str) -> Fault:
    """``A|D[@SECONDS]`` (motor_silent, over_temperature)."""
    head, at_s = _at(value, spec)
    return Fault(name, _motor(head, spec), None, at_s, spec)


def _count_at(name: str, value: str, spec: str) -> Fault:
    """``COUNT[@SECONDS]`` (bus_errors)."""
    head, at_s = _at(value, spec)
    number = _number(head, "count", spec)
    _check_range(number >= 1 and number == int(number), spec, "count must be a whole number >= 1")
    return Fault(name, None, number, at_s, spec)


def _seconds(name: str, value: str, spec: str) -> Fault:
    """``SECONDS`` (scale_disconnect)."""
    at_s = _number(value, "time", spec)
    _check_range(at_s >= 0, spec, f"time {at_s:g} s must be >= 0")
    return Fault(name, None, None, at_s, spec)


def _factor(name: str, value: str, spec: str) -> Fault:
    """``FACTOR`` (torque_constant_error)."""
    number = _number(value, "factor", spec)
    _check_range(0.0 < number <= 2.0, spec, f"factor {number:g} outside (0, 2]")
    return Fault(name, None, number, 0.0, spec)


def _coefficient(name: str, value: str, spec: str) -> Fault:
    """``MU`` (foot_friction): a friction coefficient."""
    number = _number(value, "coefficient", spec)
    _check_range(0.0 <= number <= 3.0, spec, f"coefficient {number:g} outside [0, 3]")
    return Fault(name, None, number, 0.0, spec)


def _item_quantity(name: str, value: str, spec: str) -> Fault:
    """``ITEM:±QUANTITY`` (length_error: a link and a length; offset_error: a motor and an
    angle), units as in protocols (bare numbers are SI)."""
    items, dimension = (LINK_NAMES, "length") if name == "length_error" else (MOTORS, "angle")
    head, colon, tail = value.partition(":")
    item = head.strip().upper()
    if colon and dimension == "angle" and split_name(head.strip())[0]:
        item = _motor(head, spec)  # a motor of a leg: left.A
        items = (item,)
    if not colon or item not in items:
        raise FaultSpecError(
            f"fault {spec!r}: give {'a link' if dimension == 'length' else 'a motor'} and a "
            f"signed {dimension}, {name}={FAULTS[name][0]}; "
            f"{'links' if dimension == 'length' else 'motors'} are {', '.join(items)}"
        )
    try:
        number = parse_quantity(tail.strip(), dimension)
    except UnitError as err:
        raise FaultSpecError(f"fault {spec!r}: {err}") from None
    return Fault(name, item, number, 0.0, spec)


#: How the value of each fault is read.
_PARSERS: dict[str, Callable[[str, str, str], Fault]] = {
    "weak_motor": _per_motor_value,
    "friction": _per_motor_value,
    "motor_silent": _motor_at,
    "over_temperature": _motor_at,
    "bus_errors": _count_at,
    "scale_disconnect": _seconds,
    "torque_constant_error": _factor,
    "foot_friction": _coefficient,
    "length_error": _item_quantity,
    "offset_error": _item_quantity,
}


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
    return _PARSERS[name](name, value, spec)


def parse_faults(specs: Iterable[str | Fault]) -> list[Fault]:
    """Parse many (already parsed ones pass through)."""
    return [s if isinstance(s, Fault) else parse_fault(s) for s in specs]
