"""CAN frame codecs of the AK60-6 MIT modes: V3.0 (``mit-v3``) and legacy V1/V2 (``mit-legacy``).

The two are incompatible: V3 uses 29-bit IDs ``(mode << 8) | id``, a Kp-first command and an
int16 status reply on ``0x2900 | id``; legacy uses 11-bit IDs, FC/FD/FE special frames and a
bit-packed reply on ID 0 whose first byte is the motor ID. Every frame sets ``is_extended_id``.
"""

from __future__ import annotations

import math
import struct
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, ClassVar

import can

from benchrig.devices.ak60.errors import LegacyError, V3Error, error_name
from benchrig.devices.ak60.frames import (
    COMMAND,
    LEGACY_ENTER,
    LEGACY_EXIT,
    LEGACY_REPLY_ID,
    LEGACY_SPECIAL_PREFIX,
    LEGACY_ZERO,
    ORIGIN,
    R_UNKNOWN_MODE,
    REPLY,
    SERVO,
    V3_MODE_BRAKE,
    V3_MODE_CURRENT,
    V3_MODE_DUTY,
    V3_MODE_MIT,
    V3_MODE_ORIGIN,
    V3_MODE_POSITION,
    V3_MODE_POSITION_SPEED,
    V3_MODE_REPLY,
    V3_MODE_RPM,
    V3_SERVO_MODES,
    FrameClass,
    classify_legacy,
    classify_v3,
)
from benchrig.devices.ak60.packing import (
    FieldSpec,
    field_spec,
    float_to_uint,
    pack_codes,
    quantum,
    uint_to_float,
)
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
#: A V3 status reply: int16 position, int16 speed, int16 current, int8 temperature, uint8 error.
_V3_REPLY = struct.Struct(">hhhbB")
MIT_PAYLOAD_BYTES = 8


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
    """What one CAN frame means under a protocol: kind, motor and the fields it carries.

    A frame that must not be decoded (remote, error, wrong length, unknown id or mode) has no
    fields and a ``reason``; a remote frame keeps its DLC (it has no data to show it by).
    """

    kind: str
    motor_id: int | None
    arbitration_id: int
    is_extended_id: bool
    timestamp: float
    data_hex: str
    fields: dict[str, Any] = field(default_factory=dict)
    dlc: int = 0
    reason: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """Flat JSON-ready mapping: identity of the frame, then its fields (and the reason a
        frame was not decoded)."""
        out: dict[str, Any] = {
            "timestamp": self.timestamp,
            "arbitration_id": self.arbitration_id,
            "is_extended_id": self.is_extended_id,
            "kind": self.kind,
            "motor_id": self.motor_id,
            "dlc": self.dlc,
            "data_hex": self.data_hex,
        }
        if self.reason is not None:
            out["reason"] = self.reason
        out.update(self.fields)
        return out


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
    """Packs commands and special frames, unpacks replies, and names any frame of one variant.

    Every frame is classified (:meth:`classify`) before a field is read: the decoders cannot
    raise on bus input, whatever its id, flags or length.
    """

    protocol: ClassVar[str]
    is_extended_id: ClassVar[bool]
    error_enum: ClassVar[type[IntEnum]]

    def __init__(self, ranges: MitRanges | None = None) -> None:
        self.ranges = ranges if ranges is not None else ranges_for(DEFAULT_MODEL, self.protocol)
        self._specs: tuple[FieldSpec, ...] = ()
        self._specs_of: MitRanges | None = None  # the ranges ``_specs`` were computed for
        self._error_names: dict[int, str] = {}

    # ---- fields -------------------------------------------------------------------------
    def pack_fields(self, cmd: MitCommand) -> tuple[int, int, int, int, int]:
        """(p, v, kp, kd, t) codes of a command, each clamped into its field."""
        specs = self._specs if self._specs_of is self.ranges else self._field_specs()
        p, v, kp, kd, t = pack_codes(
            (cmd.position_rad, cmd.velocity_rad_s, cmd.kp, cmd.kd, cmd.torque_nm), specs
        )
        return p, v, kp, kd, t

    def _field_specs(self) -> tuple[FieldSpec, ...]:
        """The command fields' packing constants for the present ranges (kept until the
        ranges object is replaced: it is frozen)."""
        r = self.ranges
        self._specs = (
            field_spec(-r.p_max_rad, r.p_max_rad, P_BITS),
            field_spec(-r.v_max_rad_s, r.v_max_rad_s, V_BITS),
            field_spec(0.0, r.kp_max, KP_BITS),
            field_spec(0.0, r.kd_max, KD_BITS),
            field_spec(-r.t_max_nm, r.t_max_nm, T_BITS),
        )
        self._specs_of = r
        return self._specs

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
        """Name of a reply error code in this variant (looked up once per code)."""
        name = self._error_names.get(code)
        if name is None:
            name = self._error_names.setdefault(code, error_name(self.error_enum, code))
        return name

    def _message(self, arbitration_id: int, data: bytes | bytearray) -> can.Message:
        return can.Message(
            arbitration_id=arbitration_id,
            is_extended_id=self.is_extended_id,
            data=bytes(data),
            dlc=len(data),
        )

    def is_safe_sequence(self, motor_id: int, frames: list[can.Message]) -> bool:
        """True when ``frames`` (the last ones sent to a motor, oldest first) end with this
        variant's safe sequence (:meth:`disable_frames`): zero torque (V3), zero then exit
        (legacy)."""
        safe = self.disable_frames(motor_id)
        if len(frames) < len(safe):
            return False
        tail = frames[len(frames) - len(safe) :]
        return all(
            (a.arbitration_id, a.is_extended_id, bytes(a.data), a.is_remote_frame)
            == (b.arbitration_id, b.is_extended_id, bytes(b.data), False)
            for a, b in zip(tail, safe, strict=True)
        )

    @staticmethod
    def _check_payload(data: bytes | bytearray) -> bytes:
        if len(data) != MIT_PAYLOAD_BYTES:
            raise ValueError(f"a MIT command payload has 8 bytes, got {len(data)}")
        return bytes(data)

    # ---- variant-specific ---------------------------------------------------------------
    @staticmethod
    @abstractmethod
    def classify(msg: can.Message) -> FrameClass:
        """What a frame is under this variant, read from its id, flags and length only."""

    @abstractmethod
    def encode_command(self, motor_id: int, cmd: MitCommand) -> can.Message:
        """The MIT command frame to ``motor_id``."""

    @abstractmethod
    def decode_command(self, data: bytes | bytearray) -> MitCommand:
        """The command an 8-byte MIT payload carries (``ValueError`` for another length)."""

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
    def _unpack_reply(self, data: bytes, motor_id: int) -> MotorReply:
        """The fields of a reply the classifier accepted (its payload length is right)."""

    @abstractmethod
    def encode_reply(self, reply: MotorReply) -> can.Message:
        """The frame a motor sends for this state (used by the twins)."""

    def _fields(self, msg: can.Message, frame: FrameClass) -> dict[str, Any]:
        """The fields of a well-formed frame that is neither a reply nor a MIT command."""
        return {}

    # ---- decoding, after classification -------------------------------------------------
    def reply_motor_id(self, msg: can.Message) -> int | None:
        """The motor a frame is a well-formed status reply from, or None."""
        frame = self.classify(msg)
        return frame.motor_id if frame.kind == REPLY and frame.well_formed else None

    def decode_reply(self, msg: can.Message, frame: FrameClass | None = None) -> MotorReply | None:
        """The status reply a frame carries, or None when it is no well-formed reply of this
        variant (``frame``: its classification, when the caller has it)."""
        frame = frame if frame is not None else self.classify(msg)
        if frame.kind != REPLY or not frame.well_formed or frame.motor_id is None:
            return None
        return self._unpack_reply(bytes(msg.data), frame.motor_id)

    def decode(self, msg: can.Message, frame: FrameClass | None = None) -> DecodedFrame:
        """What any frame on the bus means under this variant; fields only for a well-formed
        frame, the reason for any other (remote, error, malformed, unknown)."""
        frame = frame if frame is not None else self.classify(msg)
        fields_: dict[str, Any] = {}
        if frame.well_formed:
            if frame.kind == REPLY:
                reply = self.decode_reply(msg, frame)
                fields_ = _reply_fields(reply) if reply is not None else {}
            elif frame.kind == COMMAND:
                fields_ = self.decode_command(bytes(msg.data)).as_dict()
            else:
                fields_ = self._fields(msg, frame)
        elif frame.reason == R_UNKNOWN_MODE:
            fields_ = {"mode": frame.mode}
        return DecodedFrame(
            kind=frame.kind,
            motor_id=frame.motor_id,
            arbitration_id=msg.arbitration_id,
            is_extended_id=msg.is_extended_id,
            timestamp=msg.timestamp,
            data_hex=bytes(msg.data).hex(),
            fields=fields_,
            dlc=msg.dlc,
            reason=frame.reason,
        )


class LegacyMitCodec(MitCodec):
    """Legacy MIT (V1/V2 firmware): standard IDs, p16|v12|kp12|kd12|t12, FC/FD/FE specials."""

    protocol = MIT_LEGACY
    is_extended_id = False
    error_enum = LegacyError
    classify = staticmethod(classify_legacy)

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
        d = self._check_payload(data)
        p = (d[0] << 8) | d[1]
        v = (d[2] << 4) | (d[3] >> 4)
        kp = ((d[3] & 0xF) << 8) | d[4]
        kd = (d[5] << 4) | (d[6] >> 4)
        t = ((d[6] & 0xF) << 8) | d[7]
        return self.unpack_fields(p, v, kp, kd, t)

    def special_frame(self, motor_id: int, last_byte: int) -> can.Message:
        """``FF FF FF FF FF FF FF <last_byte>`` to the motor (FC enter, FD exit, FE zero)."""
        return self._message(_check_motor_id(motor_id), LEGACY_SPECIAL_PREFIX + bytes((last_byte,)))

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

    def _unpack_reply(self, data: bytes, motor_id: int) -> MotorReply:
        """D0 id, D1-2 p, D3-4 v (12 bits), D4-5 torque (12 bits), D6 °C (raw), D7 error;
        DLC 6 (older firmware) has no temperature or error byte."""
        d, r = data, self.ranges
        p = (d[1] << 8) | d[2]
        v = (d[3] << 4) | (d[4] >> 4)
        t = ((d[4] & 0xF) << 8) | d[5]
        temperature: float | None = None
        error: int | None = None
        if len(d) == 8:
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
        return self._message(LEGACY_REPLY_ID, data)


#: V3 servo payloads (manual V3.0.1 §4.1): big-endian int32 and its scale to the field's unit.
_V3_SERVO_FIELD: dict[int, tuple[str, float]] = {
    V3_MODE_DUTY: ("duty", 1e-5),
    V3_MODE_CURRENT: ("current_a", 1e-3),
    V3_MODE_BRAKE: ("brake_current_a", 1e-3),
    V3_MODE_RPM: ("erpm", 1.0),
    V3_MODE_POSITION: ("position_rad", math.radians(1e-4)),
    V3_MODE_POSITION_SPEED: ("position_rad", math.radians(1e-4)),
}


class V3MitCodec(MitCodec):
    """V3.0 firmware "force control (MIT)": extended IDs ``(mode << 8) | id``, MIT = mode 8."""

    protocol = MIT_V3
    is_extended_id = True
    error_enum = V3Error
    classify = staticmethod(classify_v3)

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
        d = self._check_payload(data)
        kp = (d[0] << 4) | (d[1] >> 4)
        kd = ((d[1] & 0xF) << 8) | d[2]
        p = (d[3] << 8) | d[4]
        v = (d[5] << 4) | (d[6] >> 4)
        t = ((d[6] & 0xF) << 8) | d[7]
        return self.unpack_fields(p, v, kp, kd, t)

    def enable_frames(self, motor_id: int) -> list[can.Message]:
        """V3 has no enter frame: the zero-torque MIT frame (kp = kd = v = t = 0, position code
        at mid-scale: ``00 00 00 7F FF 7F F7 FF``) enables, pings and gets one reply."""
        return [self.encode_command(motor_id, ZERO_COMMAND)]

    def disable_frames(self, motor_id: int) -> list[can.Message]:
        """V3's only "off" is the zero-torque frame ``00 00 00 7F FF 7F F7 FF`` (an all-zero
        payload would command -12 N·m): the joint goes limp and drops a gravity load."""
        return [self.encode_command(motor_id, ZERO_COMMAND)]

    def zero_frame(self, motor_id: int, permanent: bool = False) -> can.Message:
        """Set origin, mode 5: one byte, 0 temporary (lost at power-off), 1 permanent (flash)."""
        return self._message(
            self.frame_id(V3_MODE_ORIGIN, motor_id), bytes((1 if permanent else 0,))
        )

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

    def _unpack_reply(self, data: bytes, motor_id: int) -> MotorReply:
        """Big-endian: int16 position x0.1° (output shaft), int16 x10 ERPM, int16 x0.01 A,
        int8 driver-board °C, uint8 error."""
        pos_raw, spd_raw, cur_raw, temp, error = _V3_REPLY.unpack_from(data)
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

    def _fields(self, msg: can.Message, frame: FrameClass) -> dict[str, Any]:
        """Set-origin: which origin; servo modes: the mode and its set-point in SI units."""
        data = bytes(msg.data)
        if frame.kind == ORIGIN:
            return {"origin": {0: "temporary", 1: "permanent"}.get(data[0], f"unknown_{data[0]}")}
        if frame.kind != SERVO or frame.mode is None:
            return {}
        out: dict[str, Any] = {"mode": frame.mode, "servo_mode": V3_SERVO_MODES[frame.mode]}
        name, scale = _V3_SERVO_FIELD[frame.mode]
        out[name] = int.from_bytes(data[0:4], "big", signed=True) * scale
        if frame.mode == V3_MODE_RPM:
            out["velocity_rad_s"] = self.erpm_to_rad_s(out["erpm"])
        if frame.mode == V3_MODE_POSITION_SPEED:
            out["velocity_rad_s"] = self.erpm_to_rad_s(
                int.from_bytes(data[4:6], "big", signed=True) * 10.0
            )
        return out


def codec_for(protocol: str, ranges: MitRanges | None = None) -> MitCodec:
    """The codec of a protocol name (``mit-v3`` or ``mit-legacy``)."""
    check_protocol(protocol)
    cls: type[MitCodec] = V3MitCodec if protocol == MIT_V3 else LegacyMitCodec
    return cls(ranges)


class MotorCodecs:
    """Decode a bus of several motors, each with its firmware's own ranges: a frame is
    classified (by id, flags and length: the ranges play no part), then decoded by the codec of
    the motor it names; other frames, and motors without ranges of their own, by ``default``."""

    def __init__(
        self,
        protocol: str,
        by_motor: Mapping[int, MitRanges] | None = None,
        default: MitRanges | None = None,
    ) -> None:
        self.default = codec_for(protocol, default)
        self._by_motor = {motor: codec_for(protocol, r) for motor, r in (by_motor or {}).items()}

    def codec(self, motor_id: int | None) -> MitCodec:
        """The codec of one motor (the default one for None or a motor not named)."""
        return self._by_motor.get(motor_id, self.default) if motor_id is not None else self.default

    def decode(self, msg: can.Message) -> DecodedFrame:
        """What ``msg`` means, its fields scaled by its motor's ranges."""
        frame = self.default.classify(msg)
        return self.codec(frame.motor_id).decode(msg, frame)


def decode_frame(
    msg: can.Message, protocol: str = MIT_V3, ranges: MitRanges | None = None
) -> DecodedFrame:
    """What a frame means under ``protocol`` (for ``benchrig can decode`` and the recorder)."""
    return codec_for(protocol, ranges).decode(msg)
