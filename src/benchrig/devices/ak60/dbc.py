"""A DBC file of one AK60-6's MIT frames, so that CAN tools (cantools, SavvyCAN, BUSMASTER,
Vector CANdb++) decode them as ``benchrig can decode`` does.

Every MIT float field is linear in its code, ``x = code * (max - min) / (2^n - 1) + min``, which
is a DBC signal with factor ``(max - min) / (2^n - 1)`` and offset ``min``; the fields are
big-endian (Motorola byte order, start bit = the field's most significant bit). The factors are
written with 17 significant digits, so a tool decodes to the same doubles, up to rounding in its
last bit. What a DBC cannot say is in its comments: legacy FC/FD/FE special frames share the
command id (``benchrig can decode`` tells them apart), and the legacy reply id 0 is shared by
every motor (its first byte names the motor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from benchrig.devices.ak60.codec import KD_BITS, KP_BITS, P_BITS, T_BITS, V_BITS
from benchrig.devices.ak60.errors import LegacyError, V3Error
from benchrig.devices.ak60.frames import (
    LEGACY_REPLY_ID,
    V3_MODE_MIT,
    V3_MODE_ORIGIN,
    V3_MODE_REPLY,
)
from benchrig.devices.ak60.ranges import MIT_LEGACY, MIT_V3, MitRanges, check_protocol
from benchrig.errors import RigError

#: Bit 31 of a DBC message id marks a 29-bit (extended) id.
DBC_EXTENDED = 0x8000_0000
HOST = "HOST"


@dataclass(frozen=True)
class Signal:
    """One DBC signal: big-endian field at ``start`` (its MSB), ``x = raw * factor + offset``."""

    name: str
    start: int
    length: int
    factor: float
    offset: float
    minimum: float
    maximum: float
    unit: str
    signed: bool = False
    values: type[IntEnum] | None = None

    def line(self, receiver: str) -> str:
        sign = "-" if self.signed else "+"
        return (
            f" SG_ {self.name} : {self.start}|{self.length}@0{sign} "
            f"({_num(self.factor)},{_num(self.offset)}) "
            f'[{_num(self.minimum)}|{_num(self.maximum)}] "{self.unit}" {receiver}'
        )


@dataclass(frozen=True)
class Message:
    """One DBC message: id (as on the bus), name, sender, signals and a comment."""

    can_id: int
    extended: bool
    name: str
    sender: str
    signals: tuple[Signal, ...]
    comment: str

    @property
    def dbc_id(self) -> int:
        return self.can_id | (DBC_EXTENDED if self.extended else 0)


def _num(value: float) -> str:
    """A number as DBC text: integers plain, others with 17 significant digits."""
    if float(value).is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(float(value))


def _linear(name: str, start: int, bits: int, lo: float, hi: float, unit: str) -> Signal:
    """A MIT float field packed into ``bits`` over [lo, hi]."""
    return Signal(name, start, bits, (hi - lo) / ((1 << bits) - 1), lo, lo, hi, unit)


def _mit_fields(r: MitRanges) -> dict[str, tuple[float, float, int, str]]:
    return {
        "position_rad": (-r.p_max_rad, r.p_max_rad, P_BITS, "rad"),
        "velocity_rad_s": (-r.v_max_rad_s, r.v_max_rad_s, V_BITS, "rad/s"),
        "kp": (0.0, r.kp_max, KP_BITS, "N.m/rad"),
        "kd": (0.0, r.kd_max, KD_BITS, "N.m.s/rad"),
        "torque_nm": (-r.t_max_nm, r.t_max_nm, T_BITS, "N.m"),
    }


def _command(r: MitRanges, starts: dict[str, int]) -> tuple[Signal, ...]:
    fields = _mit_fields(r)
    return tuple(
        _linear(name, starts[name], fields[name][2], fields[name][0], fields[name][1], unit)
        for name, unit in ((n, fields[n][3]) for n in starts)
    )


def _v3_messages(motor_id: int, r: MitRanges, node: str) -> list[Message]:
    # D0 kp[11:4], D1 kp[3:0]|kd[11:8], D2 kd, D3-4 p, D5 v[11:4], D6 v[3:0]|t[11:8], D7 t
    command = _command(
        r, {"kp": 7, "kd": 11, "position_rad": 31, "velocity_rad_s": 47, "torque_nm": 51}
    )
    erpm_to_rad_s = 2.0 * math.pi / (60.0 * r.pole_pairs * r.gear_ratio)
    deg = math.radians(0.1)
    reply = (
        Signal("position_rad", 7, 16, deg, 0.0, -32768 * deg, 32767 * deg, "rad", signed=True),
        Signal(
            "velocity_rad_s",
            23,
            16,
            10.0 * erpm_to_rad_s,
            0.0,
            -327680 * erpm_to_rad_s,
            327670 * erpm_to_rad_s,
            "rad/s",
            signed=True,
        ),
        Signal("current_a", 39, 16, 0.01, 0.0, -327.68, 327.67, "A", signed=True),
        Signal("temperature_c", 55, 8, 1.0, 0.0, -128, 127, "degC", signed=True),
        Signal("error", 63, 8, 1.0, 0.0, 0, 255, "", values=V3Error),
    )
    origin = (Signal("origin", 7, 8, 1.0, 0.0, 0, 1, ""),)
    return [
        Message(
            (V3_MODE_MIT << 8) | motor_id,
            True,
            f"AK60_{motor_id}_MIT_COMMAND",
            HOST,
            command,
            "V3 force control (MIT), mode 8. Zero torque (the safe state): "
            "00 00 00 7F FF 7F F7 FF.",
        ),
        Message(
            (V3_MODE_REPLY << 8) | motor_id,
            True,
            f"AK60_{motor_id}_STATUS",
            node,
            reply,
            "V3 status reply, mode 0x29: position 0.1 deg, speed 10 ERPM (rotor electrical), "
            "current 0.01 A, driver temperature, error code.",
        ),
        Message(
            (V3_MODE_ORIGIN << 8) | motor_id,
            True,
            f"AK60_{motor_id}_SET_ORIGIN",
            HOST,
            origin,
            "V3 set origin, mode 5, DLC 1: 0 temporary, 1 permanent (flash).",
        ),
    ]


def _legacy_messages(motor_id: int, r: MitRanges, node: str) -> list[Message]:
    # D0-1 p, D2 v[11:4], D3 v[3:0]|kp[11:8], D4 kp, D5 kd[11:4], D6 kd[3:0]|t[11:8], D7 t
    command = _command(
        r, {"position_rad": 7, "velocity_rad_s": 23, "kp": 27, "kd": 47, "torque_nm": 51}
    )
    fields = _mit_fields(r)
    p_lo, p_hi, p_bits, _ = fields["position_rad"]
    v_lo, v_hi, v_bits, _ = fields["velocity_rad_s"]
    t_lo, t_hi, t_bits, _ = fields["torque_nm"]
    reply = (
        Signal("motor_id", 7, 8, 1.0, 0.0, 0, 255, ""),
        _linear("position_rad", 15, p_bits, p_lo, p_hi, "rad"),
        _linear("velocity_rad_s", 31, v_bits, v_lo, v_hi, "rad/s"),
        _linear("torque_nm", 35, t_bits, t_lo, t_hi, "N.m"),
        Signal("temperature_c", 55, 8, 1.0, 0.0, 0, 255, "degC"),
        Signal("error", 63, 8, 1.0, 0.0, 0, 255, "", values=LegacyError),
    )
    return [
        Message(
            motor_id,
            False,
            f"AK60_{motor_id}_MIT_COMMAND",
            HOST,
            command,
            "Legacy MIT command. FF FF FF FF FF FF FF FC / FD / FE on this id are enter motor "
            "mode / exit motor mode / set zero, not commands. Zero command: "
            "7F FF 7F F0 00 00 07 FF.",
        ),
        Message(
            LEGACY_REPLY_ID,
            False,
            "AK60_LEGACY_REPLY",
            node,
            reply,
            f"Legacy reply on id 0, shared by every motor: motor_id (byte 0) is {motor_id} for "
            "this one. Older firmware sends DLC 6 (no temperature or error byte).",
        ),
    ]


def dbc_text(protocol: str, motor_id: int, ranges: MitRanges) -> str:
    """The DBC file of one motor's frames under ``protocol`` with these MIT ranges."""
    check_protocol(protocol)
    if not 1 <= motor_id <= 0xFF:
        raise RigError(f"motor CAN ID {motor_id} outside 1..255")
    node = f"AK60_{motor_id}"
    build = _v3_messages if protocol == MIT_V3 else _legacy_messages
    messages = build(motor_id, ranges, node)
    lines = ['VERSION ""', "", "NS_ :", "", "BS_:", "", f"BU_: {HOST} {node}", ""]
    for msg in messages:
        receiver = node if msg.sender == HOST else HOST
        lines.append(f"BO_ {msg.dbc_id} {msg.name}: 8 {msg.sender}")
        lines += [signal.line(receiver) for signal in msg.signals]
        lines.append("")
    variant = "V3.0 (mit-v3)" if protocol == MIT_V3 else "V1/V2 (mit-legacy)"
    lines.append(
        f'CM_ "CubeMars AK60-6 {variant}, motor CAN id {motor_id}, written by benchrig can dbc. '
        f"MIT ranges: P +-{_num(ranges.p_max_rad)} rad, V +-{_num(ranges.v_max_rad_s)} rad/s, "
        f"T +-{_num(ranges.t_max_nm)} N.m, Kp 0-{_num(ranges.kp_max)}, "
        f'Kd 0-{_num(ranges.kd_max)}.";'
    )
    lines += [f'CM_ BO_ {msg.dbc_id} "{msg.comment}";' for msg in messages]
    for msg in messages:
        for signal in msg.signals:
            if signal.values is not None:
                table = " ".join(f'{int(v)} "{v.name.lower()}"' for v in signal.values)
                lines.append(f"VAL_ {msg.dbc_id} {signal.name} {table} ;")
    return "\n".join(lines) + "\n"


__all__ = ["MIT_LEGACY", "MIT_V3", "dbc_text"]
