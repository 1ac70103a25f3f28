"""Quantities with units (``15 cm``, ``1 A``, ``200 ms``) parsed to SI floats.

A leaf module (imports nothing of benchrig but ``errors``) shared by the protocol loader and the
CLI. Unknown units and units of the wrong dimension are refused with the allowed ones named.
"""

from __future__ import annotations

import difflib
import math
import re

from benchrig.errors import InputError

#: Dimension -> unit -> factor to the SI unit of that dimension.
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "current": {"A": 1.0, "mA": 1e-3},
    "torque": {"N·m": 1.0, "N*m": 1.0, "Nm": 1.0, "N m": 1.0, "mN·m": 1e-3},
    "force": {"N": 1.0, "kN": 1e3},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0, "°": math.pi / 180.0},
    "angular_velocity": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "frequency": {"Hz": 1.0, "kHz": 1e3},
    "temperature": {"°C": 1.0, "C": 1.0, "degC": 1.0},
    "mass": {"kg": 1.0, "g": 1e-3, "lb": 0.45359237},
    "ratio": {"%": 1e-2},
    "torque_constant": {"N·m/A": 1.0, "Nm/A": 1.0, "N*m/A": 1.0},
    "stiffness": {"N·m/rad": 1.0, "Nm/rad": 1.0},
    "voltage": {"V": 1.0, "mV": 1e-3},
    "resistance": {"Ω": 1.0, "ohm": 1.0, "mΩ": 1e-3, "mohm": 1e-3},
    "power": {"W": 1.0, "mW": 1e-3},
}

SI_UNIT: dict[str, str] = {
    "length": "m",
    "time": "s",
    "current": "A",
    "torque": "N·m",
    "force": "N",
    "angle": "rad",
    "angular_velocity": "rad/s",
    "velocity": "m/s",
    "frequency": "Hz",
    "temperature": "°C",
    "mass": "kg",
    "ratio": "1",
    "torque_constant": "N·m/A",
    "stiffness": "N·m/rad",
    "voltage": "V",
    "resistance": "Ω",
    "power": "W",
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


class UnitError(InputError, ValueError):
    """A quantity with an unknown unit, a unit of the wrong dimension, or no number."""


def parse_quantity(text: str | float | int, dimension: str) -> float:
    """``"15 cm"`` -> 0.15 for dimension ``length``; a bare number is taken as already SI.

    Raises ``UnitError`` naming the allowed units when the unit is unknown for the dimension.
    """
    if isinstance(text, bool):
        raise UnitError(f"expected a {dimension} quantity, got {text!r}")
    if isinstance(text, int | float):
        value = float(text)
        if not math.isfinite(value):
            raise UnitError(f"expected a finite {dimension}, got {text!r}")
        return value
    match = _QUANTITY.match(text)
    if not match:
        raise UnitError(
            f"{text!r} is not a quantity: write a number and a unit, e.g. '{_example(dimension)}'"
        )
    number, unit = float(match.group(1)), match.group(2)
    if unit == "":
        return number
    units = UNITS[dimension]
    if unit not in units:
        raise _unknown_unit(text, unit, dimension)
    return number * units[unit]


def _unknown_unit(text: str, unit: str, dimension: str) -> UnitError:
    """Why ``unit`` is no unit of ``dimension``: it measures something else, or is unknown."""
    units = UNITS[dimension]
    allowed = ", ".join(sorted(set(units)))
    wanted = dimension.replace("_", " ")
    other = next((d for d, u in UNITS.items() if unit in u and d != dimension), None)
    if other is not None:
        return UnitError(
            f"{text!r} is a {other.replace('_', ' ')}, expected a {wanted} (units: {allowed})"
        )
    hint = difflib.get_close_matches(unit, list(units), n=1)
    tip = f" (did you mean {hint[0]!r}?)" if hint else ""
    return UnitError(f"unknown unit {unit!r} in {text!r}{tip}; {wanted} units are {allowed}")


def _example(dimension: str) -> str:
    unit = next(iter(UNITS[dimension]))
    return f"1 {unit}"


def parse_assignments(text: str, dimension: str) -> dict[str, float]:
    """``"A=0.12,N=5 cm"`` -> ``{"A": 0.12, "N": 0.05}`` (SI)."""
    result: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise UnitError(f"{part!r} is not NAME=VALUE")
        result[key.strip()] = parse_quantity(value, dimension)
    return result


STANDARD_GRAVITY_M_S2 = 9.80665


def parse_weight(text: str | float | int) -> float:
    """A force in newtons, written as a force (``5 N``) or as a mass on a scale (``0.1 kg``)."""
    if isinstance(text, str) and text.strip() and not text.strip()[-1].isdigit():
        unit = _QUANTITY.match(text)
        if unit and unit.group(2) in UNITS["mass"]:
            return parse_quantity(text, "mass") * STANDARD_GRAVITY_M_S2
    return parse_quantity(text, "force")
