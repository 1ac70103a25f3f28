"""CAN frame codecs of the AK60-6 MIT modes: V3.0 (``mit-v3``) and legacy V1/V2 (``mit-legacy``).

The two are incompatible: V3 uses 29-bit IDs ``(mode << 8) | id``, a Kp-first command and an
int16 status reply on ``0x2900 | id``; legacy uses 11-bit IDs, FC/FD/FE special frames and a
bit-packed reply on ID 0 whose first byte is the motor ID. Every frame sets ``is_extended_id``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, ClassVar

import can

from benchrig.devices.ak60.errors import LegacyError, V3Error, error_name
from benchrig.devices.ak60.packing import float_to_uint, quantum, uint_to_float
from benchrig.devices.ak60.ranges import (
    DEFAULT_MODEL,
    MIT_LEGACY,
    MIT_V3,
    MitRanges,
    check_protocol,
    ranges_for,
)
from benchrig.errors import RigError

P_BITS, V_BITS, KP_BITS, KD_BITS, T_BITS = 16, 12, 12, 12, 12

#: Frame kinds reported by :meth:`MitCodec.decode`.
FRAME_KINDS: tuple[str, ...] = ("command", "reply", "enter", "exit", "zero", "origin", "unknown")

_SPECIAL = bytes([0xFF] * 7)
LEGACY_ENTER, LEGACY_EXIT, LEGACY_ZERO = 0xFC, 0xFD, 0xFE
V3_MODE_ORIGIN, V3_MODE_MIT, V3_MODE_REPLY = 5, 8, 0x29


@dataclass(frozen=True)
class MitCommand:
    """One MIT command: tau = kp (p_des - p) + kd (v_des - v) + torque_ff, output-shaft SI units."""

    position_rad: float = 0.0
    velocity_rad_s: float = 0.0
    kp: float = 0.0
    kd: float = 0.0
    torque_nm: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """Field name -> value."""
        return {
            "position_rad": self.position_rad,
            "velocity_rad_s": self.velocity_rad_s,
            "kp": self.kp,
            "kd": self.kd,
            "torque_nm": self.torque_nm,
        }


ZERO_COMMAND = MitCommand()


@dataclass(frozen=True)
class MotorReply:
    """A decoded status reply. V3 carries current, legacy a torque estimate; the other is None."""

    motor_id: int
    position_rad: float
    velocity_rad_s: float
    current_a: float | None = None
    torque_nm: float | None = None
    temperature_c: float | None = None
    error: int | None = None
    error_name: str | None = None


@dataclass(frozen=True)
class DecodedFrame:
    """What one CAN frame means under a protocol: kind, motor and the fields it carries."""

    kind: str
    motor_id: int | None
    arbitration_id: int
    is_extended_id: bool
    timestamp: float
    data_hex: str
    fields: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Flat JSON-ready mapping: identity of the frame, then its fields."""
        return {
            "timestamp": self.timestamp,
            "arbitration_id": self.arbitration_id,
            "is_extended_id": self.is_extended_id,
            "kind": self.kind,
            "motor_id": self.motor_id,
            "data_hex": self.data_hex,
            **self.fields,
        }


def _check_motor_id(motor_id: int) -> int:
    if not isinstance(motor_id, int) or not 1 <= motor_id <= 0xFF:
        raise RigError(f"motor CAN ID {motor_id!r} outside 1..255")
    return motor_id


def _reply_fields(reply: MotorReply) -> dict[str, Any]:
    out: dict[str, Any] = {
        "position_rad": reply.position_rad,
        "velocity_rad_s": reply.velocity_rad_s,
    }
    for name in ("current_a", "torque_nm", "temperature_c", "error", "error_name"):
        value = getattr(reply, name)
        if value is not None:
            out[name] = value
    return out


class MitCodec(ABC):
    """Packs commands and special frames, unpacks replies, and names any frame of one variant."""

    protocol: ClassVar[str]
    is_extended_id: ClassVar[bool]
    error_enum: ClassVar[type[IntEnum]]

    def __init__(self, ranges: MitRanges | None = None) -> None:
        self.ranges = ranges if ranges is not None else ranges_for(DEFAULT_MODEL, self.protocol)

    # ---- fields -------------------------------------------------------------------------
    def pack_fields(self, cmd: MitCommand) -> tuple[int, int, int, int, int]:
        """(p, v, kp, kd, t) codes of a command, each clamped into its field."""
        r = self.ranges
        return (
            float_to_uint(cmd.position_rad, -r.p_max_rad, r.p_max_rad, P_BITS),
            float_to_uint(cmd.velocity_rad_s, -r.v_max_rad_s, r.v_max_rad_s, V_BITS),
            float_to_uint(cmd.kp, 0.0, r.kp_max, KP_BITS),
            float_to_uint(cmd.kd, 0.0, r.kd_max, KD_BITS),
            float_to_uint(cmd.torque_nm, -r.t_max_nm, r.t_max_nm, T_BITS),
        )

    def unpack_fields(self, p: int, v: int, kp: int, kd: int, t: int) -> MitCommand:
        """The command that the firmware reads from these codes."""
        r = self.ranges
        return MitCommand(
            position_rad=uint_to_float(p, -r.p_max_rad, r.p_max_rad, P_BITS),
            velocity_rad_s=uint_to_float(v, -r.v_max_rad_s, r.v_max_rad_s, V_BITS),
            kp=uint_to_float(kp, 0.0, r.kp_max, KP_BITS),
            kd=uint_to_float(kd, 0.0, r.kd_max, KD_BITS),
            torque_nm=uint_to_float(t, -r.t_max_nm, r.t_max_nm, T_BITS),
        )

    def quanta(self) -> dict[str, float]:
        """One code step of each command field, in its unit."""
        r = self.ranges
        return {
            "position_rad": quantum(-r.p_max_rad, r.p_max_rad, P_BITS),
            "velocity_rad_s": quantum(-r.v_max_rad_s, r.v_max_rad_s, V_BITS),
            "kp": quantum(0.0, r.kp_max, KP_BITS),
            "kd": quantum(0.0, r.kd_max, KD_BITS),
            "torque_nm": quantum(-r.t_max_nm, r.t_max_nm, T_BITS),
        }

    def error_name(self, code: int) -> str:
        """Name of a reply error code in this variant."""
        return error_name(self.error_enum, code)

    def _message(self, arbitration_id: int, data: bytes | bytearray) -> can.Message:
        return can.Message(
            arbitration_id=arbitration_id,
            is_extended_id=self.is_extended_id,
            data=bytes(data),
            dlc=len(data),
        )

    # ---- variant-specific ---------------------------------------------------------------
    @abstractmethod
    def encode_command(self, motor_id: int, cmd: MitCommand) -> can.Message:
        """The MIT command frame to ``motor_id``."""

    @abstractmethod
    def decode_command(self, data: bytes | bytearray) -> MitCommand:
        """The command an 8-byte MIT payload carries."""

    @abstractmethod
    def enable_frames(self, motor_id: int) -> list[can.Message]:
        """Frames that put the motor under MIT control, without a kick."""

    @abstractmethod
    def disable_frames(self, motor_id: int) -> list[can.Message]:
        """Frames that leave the motor safe: zero torque (V3), or zero then exit (legacy)."""

    @abstractmethod
    def zero_frame(self, motor_id: int, permanent: bool = False) -> can.Message:
        """The frame that makes the present position the zero."""

    @abstractmethod
    def reply_motor_id(self, msg: can.Message) -> int | None:
        """The motor a frame is a status reply from, or None (cheap: used to route frames)."""

    @abstractmethod
    def decode_reply(self, msg: can.Message) -> MotorReply | None:
        """The status reply a frame carries, or None when it is no reply of this variant."""

    @abstractmethod
    def encode_reply(self, reply: MotorReply) -> can.Message:
        """The frame a motor sends for this state (used by the twins)."""

    @abstractmethod
    def _classify(self, msg: can.Message) -> tuple[str, int | None, dict[str, Any]]:
        """(kind, motor_id, fields) of a frame that is not a reply."""

    def decode(self, msg: can.Message) -> DecodedFrame:
        """What any frame on the bus means under this variant (``unknown`` if nothing)."""
        data = bytes(msg.data)
        if msg.is_error_frame:
            kind, motor_id, fields_ = "unknown", None, {"error_frame": True}
        elif (reply := self.decode_reply(msg)) is not None:
            kind, motor_id, fields_ = "reply", reply.motor_id, _reply_fields(reply)
        else:
            kind, motor_id, fields_ = self._classify(msg)
        return DecodedFrame(
            kind=kind,
            motor_id=motor_id,
            arbitration_id=msg.arbitration_id,
            is_extended_id=msg.is_extended_id,
            timestamp=msg.timestamp,
            data_hex=data.hex(),
            fields=fields_,
        )


class LegacyMitCodec(MitCodec):
    """Legacy MIT (V1/V2 firmware): standard IDs, p16|v12|kp12|kd12|t12, FC/FD/FE specials."""

    protocol = MIT_LEGACY
    is_extended_id = False
    error_enum = LegacyError

    def encode_command(self, motor_id: int, cmd: MitCommand) -> can.Message:
        """D0-1 p, D2 v[11:4], D3 v[3:0]|kp[11:8], D4 kp, D5 kd[11:4], D6 kd[3:0]|t[11:8], D7 t."""
        p, v, kp, kd, t = self.pack_fields(cmd)
        if (p, v, kp, kd) == (0xFFFF, 0xFFF, 0xFFF, 0xFFF) and t in (0xFFC, 0xFFD, 0xFFE):
            t = 0xFFB  # all-ones fields ending FC/FD/FE would read as enter/exit/zero
        data = bytes(
            (
                p >> 8,
                p & 0xFF,
                v >> 4,
                ((v & 0xF) << 4) | (kp >> 8),
                kp & 0xFF,
                kd >> 4,
                ((kd & 0xF) << 4) | (t >> 8),
                t & 0xFF,
            )
        )
        return self._message(_check_motor_id(motor_id), data)

    def decode_command(self, data: bytes | bytearray) -> MitCommand:
        """Inverse of :meth:`encode_command` on the payload."""
        d = data
        p = (d[0] << 8) | d[1]
        v = (d[2] << 4) | (d[3] >> 4)
        kp = ((d[3] & 0xF) << 8) | d[4]
        kd = (d[5] << 4) | (d[6] >> 4)
        t = ((d[6] & 0xF) << 8) | d[7]
        return self.unpack_fields(p, v, kp, kd, t)

    def special_frame(self, motor_id: int, last_byte: int) -> can.Message:
        """``FF FF FF FF FF FF FF <last_byte>`` to the motor (FC enter, FD exit, FE zero)."""
        return self._message(_check_motor_id(motor_id), _SPECIAL + bytes((last_byte,)))

    def enable_frames(self, motor_id: int) -> list[can.Message]:
        """Zero command first (the firmware remembers its last command), then enter (FC)."""
        return [
            self.encode_command(motor_id, ZERO_COMMAND),
            self.special_frame(motor_id, LEGACY_ENTER),
        ]

    def disable_frames(self, motor_id: int) -> list[can.Message]:
        """Zero command, then exit motor mode (FD)."""
        return [
            self.encode_command(motor_id, ZERO_COMMAND),
            self.special_frame(motor_id, LEGACY_EXIT),
        ]

    def zero_frame(self, motor_id: int, permanent: bool = False) -> can.Message:
        """FE: the present position becomes zero (control pauses about 0.5 s)."""
        return self.special_frame(motor_id, LEGACY_ZERO)

    def reply_motor_id(self, msg: can.Message) -> int | None:
        """Replies come on standard ID 0 with the motor ID in D0 (DLC 6 on older firmware)."""
        if msg.is_extended_id or msg.arbitration_id != 0 or msg.dlc not in (6, 8):
            return None
        return int(msg.data[0])

    def decode_reply(self, msg: can.Message) -> MotorReply | None:
        """D0 id, D1-2 p, D3-4 v (12 bits), D4-5 torque (12 bits), D6 °C (raw), D7 error."""
        motor_id = self.reply_motor_id(msg)
        if motor_id is None or msg.is_error_frame:
            return None
        d, r = msg.data, self.ranges
        p = (d[1] << 8) | d[2]
        v = (d[3] << 4) | (d[4] >> 4)
        t = ((d[4] & 0xF) << 8) | d[5]
        temperature: float | None = None
        error: int | None = None
        if msg.dlc == 8:
            # The raw byte is taken as °C (TCC); CubeMars support once said "minus 40" [conflict].
            temperature, error = float(d[6]), int(d[7])
        return MotorReply(
            motor_id=motor_id,
            position_rad=uint_to_float(p, -r.p_max_rad, r.p_max_rad, P_BITS),
            velocity_rad_s=uint_to_float(v, -r.v_max_rad_s, r.v_max_rad_s, V_BITS),
            torque_nm=uint_to_float(t, -r.t_max_nm, r.t_max_nm, T_BITS),
            temperature_c=temperature,
            error=error,
            error_name=self.error_name(error) if error is not None else None,
        )

    def encode_reply(self, reply: MotorReply) -> can.Message:
        """The 8-byte legacy reply on ID 0."""
        r = self.ranges
        p = float_to_uint(reply.position_rad, -r.p_max_rad, r.p_max_rad, P_BITS)
        v = float_to_uint(reply.velocity_rad_s, -r.v_max_rad_s, r.v_max_rad_s, V_BITS)
        t = float_to_uint(reply.torque_nm or 0.0, -r.t_max_nm, r.t_max_nm, T_BITS)
        temp = min(max(int(reply.temperature_c or 0.0), 0), 255)
        data = bytes(
            (
                _check_motor_id(reply.motor_id),
                p >> 8,
                p & 0xFF,
                v >> 4,
                ((v & 0xF) << 4) | (t >> 8),
                t & 0xFF,
                temp,
                (reply.error or 0) & 0xFF,
            )
        )
        return self._message(0, data)

    def _classify(self, msg: can.Message) -> tuple[str, int | None, dict[str, Any]]:
        if msg.is_extended_id or msg.dlc != 8 or not 1 <= msg.arbitration_id <= 0xFF:
            return "unknown", None, {}
        data = bytes(msg.data)
        if data[:7] == _SPECIAL and data[7] in (LEGACY_ENTER, LEGACY_EXIT, LEGACY_ZERO):
            kind = {LEGACY_ENTER: "enter", LEGACY_EXIT: "exit", LEGACY_ZERO: "zero"}[data[7]]
            return kind, msg.arbitration_id, {}
        return "command", msg.arbitration_id, self.decode_command(data).as_dict()


class V3MitCodec(MitCodec):
    """V3.0 firmware "force control (MIT)": extended IDs ``(mode << 8) | id``, MIT = mode 8."""

    protocol = MIT_V3
    is_extended_id = True
    error_enum = V3Error

    @staticmethod
    def frame_id(mode: int, motor_id: int) -> int:
        """29-bit ID of a V3 frame: ``(mode << 8) | driver_id``."""
        return (mode << 8) | _check_motor_id(motor_id)

    def encode_command(self, motor_id: int, cmd: MitCommand) -> can.Message:
        """D0 kp[11:4], D1 kp[3:0]|kd[11:8], D2 kd, D3-4 p, D5 v[11:4], D6 v[3:0]|t[11:8], D7 t."""
        p, v, kp, kd, t = self.pack_fields(cmd)
        data = bytes(
            (
                kp >> 4,
                ((kp & 0xF) << 4) | (kd >> 8),
                kd & 0xFF,
                p >> 8,
                p & 0xFF,
                v >> 4,
                ((v & 0xF) << 4) | (t >> 8),
                t & 0xFF,
            )
        )
        return self._message(self.frame_id(V3_MODE_MIT, motor_id), data)

    def decode_command(self, data: bytes | bytearray) -> MitCommand:
        """Inverse of :meth:`encode_command` on the payload."""
        d = data
        kp = (d[0] << 4) | (d[1] >> 4)
        kd = ((d[1] & 0xF) << 8) | d[2]
        p = (d[3] << 8) | d[4]
        v = (d[5] << 4) | (d[6] >> 4)
        t = ((d[6] & 0xF) << 8) | d[7]
        return self.unpack_fields(p, v, kp, kd, t)

    def enable_frames(self, motor_id: int) -> list[can.Message]:
        """V3 has no enter frame: the all-zero MIT frame enables, pings and gets one reply."""
        return [self.encode_command(motor_id, ZERO_COMMAND)]

    def disable_frames(self, motor_id: int) -> list[can.Message]:
        """V3's only "off" is the zero-torque frame: the joint goes limp (drops a gravity load)."""
        return [self.encode_command(motor_id, ZERO_COMMAND)]

    def zero_frame(self, motor_id: int, permanent: bool = False) -> can.Message:
        """Set origin, mode 5: one byte, 0 temporary (lost at power-off), 1 permanent (flash)."""
        return self._message(
            self.frame_id(V3_MODE_ORIGIN, motor_id), bytes((1 if permanent else 0,))
        )

    def reply_motor_id(self, msg: can.Message) -> int | None:
        """Replies come on extended ID ``0x2900 | id``, DLC 8."""
        if not msg.is_extended_id or msg.dlc != 8 or (msg.arbitration_id >> 8) != V3_MODE_REPLY:
            return None
        return msg.arbitration_id & 0xFF

    def erpm_to_rad_s(self, erpm: float) -> float:
        """Output-shaft rad/s from rotor electrical RPM: / (pole pairs x gear) x 2π/60.

        The sources disagree (EP divides by pole pairs x gear, BH by pole pairs only); the
        manual calls the field rotor electrical speed, so the AK60-6 (14 pole pairs, 6:1)
        gives rad/s = ERPM x 2π / (60 x 84).
        """
        r = self.ranges
        return erpm * 2.0 * math.pi / (60.0 * r.pole_pairs * r.gear_ratio)

    def rad_s_to_erpm(self, velocity_rad_s: float) -> float:
        """Inverse of :meth:`erpm_to_rad_s`."""
        r = self.ranges
        return velocity_rad_s * 60.0 * r.pole_pairs * r.gear_ratio / (2.0 * math.pi)

    def decode_reply(self, msg: can.Message) -> MotorReply | None:
        """Big-endian: int16 position x0.1° (output shaft), int16 x10 ERPM, int16 x0.01 A,
        int8 driver-board °C, uint8 error."""
        motor_id = self.reply_motor_id(msg)
        if motor_id is None or msg.is_error_frame:
            return None
        d = bytes(msg.data)
        pos_raw = int.from_bytes(d[0:2], "big", signed=True)
        spd_raw = int.from_bytes(d[2:4], "big", signed=True)
        cur_raw = int.from_bytes(d[4:6], "big", signed=True)
        temp = int.from_bytes(d[6:7], "big", signed=True)
        error = d[7]
        return MotorReply(
            motor_id=motor_id,
            position_rad=math.radians(pos_raw * 0.1),
            velocity_rad_s=self.erpm_to_rad_s(spd_raw * 10.0),
            current_a=cur_raw * 0.01,
            temperature_c=float(temp),
            error=error,
            error_name=self.error_name(error),
        )

    def encode_reply(self, reply: MotorReply) -> can.Message:
        """The status frame a V3 motor sends (fields truncated to their integer units)."""

        def int16(x: float) -> bytes:
            return min(max(int(x), -32768), 32767).to_bytes(2, "big", signed=True)

        data = (
            int16(math.degrees(reply.position_rad) * 10.0)
            + int16(self.rad_s_to_erpm(reply.velocity_rad_s) / 10.0)
            + int16((reply.current_a or 0.0) * 100.0)
            + min(max(int(reply.temperature_c or 0.0), -128), 127).to_bytes(1, "big", signed=True)
            + bytes(((reply.error or 0) & 0xFF,))
        )
        return self._message(self.frame_id(V3_MODE_REPLY, reply.motor_id), data)

    def _classify(self, msg: can.Message) -> tuple[str, int | None, dict[str, Any]]:
        if not msg.is_extended_id:
            return "unknown", None, {}
        mode, motor_id = msg.arbitration_id >> 8, msg.arbitration_id & 0xFF
        if mode == V3_MODE_MIT and msg.dlc == 8:
            return "command", motor_id, self.decode_command(bytes(msg.data)).as_dict()
        if mode == V3_MODE_ORIGIN and msg.dlc >= 1:
            kind = {0: "temporary", 1: "permanent"}.get(msg.data[0], f"unknown_{msg.data[0]}")
            return "origin", motor_id, {"origin": kind}
        return "unknown", motor_id if 0 < mode < 0x40 else None, {"mode": mode}


def codec_for(protocol: str, ranges: MitRanges | None = None) -> MitCodec:
    """The codec of a protocol name (``mit-v3`` or ``mit-legacy``)."""
    check_protocol(protocol)
    cls: type[MitCodec] = V3MitCodec if protocol == MIT_V3 else LegacyMitCodec
    return cls(ranges)


def decode_frame(
    msg: can.Message, protocol: str = MIT_V3, ranges: MitRanges | None = None
) -> DecodedFrame:
    """What a frame means under ``protocol`` (for ``benchrig can decode`` and the recorder)."""
    return codec_for(protocol, ranges).decode(msg)
