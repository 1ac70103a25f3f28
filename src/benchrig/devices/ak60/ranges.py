"""Packing ranges of the MIT frames per motor model and protocol variant: one data table.

The firmware maps each float field onto an unsigned integer over [min, max]; host and motor must
agree on the ranges or every value is scaled wrong. Sources: CubeMars manual V3.0.1 (V3 models)
and the AK Series driver manual V1.0.8 (legacy AK60-6); see the shared AK60 fact sheet.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, fields, replace

from benchrig.errors import RigError

#: Protocol names as written in the rig file.
MIT_V3 = "mit-v3"
MIT_LEGACY = "mit-legacy"
PROTOCOLS: tuple[str, ...] = (MIT_V3, MIT_LEGACY)
DEFAULT_PROTOCOL = MIT_V3
DEFAULT_MODEL = "AK60-6"


@dataclass(frozen=True)
class MitRanges:
    """Symmetric ranges of position, velocity and torque, and the gain ranges [0, max].

    Also the two mechanical constants the V3 reply needs (its speed is rotor electrical RPM).
    """

    p_max_rad: float
    v_max_rad_s: float
    t_max_nm: float
    kp_max: float = 500.0
    kd_max: float = 5.0
    pole_pairs: int = 14
    gear_ratio: float = 6.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not value > 0:
                raise RigError(f"MIT range {f.name} must be > 0, got {value!r}")

    def with_overrides(self, **values: float) -> MitRanges:
        """A copy with some ranges replaced (the rig file may override the table)."""
        names = [f.name for f in fields(self)]
        for key in values:
            if key not in names:
                hint = difflib.get_close_matches(key, names, n=1)
                tip = f" (did you mean {hint[0]!r}?)" if hint else ""
                raise RigError(f"unknown MIT range {key!r}{tip}; ranges are {', '.join(names)}")
        return replace(self, **values)  # type: ignore[arg-type]


def _v3(v_max: float, t_max: float) -> MitRanges:
    return MitRanges(p_max_rad=12.56, v_max_rad_s=v_max, t_max_nm=t_max)


#: (model, protocol) -> ranges. V3 rows from the V3.0.1 manual's table (every V3 model uses
#: P ±12.56 rad, Kp 0-500, Kd 0-5); the legacy AK60-6 row from the V1.0.8 manual.
MOTOR_RANGES: dict[tuple[str, str], MitRanges] = {
    ("AK60-6", MIT_V3): _v3(60.0, 12.0),
    ("AK10-9", MIT_V3): _v3(28.0, 54.0),
    ("AK70-9", MIT_V3): _v3(30.0, 32.0),
    ("AK80-9", MIT_V3): _v3(65.0, 18.0),
    ("AKE60-8", MIT_V3): _v3(40.0, 15.0),
    ("AKE80-8", MIT_V3): _v3(20.0, 35.0),
    ("AK60-6", MIT_LEGACY): MitRanges(p_max_rad=12.5, v_max_rad_s=45.0, t_max_nm=15.0),
}


def check_protocol(protocol: str) -> str:
    """The protocol name if known, else a ``RigError`` with the closest match."""
    if protocol in PROTOCOLS:
        return protocol
    hint = difflib.get_close_matches(protocol, PROTOCOLS, n=1)
    tip = f" (did you mean {hint[0]!r}?)" if hint else ""
    raise RigError(
        f"unknown motor protocol {protocol!r}{tip}; protocols are {', '.join(PROTOCOLS)}"
    )


def ranges_for(
    model: str = DEFAULT_MODEL, protocol: str = DEFAULT_PROTOCOL, **overrides: float
) -> MitRanges:
    """The table's ranges for a motor model under a protocol, with rig-file overrides applied."""
    check_protocol(protocol)
    try:
        ranges = MOTOR_RANGES[(model, protocol)]
    except KeyError:
        known = sorted(m for m, p in MOTOR_RANGES if p == protocol)
        hint = difflib.get_close_matches(model, known, n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise RigError(
            f"no MIT ranges for motor model {model!r} under {protocol}{tip}; known: "
            f"{', '.join(known)} (give the ranges in the rig file)"
        ) from None
    return ranges.with_overrides(**overrides) if overrides else ranges
