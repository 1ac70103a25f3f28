"""Names of a rig's legs and motors: ``A`` and ``D`` on a one-leg bench, ``left.A`` on a biped.

A leg is one five-bar with its two driven joints; a rig with several legs names each motor
``<leg>.<joint>`` (and each length axis ``<leg>.<link>``) so topics and reports stay readable:
``/motor/left.A/state``. A one-leg bench has the one unnamed leg ``""`` and keeps its names.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

#: The driven joints of one leg, in the order arrays and messages list them.
LEG_JOINTS: tuple[str, str] = ("A", "D")
#: A leg's name: a short identifier (no dot: the dot separates it from the joint or link).
LEG_NAME = re.compile(r"[a-z][a-z0-9_]{0,15}")


def motor_name(leg: str, joint: str) -> str:
    """``left``, ``A`` -> ``left.A``; the unnamed leg of a one-leg bench -> ``A``."""
    return f"{leg}.{joint}" if leg else joint


def split_name(name: str) -> tuple[str, str]:
    """``left.A`` -> (``left``, ``A``); ``A`` -> (``""``, ``A``)."""
    leg, _, local = name.rpartition(".")
    return leg, local


def leg_motor_names(legs: Sequence[str]) -> list[str]:
    """Every motor of these legs (``[""]`` or ``()``: the one-leg bench's A and D)."""
    return [motor_name(leg, joint) for leg in (legs or ("",)) for joint in LEG_JOINTS]


def joint_map(leg: str) -> dict[str, str]:
    """Joint -> the rig's motor name, for one leg: ``{"A": "left.A", "D": "left.D"}``."""
    return {joint: motor_name(leg, joint) for joint in LEG_JOINTS}
