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


#: A field's packing constants: (min, max, span, top code), as :func:`field_spec` makes them.
FieldSpec = tuple[float, float, float, int]


def field_spec(x_min: float, x_max: float, bits: int) -> FieldSpec:
    """The constants :func:`pack_codes` packs a field with (computed once per range)."""
    return (x_min, x_max, x_max - x_min, (1 << bits) - 1)


def pack_codes(values: tuple[float, ...], specs: tuple[FieldSpec, ...]) -> list[int]:
    """Each value packed into its field, exactly as :func:`float_to_uint` packs it (the same
    arithmetic, the constants precomputed): the control loop's encoder, every frame."""
    codes: list[int] = []
    append = codes.append
    isfinite = math.isfinite
    for x, (x_min, x_max, span, top) in zip(values, specs, strict=True):
        if not isfinite(x):
            raise LimitError(f"cannot pack {x!r} into a MIT field: the value is not finite")
        if x <= x_min:
            append(0)
        elif x >= x_max:
            append(top)
        else:
            code = int((x - x_min) * top / span)
            append(0 if code < 0 else top if code > top else code)
    return codes


def uint_to_float(code: int, x_min: float, x_max: float, bits: int) -> float:
    """Unpack a field: ``code * span / (2^n - 1) + min``."""
    return code * (x_max - x_min) / ((1 << bits) - 1) + x_min


def quantum(x_min: float, x_max: float, bits: int) -> float:
    """Resolution of a field: one code step in the field's unit."""
    return (x_max - x_min) / ((1 << bits) - 1)
