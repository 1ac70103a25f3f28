"""Error byte of the motor replies, by name, per protocol variant (they differ from code 5 on)."""

from __future__ import annotations

from enum import IntEnum


class V3Error(IntEnum):
    """D7 of the V3.0 status reply (manual V3.0.1 §4.3.1; not the serial-port fault enum)."""

    NONE = 0
    MOTOR_OVER_TEMPERATURE = 1
    OVER_CURRENT = 2
    OVER_VOLTAGE = 3
    UNDER_VOLTAGE = 4
    ENCODER_FAULT = 5
    MOSFET_OVER_TEMPERATURE = 6
    MOTOR_LOCKUP = 7


class LegacyError(IntEnum):
    """D7 of the legacy MIT reply (V1/V2 firmware)."""

    NONE = 0
    OVER_TEMPERATURE = 1
    OVER_CURRENT = 2
    OVER_VOLTAGE = 3
    UNDER_VOLTAGE = 4
    ENCODER_FAULT = 5
    PHASE_CURRENT_UNBALANCE = 6


def error_name(enum: type[IntEnum], code: int) -> str:
    """``over_current`` for a known code, ``unknown_<code>`` otherwise."""
    try:
        return enum(code).name.lower()
    except ValueError:
        return f"unknown_{code}"
