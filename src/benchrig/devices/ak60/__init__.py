"""CubeMars AK60-6 in MIT mode: ranges table, both codecs, error names and the motor driver."""

from benchrig.devices.ak60.codec import (
    FRAME_KINDS,
    ZERO_COMMAND,
    DecodedFrame,
    LegacyMitCodec,
    MitCodec,
    MitCommand,
    MotorReply,
    V3MitCodec,
    codec_for,
    decode_frame,
)
from benchrig.devices.ak60.errors import LegacyError, V3Error
from benchrig.devices.ak60.motor import (
    DEFAULT_TORQUE_CONSTANT_NM_PER_A,
    Ak60Motor,
    MotorCommand,
    MotorLimits,
    MotorState,
)
from benchrig.devices.ak60.packing import float_to_uint, quantum, uint_to_float
from benchrig.devices.ak60.ranges import (
    DEFAULT_MODEL,
    DEFAULT_PROTOCOL,
    MIT_LEGACY,
    MIT_V3,
    MOTOR_RANGES,
    PROTOCOLS,
    MitRanges,
    check_protocol,
    ranges_for,
)

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_PROTOCOL",
    "DEFAULT_TORQUE_CONSTANT_NM_PER_A",
    "FRAME_KINDS",
    "MIT_LEGACY",
    "MIT_V3",
    "MOTOR_RANGES",
    "PROTOCOLS",
    "ZERO_COMMAND",
    "Ak60Motor",
    "DecodedFrame",
    "LegacyError",
    "LegacyMitCodec",
    "MitCodec",
    "MitCommand",
    "MitRanges",
    "MotorCommand",
    "MotorLimits",
    "MotorReply",
    "MotorState",
    "V3Error",
    "V3MitCodec",
    "check_protocol",
    "codec_for",
    "decode_frame",
    "float_to_uint",
    "quantum",
    "ranges_for",
    "uint_to_float",
]
