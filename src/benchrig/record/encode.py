"""Message encoding: compact JSON ending in a newline, and a fast formatter for CAN frames.

Every payload ends with ``\\n`` (still valid JSON), so a channel's payloads concatenated are
NDJSON that ``pyarrow.json`` parses in C++. Non-finite floats become ``null``: JSON has no NaN.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from enum import Enum
from pathlib import PurePath
from typing import Any


def _default(value: Any) -> Any:
    """Types that json does not know: numpy scalars and arrays, enums, paths, bytes."""
    item = getattr(value, "item", None)
    if callable(item) and getattr(value, "shape", None) == ():
        return item()
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return tolist()
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, bytes | bytearray | memoryview):
        return bytes(value).hex()
    raise TypeError(f"cannot log a value of type {type(value).__name__}: {value!r}")


_STRICT = json.JSONEncoder(
    separators=(",", ":"), allow_nan=False, default=_default, ensure_ascii=True
).encode


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (recursively)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(item) for item in value]
    if hasattr(value, "tolist") or hasattr(value, "item"):
        return _finite(_default(value))
    return value


def encode_json(message: Mapping[str, Any]) -> bytes:
    """One message as compact ASCII JSON plus ``\\n``; NaN and infinities become null."""
    try:
        text = _STRICT(message)
    except ValueError:
        text = _STRICT(_finite(message))
    return (text + "\n").encode("ascii")


_CAN_FORMAT = (
    '{"bus":%s,"arbitration_id":%d,"is_extended_id":%s,"dlc":%d,"data_hex":"%s",'
    '"is_error_frame":%s,"is_remote_frame":%s,"timestamp":%s}\n'
)
_BUS_JSON: dict[str, str] = {}


def encode_can(
    bus: str,
    arbitration_id: int,
    is_extended_id: bool,
    dlc: int,
    data: bytes,
    is_error_frame: bool,
    is_remote_frame: bool,
    timestamp_s: float,
) -> bytes:
    """A raw CAN frame as the ``/can/tx`` and ``/can/rx`` JSON payload (a formatter, not dumps)."""
    bus_json = _BUS_JSON.get(bus)
    if bus_json is None:
        bus_json = _BUS_JSON.setdefault(bus, json.dumps(bus))
    # x - x is 0.0 for finite floats and NaN for NaN and the infinities.
    stamp = repr(float(timestamp_s)) if timestamp_s - timestamp_s == 0.0 else "null"
    return (
        _CAN_FORMAT
        % (
            bus_json,
            arbitration_id,
            "true" if is_extended_id else "false",
            dlc,
            data.hex(),
            "true" if is_error_frame else "false",
            "true" if is_remote_frame else "false",
            stamp,
        )
    ).encode("ascii")
