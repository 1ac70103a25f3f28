"""Whether the CAN bus carries the control loop: every motor a command and a reply per cycle.

A classical CAN data frame of 8 bytes is 131 bits with a 29-bit (extended) identifier, 111 with
an 11-bit one, plus up to one stuff bit per four of the 118 (98) bits before the CRC delimiter
and the 3-bit interframe space: 160 (135) bits at worst. The AK60-6 V3 MIT frames are extended
(command ``0x800 | id``, status ``0x2900 | id``), the legacy ones standard. At 1 Mbit/s the bus
carries 6250 extended frames/s at worst (7633 without stuffing): "about 6-7k". The planner
refuses a control rate whose frames would not fit, naming the rate that does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from benchrig.protocol.rig_schema import Rig

#: Bits of an 8-byte data frame subject to stuffing (SOF to CRC), and after it (CRC delimiter,
#: ACK slot and delimiter, end of frame, interframe space), by identifier kind.
_STUFFED_BITS = {True: 118, False: 98}
_UNSTUFFED_TAIL_BITS = 13
#: Frames per motor per control cycle: the command and the motor's reply.
FRAMES_PER_MOTOR = 2
#: Which MIT variant uses extended identifiers (``docs/ak60-can-frames.md``).
EXTENDED_ID = {"mit-v3": True, "mit-legacy": False}


def frame_bits(extended: bool) -> int:
    """Worst-case length of an 8-byte data frame on the wire, bits (stuffing included)."""
    stuffed = _STUFFED_BITS[extended]
    return stuffed + (stuffed - 1) // 4 + _UNSTUFFED_TAIL_BITS


@dataclass(frozen=True)
class BusLoad:
    """The control loop's frames on the bus against what the bus carries."""

    bitrate: int
    control_rate_hz: float
    motors: int
    frames_per_s: float
    bits_per_s: float
    capacity_frames_per_s: float  # of the rig's largest frame kind
    max_rate_hz: float  # the highest control rate whose frames fit

    @property
    def utilisation(self) -> float:
        """Share of the bus's bit time the loop takes (at worst-case stuffing)."""
        return self.bits_per_s / self.bitrate

    @property
    def fits(self) -> bool:
        """The loop's frames fit on the bus."""
        return self.bits_per_s <= self.bitrate

    def describe(self) -> str:
        """One line for people: load, capacity, utilisation."""
        return (
            f"{self.motors} motors x {FRAMES_PER_MOTOR} frames at {self.control_rate_hz:g} Hz = "
            f"{self.frames_per_s:.0f} frames/s, {self.utilisation * 100:.0f} % of the "
            f"{self.bitrate / 1e6:g} Mbit/s bus (it carries {self.capacity_frames_per_s:.0f} "
            f"frames/s at worst; up to {self.max_rate_hz:.0f} Hz fits)"
        )


def bus_load(rig: Rig) -> BusLoad:
    """The control loop's load on the rig's CAN bus (every motor on it)."""
    bits_per_cycle = sum(
        FRAMES_PER_MOTOR * frame_bits(EXTENDED_ID[m.protocol]) for m in rig.motors.values()
    )
    widest = max(frame_bits(EXTENDED_ID[m.protocol]) for m in rig.motors.values())
    bitrate = rig.can.bitrate
    return BusLoad(
        bitrate=bitrate,
        control_rate_hz=rig.control_rate,
        motors=len(rig.motors),
        frames_per_s=FRAMES_PER_MOTOR * len(rig.motors) * rig.control_rate,
        bits_per_s=bits_per_cycle * rig.control_rate,
        capacity_frames_per_s=bitrate / widest,
        max_rate_hz=math.floor(bitrate / bits_per_cycle),
    )


def bus_problem(rig: Rig) -> str | None:
    """Why the rig's control rate does not fit on its bus, or None when it does."""
    load = bus_load(rig)
    if load.fits:
        return None
    return (
        f"{rig.control_rate:g} Hz needs {load.frames_per_s:.0f} CAN frames/s "
        f"({load.motors} motors, a command and a reply each per cycle) but the "
        f"{load.bitrate / 1e6:g} Mbit/s bus carries at most {load.capacity_frames_per_s:.0f}: "
        f"use a control_rate of at most {load.max_rate_hz:.0f} Hz"
    )
