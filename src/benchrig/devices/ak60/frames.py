"""Classify any CAN frame under an MIT variant before a single field of it is read.

Every frame a driver, a twin or ``benchrig can decode`` receives passes here first. Remote,
error and FD frames, a DLC that disagrees with the payload or with the layout, ids the variant
does not use and V3 modes it does not know are named (the *reason*) and never decoded; only a
frame whose id, flags and length are what the variant sends reaches a field decoder. The
classifiers read nothing but the frame's id, flags, DLC and payload length, so they cannot
raise on bus input.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Protocol

# ---- kinds ----------------------------------------------------------------------------------
REPLY: Final = "reply"
COMMAND: Final = "command"
ENTER: Final = "enter"
EXIT: Final = "exit"
ZERO: Final = "zero"
ORIGIN: Final = "origin"
SERVO: Final = "servo"
#: Kinds of frames that are ignored, never decoded.
REMOTE: Final = "remote"
ERROR: Final = "error"
MALFORMED: Final = "malformed"
UNKNOWN: Final = "unknown"

#: Every kind a frame can be classified as.
FRAME_KINDS: tuple[str, ...] = (
    COMMAND,
    REPLY,
    ENTER,
    EXIT,
    ZERO,
    ORIGIN,
    SERVO,
    REMOTE,
    ERROR,
    MALFORMED,
    UNKNOWN,
)
#: Well-formed kinds that command a motor: one that benchrig did not send is a foreign command.
COMMAND_KINDS: frozenset[str] = frozenset({COMMAND, ENTER, EXIT, ZERO, ORIGIN, SERVO})

# ---- reasons a frame is ignored ---------------------------------------------------------------
R_REMOTE: Final = "remote"
R_ERROR_FRAME: Final = "error_frame"
R_FD_FRAME: Final = "fd_frame"
R_WRONG_LENGTH: Final = "wrong_length"
R_UNKNOWN_ID: Final = "unknown_id"
R_UNKNOWN_MODE: Final = "unknown_mode"
#: Every reason, in the order they are checked.
IGNORE_REASONS: tuple[str, ...] = (
    R_ERROR_FRAME,
    R_REMOTE,
    R_FD_FRAME,
    R_WRONG_LENGTH,
    R_UNKNOWN_ID,
    R_UNKNOWN_MODE,
)
_KIND_OF_REASON: dict[str, str] = {
    R_ERROR_FRAME: ERROR,
    R_REMOTE: REMOTE,
    R_FD_FRAME: MALFORMED,
    R_WRONG_LENGTH: MALFORMED,
    R_UNKNOWN_ID: UNKNOWN,
    R_UNKNOWN_MODE: UNKNOWN,
}

# ---- V3 ids: (mode << 8) | driver id ----------------------------------------------------------
V3_MODE_DUTY, V3_MODE_CURRENT, V3_MODE_BRAKE, V3_MODE_RPM, V3_MODE_POSITION = 0, 1, 2, 3, 4
V3_MODE_ORIGIN, V3_MODE_POSITION_SPEED, V3_MODE_MIT, V3_MODE_REPLY = 5, 6, 8, 0x29
#: Servo modes of the V3 firmware (manual V3.0.1 §4.1), by mode number.
V3_SERVO_MODES: dict[int, str] = {
    V3_MODE_DUTY: "duty",
    V3_MODE_CURRENT: "current",
    V3_MODE_BRAKE: "current_brake",
    V3_MODE_RPM: "rpm",
    V3_MODE_POSITION: "position",
    V3_MODE_POSITION_SPEED: "position_speed",
}
#: Payload length per V3 mode: exact for MIT, the reply and position-speed (8 bytes); at least
#: the int32 (4 bytes) of the other servo modes and the one byte of set-origin, since a firmware
#: reading the first bytes would act on a longer frame too.
_V3_EXACT: dict[int, int] = {V3_MODE_MIT: 8, V3_MODE_REPLY: 8, V3_MODE_POSITION_SPEED: 8}
_V3_MINIMUM: dict[int, int] = {
    V3_MODE_DUTY: 4,
    V3_MODE_CURRENT: 4,
    V3_MODE_BRAKE: 4,
    V3_MODE_RPM: 4,
    V3_MODE_POSITION: 4,
    V3_MODE_ORIGIN: 1,
}
_V3_KIND: dict[int, str] = {V3_MODE_MIT: COMMAND, V3_MODE_REPLY: REPLY, V3_MODE_ORIGIN: ORIGIN}

# ---- legacy ids ---------------------------------------------------------------------------------
LEGACY_REPLY_ID: Final = 0
LEGACY_SPECIAL_PREFIX: Final = bytes([0xFF] * 7)
LEGACY_ENTER, LEGACY_EXIT, LEGACY_ZERO = 0xFC, 0xFD, 0xFE
_LEGACY_SPECIALS: dict[int, str] = {LEGACY_ENTER: ENTER, LEGACY_EXIT: EXIT, LEGACY_ZERO: ZERO}
_LEGACY_REPLY_LENGTHS: tuple[int, ...] = (6, 8)  # older firmware sends no °C/error bytes


class FrameLike(Protocol):
    """What the classifiers read of a ``can.Message``."""

    @property
    def arbitration_id(self) -> int: ...
    @property
    def is_extended_id(self) -> bool: ...
    @property
    def is_remote_frame(self) -> bool: ...
    @property
    def is_error_frame(self) -> bool: ...
    @property
    def is_fd(self) -> bool: ...
    @property
    def dlc(self) -> int: ...
    @property
    def data(self) -> bytes | bytearray: ...


@dataclass(frozen=True, slots=True)
class FrameClass:
    """What a frame is under one variant: its kind, the motor it names, and, for a frame that
    must not be decoded, the reason (``remote``, ``wrong_length``, ...)."""

    kind: str
    motor_id: int | None
    reason: str | None = None
    mode: int | None = None  # V3: the mode in the id (id >> 8)

    @property
    def well_formed(self) -> bool:
        """True when the frame may be decoded."""
        return self.reason is None

    @property
    def commands_motor(self) -> bool:
        """A well-formed frame that tells ``motor_id`` what to do (MIT, servo, special)."""
        return self.reason is None and self.kind in COMMAND_KINDS


def _ignored(reason: str, motor_id: int | None = None, mode: int | None = None) -> FrameClass:
    return FrameClass(_KIND_OF_REASON[reason], motor_id, reason, mode)


def _flags(msg: FrameLike) -> str | None:
    """The reason a frame's flags or DLC rule it out whatever its id, if any."""
    if msg.is_error_frame:
        return R_ERROR_FRAME
    if msg.is_remote_frame:
        return R_REMOTE
    if msg.is_fd:
        return R_FD_FRAME  # the AK60-6 speaks classic CAN only
    if not 0 <= msg.dlc <= 8 or len(msg.data) != msg.dlc:
        return R_WRONG_LENGTH  # e.g. DLC 8 with 3 bytes: no wire carries that frame
    return None


def classify_v3(msg: FrameLike) -> FrameClass:
    """Classify a frame under V3: 29-bit ids ``(mode << 8) | id``, MIT = 8, reply = 0x29."""
    flag = _flags(msg)
    if flag == R_ERROR_FRAME:
        return _ignored(flag)
    if not msg.is_extended_id:
        return _ignored(flag or R_UNKNOWN_ID)
    mode, motor_id = msg.arbitration_id >> 8, msg.arbitration_id & 0xFF
    known = mode in _V3_KIND or mode in V3_SERVO_MODES
    if not known:
        return _ignored(flag or R_UNKNOWN_MODE, None, mode)
    if motor_id == 0:
        return _ignored(flag or R_UNKNOWN_ID, None, mode)
    if flag is not None:
        return _ignored(flag, motor_id, mode)
    length = len(msg.data)
    exact, minimum = _V3_EXACT.get(mode), _V3_MINIMUM.get(mode, 0)
    if (exact is not None and length != exact) or length < minimum:
        return _ignored(R_WRONG_LENGTH, motor_id, mode)
    return FrameClass(_V3_KIND.get(mode, SERVO), motor_id, None, mode)


def classify_legacy(msg: FrameLike) -> FrameClass:
    """Classify a frame under legacy MIT: 11-bit ids, commands and FC/FD/FE on the motor's id
    (8 bytes), replies on id 0 (6 or 8 bytes, the motor's id in the first)."""
    flag = _flags(msg)
    if flag == R_ERROR_FRAME:
        return _ignored(flag)
    arbitration_id = msg.arbitration_id
    if msg.is_extended_id or arbitration_id > 0xFF:
        return _ignored(flag or R_UNKNOWN_ID)
    if arbitration_id == LEGACY_REPLY_ID:
        if flag is not None:
            return _ignored(flag)
        data = msg.data
        if len(data) not in _LEGACY_REPLY_LENGTHS:
            return _ignored(R_WRONG_LENGTH)
        if data[0] == 0:
            return _ignored(R_UNKNOWN_ID)
        return FrameClass(REPLY, int(data[0]))
    if flag is not None:
        return _ignored(flag, arbitration_id)
    data = bytes(msg.data)
    if len(data) != 8:
        return _ignored(R_WRONG_LENGTH, arbitration_id)
    if data[:7] == LEGACY_SPECIAL_PREFIX and data[7] in _LEGACY_SPECIALS:
        return FrameClass(_LEGACY_SPECIALS[data[7]], arbitration_id)
    return FrameClass(COMMAND, arbitration_id)


def describe_frame(msg: FrameLike) -> str:
    """One line naming a frame as candump would show it: ``0x00000568 [1] 00`` (ext, RTR ...)."""
    width = 8 if msg.is_extended_id else 3
    flags = [
        name
        for name, on in (
            ("remote", msg.is_remote_frame),
            ("error", msg.is_error_frame),
            ("fd", msg.is_fd),
        )
        if on
    ]
    data = bytes(msg.data).hex(" ") if len(msg.data) else "(no data)"
    extra = f" ({', '.join(flags)})" if flags else ""
    return f"0x{msg.arbitration_id:0{width}X} [{msg.dlc}] {data}{extra}"
