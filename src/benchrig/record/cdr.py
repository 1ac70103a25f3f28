"""CDR message encoding (ROS 2, MCAP ``cdr`` with a ``ros2msg`` schema): layouts and encoders.

A payload is XCDR1 little endian as the MCAP registry describes it: the 4-byte encapsulation
header ``00 01 00 00``, then each field in order, aligned to its own size counted from the end
of the header. A ``string`` is a uint32 length (counting its NUL), the UTF-8 bytes and the NUL;
a ``uint8[]`` is a uint32 count and the bytes. benchrig's schemas put every fixed-size field
before the variable ones, so the fixed fields sit at the same offsets in every message and a
reader takes a whole chunk of them at once (``cdr_tables``). Standard library only: the
recorder imports this, not numpy.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"
#: Plain CDR, little endian (XCDR1 ``CDR_LE``), no options.
ENCAPSULATION = b"\x00\x01\x00\x00"

#: ros2msg primitive -> (struct format, size); struct formats are also numpy's type codes.
PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("?", 1),
    "byte": ("B", 1),
    "uint8": ("B", 1),
    "int8": ("b", 1),
    "uint16": ("H", 2),
    "int16": ("h", 2),
    "uint32": ("I", 4),
    "int32": ("i", 4),
    "uint64": ("Q", 8),
    "int64": ("q", 8),
    "float32": ("f", 4),
    "float64": ("d", 8),
}
STRING = "string"
BYTES = "uint8[]"
VARIABLE = (STRING, BYTES, "byte[]")


class UnsupportedSchema(ValueError):
    """A ros2msg schema outside the flat subset benchrig reads column-wise."""


@dataclass(frozen=True)
class CdrField:
    """One field of a flat ros2msg schema; ``offset`` is from the end of the header (fixed
    fields only, -1 for the variable ones)."""

    name: str
    kind: str
    offset: int = -1

    @property
    def variable(self) -> bool:
        """A string or byte sequence (length-prefixed, after the fixed fields)."""
        return self.kind in VARIABLE

    @property
    def column(self) -> str:
        """The table column: the field's name, ``<name>_hex`` for a byte sequence (as JSON
        logs carry bytes: lower-case hex)."""
        return self.name if self.kind in (STRING, *PRIMITIVES) else f"{self.name}_hex"


@dataclass(frozen=True)
class CdrLayout:
    """A flat ros2msg schema: fixed-size fields at fixed offsets, then variable ones."""

    name: str
    fields: tuple[CdrField, ...]
    fixed_size: int  # bytes of the fixed fields with their padding, after the header

    @cached_property
    def fixed(self) -> tuple[CdrField, ...]:
        """The fixed-size fields, in order."""
        return tuple(f for f in self.fields if not f.variable)

    @cached_property
    def variable(self) -> tuple[CdrField, ...]:
        """The strings and byte sequences, in order (all after the fixed fields)."""
        return tuple(f for f in self.fields if f.variable)

    def struct_format(self) -> str:
        """The fixed part as a ``struct`` format (header excluded, padding as ``x``)."""
        parts = ["<"]
        at = 0
        for item in self.fixed:
            parts.append("x" * (item.offset - at) + PRIMITIVES[item.kind][0])
            at = item.offset + PRIMITIVES[item.kind][1]
        parts.append("x" * (self.fixed_size - at))
        return "".join(parts)


def _aligned(offset: int, size: int) -> int:
    return offset + (-offset) % size


def parse_layout(name: str, text: str) -> CdrLayout:
    """The layout of a ros2msg definition; ``UnsupportedSchema`` for anything but a flat list
    of primitives, strings and byte sequences with the fixed-size fields first."""
    fields: list[CdrField] = []
    at = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("=" * 8):  # the start of a dependency's definition
            raise UnsupportedSchema(f"{name}: line {number}: nested message definitions")
        parts = line.split()
        if len(parts) != 2 or "=" in line:
            raise UnsupportedSchema(f"{name}: line {number}: {line!r} is not `type name`")
        kind, field_name = parts
        if kind in VARIABLE:
            fields.append(CdrField(field_name, BYTES if kind == "byte[]" else kind))
            continue
        if kind not in PRIMITIVES:
            raise UnsupportedSchema(f"{name}: line {number}: type {kind!r} is not read")
        if any(f.variable for f in fields):
            raise UnsupportedSchema(f"{name}: line {number}: a fixed field after a variable one")
        size = PRIMITIVES[kind][1]
        at = _aligned(at, size)
        fields.append(CdrField(field_name, kind, at))
        at += size
    if not fields:
        raise UnsupportedSchema(f"{name}: no fields")
    return CdrLayout(name, tuple(fields), at)


def _tail(value: bytes, at: int, string: bool) -> tuple[bytes, int]:
    """A length-prefixed value starting at body offset ``at`` (aligned to 4 first)."""
    pad = (-at) % 4
    body = value + b"\x00" if string else value
    return b"\x00" * pad + struct.pack("<I", len(body)) + body, at + pad + 4 + len(body)


def encoder(layout: CdrLayout) -> Callable[[Mapping[str, Any]], bytes | None]:
    """A function that encodes one message (a dict keyed by field name) of ``layout``, or
    returns None for a message the layout cannot hold exactly (the recorder writes that one as
    JSON): a key the schema does not have, a non-float field absent or None, a value out of
    range or of the wrong type, a string with a NUL. A float absent or None becomes NaN (what
    JSON logs read as null)."""
    pack = struct.Struct(layout.struct_format()).pack
    fixed = tuple(f.name for f in layout.fixed)
    variable = tuple((f.name, f.kind == STRING) for f in layout.variable)
    known = frozenset(f.name for f in layout.fields)
    floats = frozenset(f.name for f in layout.fixed if f.kind in ("float32", "float64"))

    def head(message: Mapping[str, Any]) -> bytes | None:
        """The fixed fields packed; a None or absent float as NaN."""
        get = message.get
        values = [get(name) for name in fixed]
        if None in values:
            for index, value in enumerate(values):
                if value is None:
                    if fixed[index] not in floats:
                        return None
                    values[index] = math.nan
        try:
            return pack(*values)
        except struct.error:
            return None

    def encode(message: Mapping[str, Any]) -> bytes | None:
        if not known.issuperset(message):
            return None
        packed = head(message)
        if packed is None:
            return None
        pieces = [ENCAPSULATION, packed]
        at = layout.fixed_size
        for name, string in variable:
            value = message.get(name)
            if string and isinstance(value, str):
                data = value.encode()
                if b"\x00" in data:
                    return None
            elif not string and isinstance(value, bytes | bytearray):
                data = bytes(value)
            else:
                return None
            piece, at = _tail(data, at, string)
            pieces.append(piece)
        return b"".join(pieces)

    return encode


_CAN_HEAD = struct.Struct("<4sdIB???I")  # header, timestamp ... is_remote_frame, data count
_BUS_TAIL: dict[str, bytes] = {}


def encode_can_cdr(
    bus: str,
    arbitration_id: int,
    is_extended_id: bool,
    dlc: int,
    data: bytes,
    is_error_frame: bool,
    is_remote_frame: bool,
    timestamp_s: float,
) -> bytes:
    """A raw CAN frame as the ``benchrig/msg/CanFrame`` CDR payload (the recorder's fast path;
    ``schemas.CAN_FRAME_MSG`` is the layout and a test checks the two agree)."""
    tail = _BUS_TAIL.get(bus)
    if tail is None:
        name = bus.encode()
        tail = _BUS_TAIL.setdefault(bus, struct.pack("<I", len(name) + 1) + name + b"\x00")
    head = _CAN_HEAD.pack(
        ENCAPSULATION,
        timestamp_s,
        arbitration_id,
        dlc,
        is_extended_id,
        is_error_frame,
        is_remote_frame,
        len(data),
    )
    return head + data + b"\x00" * (-len(data) % 4) + tail
