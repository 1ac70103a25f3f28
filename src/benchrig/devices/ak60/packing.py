"""Float <-> unsigned-integer field packing of the MIT frames, as the firmware expects it.

Decode is ``x = raw * span / (2^n - 1) + min`` everywhere. Encode clamps to [min, max] and
truncates ``(x - min) * (2^n - 1) / span`` (the manuals' ``2^n`` scale overflows the field at
``x = max``; their own hex examples fit ``2^n - 1``). No source rounds to nearest.
"""

from __future__ import annotations

import math

from benchrig.errors import LimitError


def float_to_uint(x: float, x_min: float, x_max: float, bits: int) -> int:
    """Pack ``x`` into an ``bits``-wide field: clamp, scale by (2^n - 1), truncate, pin ends."""
    if not math.isfinite(x):
        raise LimitError(f"cannot pack {x!r} into a MIT field: the value is not finite")
    top = (1 << bits) - 1
    if x <= x_min:
        return 0
    if x >= x_max:
        return top
    code = int((x - x_min) * top / (x_max - x_min))
    return min(max(code, 0), top)


def uint_to_float(code: int, x_min: float, x_max: float, bits: int) -> float:
    """Unpack a field: ``code * span / (2^n - 1) + min``."""
    return code * (x_max - x_min) / ((1 << bits) - 1) + x_min


def quantum(x_min: float, x_max: float, bits: int) -> float:
    """Resolution of a field: one code step in the field's unit."""
    return (x_max - x_min) / ((1 << bits) - 1)
